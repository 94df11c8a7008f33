"""The coupled IBM/DEM step (Izard, Bonometti & Lacaze 2013, sec. 2.3).

One outer step of size ``dt``:

1. fluid step (``fluid.stepper.navier_stokes``) with the direct forcing of
   every particle as its pre-projection correction (``ibm.forcing``), built
   from the particles' positions and velocities at the start of the step;
2. force and torque: the forcing integrals ``I_F = int f dV``,
   ``I_T = int r x f dV`` and eq. (3), ``F_hydro = -rho rho_p/(rho_p - rho) I_F``;
3. ``n_sub`` DEM substeps (``dem.make_dem_step``: contacts, walls, eq. (6)
   lubrication) with the hydrodynamic force held constant over them;
4. the new positions and velocities are those of the next fluid step.

The particle equation (derivations, stability limits and their measured
onsets in docs/coupling.md, "Derivations"). The fluid is solved for the
dynamic pressure; the internal fluid of the IBM moves rigidly with the
sphere, so ``F_s = rho dM/dt - rho I_F`` and, with contact forces ``F_c``,

    rho_p V dU/dt = F_s + (rho_p - rho) V g + F_c.

``inertia='implicit'`` (eq. (3)-(4), the paper's) replaces ``rho dM/dt`` by
``rho V dU/dt``: the DEM carries ``rho_p - rho`` and the force
``-rho I_F + (rho_p - rho) V g``, stable for ``rho_p/rho > 2``.
``inertia='explicit'`` (after Uhlmann 2005; Kempe & Froehlich 2012) measures
``M = int alpha u dV`` before and after the fluid step; the DEM carries
``rho_p + C_M rho`` and the held force adds ``C_M rho V (U^n - U^{n-1})/dt``
(``added_mass = C_M``), which cancels the added-mass reaction the resolved
fluid returns one step late, so a contact resolved inside the step sees the
sphere's added mass. With ``wall_added_mass`` each wall adds its
potential-flow increment ``C_perp(R/d) - 1/2`` (0.303 at contact;
:mod:`.added_mass`) to both. A perturbation grows by ``G = (C - c) rho /
rho_D`` per step (``c``: the lagged part of the reaction), so each model has
a smallest stable density ratio (``models.MeasuredInternal``). A contact
stretched over N_c fluid steps (Kempe & Froehlich 2012;
``scene.Contact.collision_steps``) leaves the step unchanged (the DEM gets
``t_c_eff`` and fewer substeps from the assembly). Eq. (6) is added to the
resolved force below its cut-off, as in the paper (the overlap is measured
in docs/coupling.md). Gravity along periodic axes enters the fluid as the
body force ``rho g_b`` and the particle law keeps the whole ``g``.

Static (changing recompiles): grid, dt, n_sub, window W, the DEM effects, the
number of walls, and the strategies (:mod:`.models`: inertia, forcing,
motion). Differentiable leaves: everything in :class:`CoupledParams` and the
states.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..dem import DEMParams, make_dem_step, run_substeps
from ..dem.particles import Particles as DEMParticles
from ..fluid import FluidParams, FluidState, navier_stokes
from ..fluid.operators import gradient
from ..fluid.poisson import HelmholtzSolver
from ..ibm import hydro_force, window_size
from ..ibm.forcing import apply_forcing, forcing_weights, particle_windows
from .forcing_models import ForcingModel, PenalisedForcing
from .models import FreeMotion, InertiaModel, Motion, ReducedMass, sphere_volume

#: Smallest rho_p / rho_f of the paper's eq. (3) coupling (module doc);
#: ``InertiaModel.min_ratio`` gives each model's own limit.
MIN_DENSITY_RATIO = ReducedMass.MIN_RATIO


class CoupledParams(eqx.Module):
    """Differentiable parameters of a run (pytree leaves, SI); a part a run
    does not use is None.

    - ``fluid``: :class:`~ibmdem_jax.fluid.FluidParams` (rho [kg/m^3], mu [Pa s],
      body_force (d,) [m/s^2]);
    - ``dem``: :class:`~ibmdem_jax.dem.DEMParams` (e_max, t_c, mu_c, eta/R,
      ...); in a coupled run its ``mu`` is None: eq. (6) uses ``fluid.mu``,
      the one viscosity leaf;
    - ``rho_p``: (N,) particle densities [kg/m^3];
    - ``gravity``: (d,) [m/s^2].
    """

    fluid: FluidParams | None
    dem: DEMParams | None
    rho_p: jax.Array | None
    gravity: jax.Array | None

    def dem_params(self) -> DEMParams:
        """The DEM parameters with the fluid's viscosity in eq. (6)."""
        if self.fluid is None:
            return self.dem
        return self.dem.with_viscosity(self.fluid.mu)


class CoupledState(eqx.Module):
    """``fluid``: FluidState; ``dem``: DEMState (free motion) or DEM Particles
    (prescribed motion); ``force`` (N, d) [N] and ``torque`` (N, 3) [N m]: the
    hydrodynamic force/torque the inertia model reports; ``drag`` (N, d) [N]:
    ``-rho I_F``, the dynamic surface force minus the internal-fluid inertia;
    ``prev_vel`` (N, d) [m/s] and ``prev_omega`` (N, 3) [rad/s]: the
    particle velocities the previous step's forcing used;
    ``vel_min``/``vel_max`` (N, d) [m/s]: per-component extrema
    of the velocity over the DEM substeps of the last step (a contact lasts
    ~t_c << dt, so the impact and rebound speeds are read from these, not
    from the step ends)."""

    fluid: FluidState
    dem: object
    force: jax.Array
    torque: jax.Array
    drag: jax.Array
    prev_vel: jax.Array
    prev_omega: jax.Array
    vel_min: jax.Array
    vel_max: jax.Array

    @property
    def particles(self) -> DEMParticles:
        return self.dem if isinstance(self.dem, DEMParticles) else self.dem.particles


def make_coupled_step(
    grid,
    dt: float,
    *,
    radius_max: float,
    n_sub: int = 1,
    motion: Motion | None = None,
    inertia: InertiaModel | None = None,
    forcing: ForcingModel | None = None,
    dem_effects=None,
    space=None,
    walls=None,
    advection_scheme: str | None = "central",
    diffusion: str = "crank_nicolson",
    time_scheme: str = "ab2",
    solver: str = "fft",
    body_force: bool = False,
    width: float | None = None,
    pressure_predictor: bool = True,
    implicit_forcing: bool | None = None,
    spectral=None,
    stencils=None,
    extra_terms=(),
):
    """Build ``(init_fn, step_fn)`` of the coupled fluid + particle step, once.

    Args:
        grid: fluid :class:`~ibmdem_jax.fluid.StaggeredGrid`.
        dt: outer (fluid) step [s].
        radius_max: largest radius [m] (sets the static window size).
        n_sub: DEM substeps per outer step (``dem.substep_count``).
        motion: :class:`~.models.FreeMotion` (DEM-integrated; default) or
            :class:`~.models.PrescribedMotion` (no DEM traced).
        inertia: an :class:`~.models.InertiaModel` (module doc; default
            :class:`~.models.ReducedMass`, the paper's eq. (3)).
        forcing: a :class:`~.forcing_models.ForcingModel` (``ibm.forcing``;
            default :class:`~.forcing_models.PenalisedForcing`).
        dem_effects, space, walls: DEM effects, space and walls (free motion).
        advection_scheme, diffusion, time_scheme, solver, body_force: fluid
            options (see ``navier_stokes``).
        width: indicator half-width in cells (``ibm.volume``); default the
            forcing model's ``width``.
        pressure_predictor: compare ``u_p`` with ``u* - dt grad p^n / rho``.
        implicit_forcing: (Crank-Nicolson + AB2 only; default on there) apply
            the forcing in two passes: the first increment ``alpha (u_p - u~)``
            is passed through the Crank-Nicolson operator ``(1 - dt nu L / 2)^-1``
            (one extra Helmholtz solve) so the fluid next to the surface feels
            the no-slip constraint *during* the implicit viscous step; the
            second pass forces the result. Without it the slip error is
            O(nu dt / h^2) (K of the drag test 30 % low at nu dt/h^2 = 1).
        spectral: replaces the spectral solvers (``fluid.navier_stokes``'s
            argument), e.g. the slab transforms of
            :mod:`ibmdem_jax.core.slab_spectral` for a grid across devices.
        stencils: replaces the fluid's stencil operators (``navier_stokes``'s
            argument), e.g. :func:`ibmdem_jax.core.halo.halo_map` per slab.
        extra_terms: further fluid rate terms ``term(u, params) -> rates``
            (``navier_stokes``'s argument), e.g.
            :func:`ibmdem_jax.fluid.boundaries.sliding_wall_term`.

    Returns:
        ``init_fn(u0, particles, params, pairs=None) -> CoupledState`` and
        ``step_fn(state, params) -> CoupledState``.
    """
    motion = FreeMotion() if motion is None else motion
    inertia = ReducedMass() if inertia is None else inertia
    forcing = PenalisedForcing() if forcing is None else forcing
    for name, obj, cls in (
        ("motion", motion, Motion),
        ("inertia", inertia, InertiaModel),
        ("forcing", forcing, ForcingModel),
    ):
        if not isinstance(obj, cls):
            raise ValueError(f"{name} = {obj!r}; expected a {cls.__name__} (coupling.models)")
    if int(n_sub) < 1:
        raise ValueError(f"n_sub = {n_sub!r}; allowed integers in [1, inf)")
    width = forcing.width if width is None else float(width)
    W = window_size(grid, radius_max, width)
    h = min(grid.spacing)
    if 2 * radius_max / h < 4 * width:
        raise ValueError(
            f"resolution D/dx = {2 * radius_max / h:g} is too coarse for the indicator "
            f"(half-width {width} cells); allowed D/dx >= {4 * width:g}"
        )
    cn_ab2 = diffusion == "crank_nicolson" and time_scheme == "ab2"
    if implicit_forcing is None:
        implicit_forcing = cn_ab2
    if implicit_forcing and not cn_ab2:
        raise ValueError("implicit_forcing needs diffusion='crank_nicolson' and time_scheme='ab2'")
    free = motion.integrates
    if free:
        dem_init, dem_step = make_dem_step(dem_effects, space, walls)
    dt_sub = dt / int(n_sub)
    helmholtz = HelmholtzSolver(grid) if implicit_forcing else None
    if spectral is not None and helmholtz is not None:
        helmholtz = spectral(None, helmholtz)[1]

    def corr(u_star, fprm, dt_stage, ctx):
        """IBM direct forcing of every particle; returns ``(u, (I_F, I_T))``."""
        p, p_prev, win = ctx
        u_pred = u_star
        if pressure_predictor:
            g = gradient(p_prev, grid)
            u_pred = tuple(c - dt_stage * gc / fprm.rho for c, gc in zip(u_star, g))
        kappa = forcing.kappa(grid, dt_stage, fprm.nu, p)
        beta = forcing_weights(grid, win, W, kappa, None, p.pos.shape[0] > 1)

        def force(u, up):
            args = (grid, win, beta, u, dt_stage, p.pos, p.vel, p.omega, p.radius)
            return apply_forcing(*args, W=W, u_pred=up)

        if implicit_forcing:
            # first pass: the forcing increment enters the Crank-Nicolson solve
            zero = tuple(jnp.zeros_like(c) for c in u_star)
            du, i_f1, i_t1 = force(zero, u_pred)
            du = jax.named_call(helmholtz.solve, name="ibm_implicit_solve")(
                du, 0.5 * dt_stage * fprm.nu
            )
            u_star = tuple(c + e for c, e in zip(u_star, du))
            u_pred = tuple(c + e for c, e in zip(u_pred, du))
        u_new, i_f, i_t = force(u_star, u_pred)
        if implicit_forcing:
            i_f, i_t = i_f + i_f1, i_t + i_t1
        return u_new, (i_f, i_t)

    fluid_init, fluid_step = navier_stokes(
        grid,
        dt,
        advection_scheme=advection_scheme,
        diffusion=diffusion,
        time_scheme=time_scheme,
        solver=solver,
        body_force=body_force,
        corrections=(jax.named_call(corr, name="ibm_forcing"),),
        spectral=spectral,
        stencils=stencils,
        extra_terms=extra_terms,
    )

    def added_mass_of(p: DEMParticles):
        return inertia.added_mass_of(p.pos, p.radius, walls)

    def with_density(p: DEMParticles, params: CoupledParams, c_m=None) -> DEMParticles:
        return inertia.dem_particles(p, params.rho_p, params.fluid.rho, c_m)

    @jax.named_call
    def internal_momentum(u, p, win):
        """(int alpha u dV, int alpha r x u dV) over each particle's window."""
        z, zw = jnp.zeros_like(p.vel), jnp.zeros_like(p.omega)
        _, m, l_ = apply_forcing(grid, win, win.alpha, u, 1.0, p.pos, z, zw, p.radius, W=W)
        return -m, -l_

    def init_fn(u0: tuple, particles: DEMParticles, params: CoupledParams, pairs=None):
        fl = fluid_init(tuple(u0))
        n, d = particles.pos.shape
        zf, zt = jnp.zeros((n, d), u0[0].dtype), jnp.zeros((n, 3), u0[0].dtype)
        if free:
            c_m = added_mass_of(particles)
            dem = dem_init(with_density(particles, params, c_m), params.dem_params(), pairs)
        else:
            dem = particles
        v0 = particles.vel
        return CoupledState(fl, dem, zf, zt, zf, v0, particles.omega, v0, v0)

    def step_fn(state: CoupledState, params: CoupledParams) -> CoupledState:
        p = state.particles
        win = jax.named_call(particle_windows, name="ibm_windows")(grid, p.pos, p.radius, W, width)
        fluid, aux = fluid_step(state.fluid, params.fluid, (p, state.fluid.p, win))
        i_f = sum(a[1][0][0] * a[0] for a in aux) / dt
        i_t = sum(a[1][0][1] * a[0] for a in aux) / dt
        rho = params.fluid.rho
        drag = -rho * i_f
        if not free:
            if inertia.needs_internal_momentum:
                # constant velocity: the internal fluid's momentum is constant,
                # so the surface force is -rho I_F (finite at any density ratio)
                force, torque = drag, -rho * i_t
            else:
                force, torque = jax.named_call(hydro_force, name="hydro_force")(
                    i_f, i_t, rho, params.rho_p
                )
            dem = eqx.tree_at(lambda q: q.pos, p, p.pos + dt * p.vel)
            return CoupledState(fluid, dem, force, torque, drag, p.vel, p.omega, p.vel, p.vel)
        dmom = None
        if inertia.needs_internal_momentum:
            m0, l0 = internal_momentum(state.fluid.u, p, win)
            m1, l1 = internal_momentum(fluid.u, p, win)
            dmom = (m1 - m0, l1 - l0)
        c_m = added_mass_of(p)  # at the step's start positions, for both uses
        held = jax.named_call(inertia.held_force, name="force_integration")(
            i_f, i_t, dmom, p, (state.prev_vel, state.prev_omega), params, dt, c_m
        )
        dem = eqx.tree_at(
            lambda s: s.particles, state.dem, with_density(state.dem.particles, params, c_m)
        )
        dem, vs = jax.named_call(run_substeps, name="dem_substeps")(
            dem_step,
            dem,
            params.dem_params(),
            held.f_ext,
            held.t_ext,
            dt_sub,
            int(n_sub),
            observe=lambda s: s.particles.vel,
        )
        vmin, vmax = jnp.min(vs, axis=0), jnp.max(vs, axis=0)
        return CoupledState(fluid, dem, held.force, held.torque, drag, p.vel, p.omega, vmin, vmax)

    return init_fn, jax.named_call(step_fn, name="ibm_dem_step")


__all__ = [
    "MIN_DENSITY_RATIO",
    "CoupledParams",
    "CoupledState",
    "FluidParams",
    "make_coupled_step",
    "sphere_volume",
]

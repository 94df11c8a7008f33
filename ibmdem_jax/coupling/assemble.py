"""Assemble a run from a :class:`~ibmdem_jax.scene.Scene`: a :class:`~.simulation.Simulation`.

``make_simulation(scene)`` reads the scene alone (grid, walls, particles,
contact parameters, gravity, effects, numerics, time control) and composes
only the effects it lists, in one of three kinds:

- ``coupled`` (``fluid`` and ``ibm``): :func:`.step.make_coupled_step`;
- ``fluid`` (``fluid`` without ``ibm``): the Navier-Stokes step alone, no DEM;
- ``dem`` (no ``fluid``): the DEM step alone, no fluid operator is traced.

Effects -> terms: ``advection`` (scheme ``numerics.advection``), ``body_force``
(the fluid body force: the part of gravity along the periodic axes, see the
derivation in docs/coupling.md), ``gravity`` (on the particles, with buoyancy
when a fluid is present), ``wall_contact``, ``pair_contact`` (a cell list
with overflow detection; the driver reallocates and re-runs the step),
``friction``, ``rotation``, ``lubrication``. One source for each number: the
fluid viscosity is the only ``mu`` leaf (eq. (6) reads it), the densities
are ``params.rho_p``, the contact parameters ``params.dem``.

Time step: ``scene.time.dt`` or ``min(cfl h / u_ref, diffusion_number h^2 /
nu)``, rounded so that ``t_end`` is a whole number of steps; a DEM-only run
without ``dt`` takes one contact-resolving step ``t_c / steps_per_tc`` per
outer step. DEM substeps per outer step: ``dem.substep_count`` over the
contact time the DEM resolves, ``contact.effective_t_c(dt)`` (``t_c``, or
``max(t_c, N_c dt)`` for a stretched collision; that value is the ``t_c``
leaf of ``params.dem``).

Static (changing recompiles): everything but ``params`` and ``state``.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..core.dtypes import use_dtype
from ..dem import DEMParams, make_dem_step, make_particles, run_substeps, substep_count
from ..dem.from_scene import dem_effects
from ..dem.pairs import neighbor_list_spec
from ..dem.space import make_space
from ..dem.walls import make_walls
from ..fluid import FluidParams, StaggeredGrid, navier_stokes
from .forcing_models import PenalisedForcing
from .models import FreeMotion, PrescribedMotion, ReducedMass
from .simulation import Simulation
from .step import CoupledParams, make_coupled_step


def scene_kind(scene) -> str:
    fx = scene.effects
    if "fluid" not in fx:
        return "dem"
    return "coupled" if "ibm" in fx else "fluid"


def split_gravity(g, periodic) -> tuple[np.ndarray, np.ndarray]:
    """``(g_h, g_b)``: gravity along the wall-bounded axes (hydrostatic) and
    along the periodic axes (the fluid body force), see docs/coupling.md."""
    g = np.asarray(g, float)
    per = np.asarray(periodic, bool)
    return np.where(per, 0.0, g), np.where(per, g, 0.0)


def natural_dt(scene) -> float:
    """The scene's own outer step [s] before rounding to whole steps of ``t_end``."""
    tc = scene.time
    if tc.dt is not None:
        return float(tc.dt)
    if scene.domain is None or scene.fluid is None:
        if scene.contact is None:
            raise ValueError("time.dt = None needs a fluid or contact parameters to set it")
        return float(scene.contact.t_c) / scene.contact.steps_per_tc
    h = min(scene.domain.spacing)
    u_ref = tc.u_ref
    if u_ref is None and scene.particles is not None:
        u_ref = float(np.max(np.linalg.norm(np.asarray(scene.particles.velocity), axis=-1)))
    if not u_ref:
        raise ValueError("time.u_ref = None and the particles are at rest; give time.u_ref [m/s]")
    return min(tc.cfl * h / u_ref, tc.diffusion_number * h * h / scene.fluid.nu)


def _params(scene, dtype, body_force, dt):
    d = scene.domain.ndim if scene.domain is not None else scene.particles.position.shape[-1]
    fluid = dem = rho_p = grav = None
    if scene.fluid is not None:
        fluid = FluidParams(
            jnp.asarray(scene.fluid.rho, dtype),
            jnp.asarray(scene.fluid.mu, dtype),
            jnp.asarray(body_force, dtype),
        )
    c = scene.contact
    if c is not None:
        dem = DEMParams(
            e_max=c.e_max,
            t_c=c.effective_t_c(dt),
            mu_c=c.mu_c,
            kt_ratio=c.kt_ratio,
            mu=0.0 if scene.fluid is None else None,
            eta_over_r=c.eta_over_r,
            lub_cutoff_ratio=c.lub_cutoff_ratio,
            lub_separation=c.lub_separation,
            dtype=dtype,
        )
    if scene.particles is not None:
        rho_p = jnp.asarray(scene.particles.density, dtype)
    g = np.zeros(d) if scene.gravity is None or "gravity" not in scene.effects else scene.gravity.g
    grav = jnp.asarray(g, dtype)
    return CoupledParams(fluid, dem, rho_p, grav)


def _pair_list(scene, particles, space):
    c = scene.contact
    r = np.asarray(scene.particles.radius, float)
    lub = float(c.lub_cutoff_ratio) * float(r.max()) if "lubrication" in scene.effects else 0.0
    return neighbor_list_spec(particles.pos, particles.radius, space, lub_cut=lub)


def make_simulation(
    scene,
    dt: float | None = None,
    *,
    pairs: bool | None = None,
    spectral=None,
    stencils=None,
    extra_terms=(),
) -> Simulation:
    """Assemble the run of ``scene`` (module doc).

    Args:
        scene: a validated :class:`~ibmdem_jax.scene.Scene`.
        dt: outer step [s] overriding the scene's choice (rounded to whole
            steps of ``t_end``); a batch passes its members' smallest.
        pairs: build a cell list (default: when ``pair_contact`` is listed).
        spectral: replaces the fluid's spectral solvers (``fluid.navier_stokes``),
            e.g. the slab transforms of :mod:`ibmdem_jax.core.slab_spectral`.
        stencils: replaces the fluid's stencil operators (``fluid.navier_stokes``),
            e.g. :func:`ibmdem_jax.core.halo.halo_map` per slab.
        extra_terms: further fluid rate terms ``term(u, params) -> rates``
            (``fluid.navier_stokes``), e.g. ``fluid.boundaries.sliding_wall_term``.

    Returns:
        a :class:`Simulation`.
    """
    kind = scene_kind(scene)
    fx = scene.effects
    num = scene.numerics
    dtype = use_dtype(num.dtype)
    t_end = float(scene.time.t_end)
    dt = natural_dt(scene) if dt is None else float(dt)
    n_steps = max(1, int(math.ceil(t_end / dt - 1e-9)))
    dt = t_end / n_steps
    contact = scene.contact
    n_sub = 1
    if contact is not None and kind != "fluid":
        t_c = float(contact.effective_t_c(dt))
        n_sub = substep_count(dt, t_c, contact.steps_per_tc)
    elif scene.time.substeps > 1:
        n_sub = scene.time.substeps
    grid = space = None
    body = None
    if scene.domain is not None:
        grid = StaggeredGrid.from_domain(scene.domain, scene.domain.geometry)
        space = make_space(
            jnp.asarray(grid.lengths, dtype), periodic=scene.domain.periodic, dtype=dtype
        )
        g = (
            scene.gravity.g
            if (scene.gravity is not None and "gravity" in fx)
            else np.zeros(grid.ndim)
        )
        _, body = split_gravity(g, scene.domain.periodic)
        if kind != "dem" and np.any(body != 0) and "body_force" not in fx:
            raise ValueError(
                f"gravity.g = {np.asarray(g).tolist()} has a component along a periodic axis, "
                "which no hydrostatic pressure can balance; list the effect 'body_force' "
                "(the fluid is then driven by that part of gravity)"
            )
    params = _params(scene, dtype, body if body is not None else np.zeros(1), dt)
    effects = tuple(sorted(fx.names))
    common = dict(
        effects=effects,
        grid=grid,
        dt=dt,
        n_sub=n_sub,
        n_steps=n_steps,
        space=space,
        solver=num.solver,
    )
    hooks = (spectral, stencils, tuple(extra_terms))
    if kind == "fluid":
        return _fluid_simulation(scene, grid, params, dtype, common, hooks)
    if kind == "dem":
        return _dem_simulation(scene, params, dtype, common, pairs)
    return _coupled_simulation(scene, grid, space, params, dtype, common, pairs, hooks)


def _advection(scene):
    return scene.numerics.advection if "advection" in scene.effects else None


def _fluid_simulation(scene, grid, params, dtype, common, hooks=(None, None, ())):
    init, fstep = navier_stokes(
        grid,
        common["dt"],
        advection_scheme=_advection(scene),
        diffusion="crank_nicolson",
        solver=scene.numerics.solver,
        body_force="body_force" in scene.effects,
        spectral=hooks[0],
        stencils=hooks[1],
        extra_terms=hooks[2],
    )
    state = init(tuple(jnp.zeros(grid.shape, dtype) for _ in range(grid.ndim)))

    def step(s, prm):
        return fstep(s, prm.fluid)

    return Simulation(
        "fluid", **common, n_pre=0, params=params, state=state, step=step, pre_step=None
    )


def _walls(scene, dtype):
    if not scene.walls:
        return None
    return make_walls([w.point for w in scene.walls], [w.normal for w in scene.walls], dtype)


def _dem_particles(scene, dtype):
    sp = scene.particles
    return make_particles(
        sp.position, sp.radius, sp.density, sp.velocity, sp.omega, np.array(sp.fixed), dtype
    )


def _dem_simulation(scene, params, dtype, common, pairs):
    from ..dem.from_scene import dem_objects

    particles, walls, space, eff = dem_objects(
        scene, dtype, coefficients=scene.contact.coefficients, lub_form=scene.contact.lub_form
    )
    init, dstep = make_dem_step(eff, space, walls)
    use_pairs = eff.pair_contacts if pairs is None else pairs
    plist = _pair_list(scene, particles, space) if use_pairs else None
    state = init(particles, params.dem, plist)
    n_sub = common["n_sub"]
    dt_sub = common["dt"] / n_sub

    def step(s, prm):
        p = s.particles
        f = (p.mass * (1.0 - p.fixed))[:, None] * prm.gravity
        s, _ = run_substeps(dstep, s, prm.dem, f, None, dt_sub, n_sub)
        return s

    common = dict(common, space=space)
    return Simulation(
        "dem", **common, n_pre=0, params=params, state=state, step=step, pre_step=None
    )


def _coupled_simulation(scene, grid, space, params, dtype, common, pairs, hooks=(None, None, ())):
    num = scene.numerics
    inertia = num.inertia if num.inertia is not None else ReducedMass()
    forcing = num.forcing if num.forcing is not None else PenalisedForcing()
    sp = scene.particles
    inertia.check(
        float(np.min(sp.density)),
        float(scene.fluid.rho),
        "rotation" in scene.effects,
        2 * float(np.min(sp.radius)) / min(scene.domain.spacing),
    )
    eff = dem_effects(
        scene, coefficients=scene.contact.coefficients, lub_form=scene.contact.lub_form
    )
    walls = _walls(scene, dtype)
    opts = dict(
        radius_max=float(np.max(sp.radius)),
        advection_scheme=_advection(scene),
        diffusion="crank_nicolson",
        solver=num.solver,
        body_force="body_force" in scene.effects,
        forcing=forcing,
        spectral=hooks[0],
        stencils=hooks[1],
        extra_terms=hooks[2],
    )
    dt, n_sub = common["dt"], common["n_sub"]
    init, free_step = make_coupled_step(
        grid,
        dt,
        n_sub=n_sub,
        motion=FreeMotion(),
        dem_effects=eff,
        space=space,
        walls=walls,
        inertia=inertia,
        **opts,
    )
    n_pre = 0
    pre_step = None
    if scene.time.approach > 0:
        _, pre_step = make_coupled_step(
            grid, dt, motion=PrescribedMotion(), inertia=inertia, **opts
        )
        n_pre = min(int(round(float(scene.time.approach) / dt)), common["n_steps"])
    particles = _dem_particles(scene, dtype)
    use_pairs = eff.pair_contacts if pairs is None else pairs
    plist = _pair_list(scene, particles, space) if use_pairs else None
    u0 = tuple(jnp.zeros(grid.shape, dtype) for _ in range(grid.ndim))
    state = init(u0, particles, params, plist)
    return Simulation(
        "coupled",
        **common,
        n_pre=n_pre,
        params=params,
        state=state,
        step=free_step,
        pre_step=pre_step,
    )

"""The Navier-Stokes step factory (jax-cfd ``equations.py`` style).

``navier_stokes(grid, dt, ...)`` returns ``(init_fn, step_fn)``. The step is
assembled from small callables in an explicit, ordered list of stages:

1. ``explicit``: the sum of explicit rate terms, each with the one signature
   ``term(u, params) -> rate`` (a velocity-shaped tuple, m/s^2): advection,
   viscous diffusion when explicit, a uniform body force. An absent term is
   ``None`` and never traced.
2. ``implicit``: Crank-Nicolson viscous solve ``(1 - beta dt nu L) u* = r``
   with the same spectral machinery as the pressure (optional).
3. ``corrections``: callables ``corr(u*, params, dt_stage, ctx) -> (u*, aux)``
   applied before projection, in order (the IBM direct forcing plugs in
   here). ``ctx`` is the step's extra argument (e.g. the particles and the
   old pressure); ``aux`` a pytree the correction returns (e.g. its force
   integrals), handed back by the step as a value.
4. ``projection``: ``u = u* - grad phi``, ``p = rho phi / dt``.

Time schemes (static; changing recompiles):

- ``euler``: forward Euler on explicit terms (1st order; the scheme of
  jax-cfd's ``semi_implicit_navier_stokes``, kept for cross-checks);
- ``ab2``: Adams-Bashforth 2 on explicit terms (Euler on the first step);
  with CN, the classic AB2/CN scheme (2nd order).
- ``rk3``: the low-storage three-stage scheme of Spalart, Moser & Rogers
  (1991, J. Comput. Phys. 96, 297), with CN per stage when implicit and a
  projection per stage (3rd order explicit part, 2nd order overall with CN).

Each stage runs under ``jax.named_call`` so it shows in profiles.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp

from .operators import advection, laplacian
from .poisson import HelmholtzSolver, PressureSolver, project

# Spalart-Moser-Rogers RK3 coefficients
_RK3_GAMMA = (8 / 15, 5 / 12, 3 / 4)
_RK3_ZETA = (0.0, -17 / 60, -5 / 12)
_RK3_ALPHA = (29 / 96, -3 / 40, 1 / 6)
_RK3_BETA = (37 / 160, 5 / 24, 1 / 6)


class FluidParams(eqx.Module):
    """Differentiable fluid parameters (pytree leaves).

    Attributes:
        rho: density [kg/m^3].
        mu: dynamic viscosity [Pa s].
        body_force: ``(d,)`` uniform acceleration on the fluid [m/s^2].
    """

    rho: jax.Array
    mu: jax.Array
    body_force: jax.Array

    @property
    def nu(self):
        return self.mu / self.rho


class FluidState(eqx.Module):
    """Fluid state. ``u``: tuple of ``d`` staggered arrays [m/s]; ``p``:
    cell-centred pressure [Pa]; ``rate_prev``: previous explicit rate (AB2),
    or ``None``; ``t`` [s]; ``step``: steps taken."""

    u: tuple
    p: jax.Array
    rate_prev: tuple | None
    t: jax.Array
    step: jax.Array


def _axpy(a, x: tuple, y: tuple) -> tuple:
    return tuple(a * xi + yi for xi, yi in zip(x, y))


def _sum_rates(terms, u, params):
    rates = [term(u, params) for term in terms]
    if not rates:
        return tuple(jnp.zeros_like(c) for c in u)
    return tuple(sum(parts) for parts in zip(*rates))


def _advect(u, grid, scheme):
    return advection(u, grid, scheme)


def make_advection_term(grid, scheme: str, op: Callable | None = None):
    """The advection rate ``-(u . grad) u``; ``op(u, grid)`` replaces the
    operator (e.g. the same operator mapped per slab)."""
    op = (lambda u, g: advection(u, g, scheme)) if op is None else op

    def term(u, params):
        return op(u, grid)

    return jax.named_call(term, name=f"advection_{scheme}")


def make_viscous_term(grid, op: Callable | None = None):
    """The explicit viscous rate ``nu L u``; ``op(u, grid)`` replaces ``L``."""
    op = laplacian if op is None else op

    def term(u, params):
        lap = op(u, grid)
        return tuple(params.nu * c for c in lap)

    return jax.named_call(term, name="viscous_explicit")


def make_body_force_term(grid):
    def term(u, params):
        out = []
        for a, c in enumerate(u):
            f = jnp.broadcast_to(params.body_force[a].astype(c.dtype), c.shape)
            out.append(f * grid.boundary_mask(a, c.dtype) if not grid.periodic(a) else f)
        return tuple(out)

    return jax.named_call(term, name="body_force")


def navier_stokes(
    grid,
    dt: float,
    *,
    advection_scheme: str | None = "central",
    diffusion: str = "explicit",
    time_scheme: str = "ab2",
    solver: str = "fft",
    cg_tol: float | None = None,
    cg_preconditioner: str | None = None,
    body_force: bool = False,
    corrections: tuple[Callable, ...] = (),
    spectral: Callable | None = None,
    stencils: Callable | None = None,
    extra_terms: tuple[Callable, ...] = (),
):
    """Build ``(init_fn, step_fn)`` for incompressible Navier-Stokes.

    Args:
        grid: :class:`~.grid.StaggeredGrid` (static).
        dt: time step [s] (static).
        advection_scheme: ``'central'``, ``'van_leer'`` or ``None`` (Stokes flow).
        diffusion: ``'explicit'`` or ``'crank_nicolson'``.
        time_scheme: ``'euler'``, ``'ab2'`` or ``'rk3'``.
        solver: pressure solver, ``'fft'`` or ``'cg'``.
        cg_tol: CG tolerance on ``max|div u| h / U`` (default 1e-12 f64, 2e-6 f32).
        cg_preconditioner: ``None`` or ``'jacobi'``.
        body_force: include the uniform body-force term.
        corrections: ``corr(u_star, params, dt_stage, ctx) -> (u_star, aux)``
            before projection.
        spectral: ``spectral(pressure, helmholtz) -> (pressure, helmholtz)``
            replaces the spectral solvers built here (a ``PressureSolver``
            and a ``HelmholtzSolver`` or None), e.g.
            ``functools.partial(core.slab_spectral.slab_solvers, mesh=m)``
            for transforms split across devices; None keeps them.
        stencils: ``stencils(op, width) -> op`` replaces each stencil
            operator ``op(u, grid) -> rates`` of the step (advection, of
            reach ``width`` = 1 central, 2 van Leer; the Laplacian, 1), e.g.
            ``lambda op, w: core.halo.halo_map(op, grid, mesh, width=w)`` to
            run them per slab; None keeps them.
        extra_terms: further explicit rate terms with the one signature
            ``term(u, params) -> rates`` (a tuple over components [m/s^2]),
            e.g. :func:`~.boundaries.sliding_wall_term`.

    Returns:
        ``init_fn(u0) -> FluidState`` and ``step_fn(state, params) -> FluidState``;
        with corrections, ``step_fn(state, params, ctx) -> (FluidState, aux)``
        where ``aux`` is a tuple over the stages of ``(dt_stage, (aux of each
        correction,))``.
    """
    if diffusion not in ("explicit", "crank_nicolson"):
        raise ValueError(f"diffusion = {diffusion!r}; choose one of ['explicit', 'crank_nicolson']")
    if time_scheme not in ("euler", "ab2", "rk3"):
        raise ValueError(f"time_scheme = {time_scheme!r}; choose one of ['euler', 'ab2', 'rk3']")
    implicit = diffusion == "crank_nicolson"
    lap_op, adv_op = laplacian, None
    if advection_scheme is not None:
        adv_op = functools.partial(_advect, scheme=advection_scheme)
    if stencils is not None:
        lap_op = stencils(laplacian, 1)
        if adv_op is not None:
            adv_op = stencils(adv_op, 2 if advection_scheme == "van_leer" else 1)
    terms = [
        make_advection_term(grid, advection_scheme, adv_op) if adv_op is not None else None,
        make_viscous_term(grid, lap_op) if not implicit else None,
        make_body_force_term(grid) if body_force else None,
    ]
    terms = tuple(t for t in terms if t is not None) + tuple(extra_terms)
    pressure = PressureSolver(grid, solver, tol=cg_tol, preconditioner=cg_preconditioner)
    helmholtz = HelmholtzSolver(grid) if implicit else None
    if spectral is not None:
        pressure, helmholtz = spectral(pressure, helmholtz)

    @jax.named_call
    def explicit(u, params):
        return _sum_rates(terms, u, params)

    @jax.named_call
    def implicit_solve(r, params, beta):
        return helmholtz.solve(r, beta * dt * params.nu)

    @jax.named_call
    def projection(u, dt_stage):
        return project(u, grid, pressure)

    def finish(u_star, params, dt_stage, ctx):
        auxes = []
        for corr in corrections:
            u_star, aux = corr(u_star, params, dt_stage, ctx)
            auxes.append(aux)
        u, phi = projection(u_star, dt_stage)
        return u, params.rho * phi / dt_stage, (dt_stage, tuple(auxes))

    def init_fn(u0: tuple, t0=0.0) -> FluidState:
        dtype = u0[0].dtype
        prev = tuple(jnp.zeros_like(c) for c in u0) if time_scheme == "ab2" else None
        return FluidState(
            u=tuple(u0),
            p=jnp.zeros(grid.shape, dtype),
            rate_prev=prev,
            t=jnp.asarray(t0, dtype),
            step=jnp.int32(0),
        )

    def step_ab2(state: FluidState, params, ctx=None):
        u = state.u
        rate = explicit(u, params)
        if time_scheme == "euler":
            ab = rate
        else:
            first = state.step == 0
            prev = tuple(jnp.where(first, r, rp) for r, rp in zip(rate, state.rate_prev))
            ab = tuple(1.5 * r - 0.5 * rp for r, rp in zip(rate, prev))
        rhs = _axpy(dt, ab, u)
        if implicit:
            lap = lap_op(u, grid)
            rhs = _axpy(0.5 * dt * params.nu, lap, rhs)
            rhs = implicit_solve(rhs, params, 0.5)
        u_new, p, aux = finish(rhs, params, dt, ctx)
        keep = rate if time_scheme == "ab2" else None
        new = FluidState(u_new, p, keep, state.t + dt, state.step + 1)
        return (new, (aux,)) if corrections else new

    def step_rk3(state: FluidState, params, ctx=None):
        u = state.u
        rate_old = None
        p = state.p
        auxes = []
        for k in range(3):
            rate = explicit(u, params)
            rhs = _axpy(dt * _RK3_GAMMA[k], rate, u)
            if rate_old is not None:
                rhs = _axpy(dt * _RK3_ZETA[k], rate_old, rhs)
            if implicit:
                lap = lap_op(u, grid)
                rhs = _axpy(_RK3_ALPHA[k] * dt * params.nu, lap, rhs)
                rhs = implicit_solve(rhs, params, _RK3_BETA[k])
            dt_stage = (
                dt * (_RK3_ALPHA[k] + _RK3_BETA[k])
                if implicit
                else dt * (_RK3_GAMMA[k] + _RK3_ZETA[k])
            )
            u, p, aux = finish(rhs, params, dt_stage, ctx)
            auxes.append(aux)
            rate_old = rate
        new = FluidState(u, p, None, state.t + dt, state.step + 1)
        return (new, tuple(auxes)) if corrections else new

    step_fn = step_rk3 if time_scheme == "rk3" else step_ab2
    return init_fn, jax.named_call(step_fn, name=f"navier_stokes_{time_scheme}")


#: Extent of each explicit scheme's stability region on the negative real axis.
_REAL_STABILITY = {"euler": 2.0, "ab2": 1.0, "rk3": 2.51}


def stable_dt(
    grid,
    u_max: float,
    nu: float,
    *,
    cfl: float = 0.5,
    diffusion="explicit",
    time_scheme: str = "ab2",
    safety: float = 0.9,
) -> float:
    """Largest stable step [s] from the advective CFL and the explicit viscous limit.

    ``dt = min(cfl h_min / u_max, safety * s / (nu sum_a 4 / h_a^2))``, where
    ``s`` is the extent of the scheme's stability region on the negative real
    axis (2 for Euler, 1 for AB2, 2.51 for RK3) and ``4/h^2`` per axis bounds the discrete
    Laplacian's spectrum. The viscous limit is dropped for Crank-Nicolson
    (unconditionally stable).
    """
    h = min(grid.spacing)
    dt = cfl * h / u_max if u_max > 0 else float("inf")
    if diffusion == "explicit" and nu > 0:
        lam = sum(4.0 / s**2 for s in grid.spacing)
        dt = min(dt, safety * _REAL_STABILITY[time_scheme] / (nu * lam))
    return dt

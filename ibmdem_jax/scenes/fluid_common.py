"""Shared pieces of the fluid-only scenes (Taylor-Green, Poiseuille).

``fluid_solver_from_scene`` composes the Navier-Stokes step from the scene's
effects: ``advection`` adds the nonlinear term, ``body_force`` the uniform
forcing; viscosity is always present. Nothing else is traced.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..core.driver import rollout
from ..fluid import FluidParams, StaggeredGrid, navier_stokes, stable_dt
from ..fluid.operators import divergence
from .registry import DTYPE, SOLVER, Param

#: Parameters every fluid scene accepts (numerics).
NUMERICS = (
    DTYPE,
    SOLVER,
    Param(
        "diffusion",
        "explicit",
        "-",
        "viscous term treatment",
        str,
        choices=("explicit", "crank_nicolson"),
    ),
    Param("time_scheme", "ab2", "-", "explicit time scheme", str, choices=("ab2", "rk3")),
    Param("advection", "central", "-", "advection scheme", str, choices=("central", "van_leer")),
    Param("cfl", 0.25, "-", "advective Courant number", float, 0.0, 1.0, lo_open=True),
)


def fluid_solver_from_scene(scene, params: dict, u_max: float):
    """Return ``(grid, dt, n_steps, init_fn, step_fn, fluid_params)``."""
    grid = StaggeredGrid.from_domain(scene.domain)
    nu = float(scene.fluid.mu / scene.fluid.rho)
    dt = stable_dt(
        grid,
        u_max,
        nu,
        cfl=params["cfl"],
        diffusion=params["diffusion"],
        time_scheme=params["time_scheme"],
    )
    if scene.time.dt is not None:
        dt = min(dt, float(scene.time.dt))
    t_end = float(scene.time.t_end)
    n_steps = max(1, int(np.ceil(t_end / dt)))
    dt = t_end / n_steps
    fx = scene.effects
    init_fn, step_fn = navier_stokes(
        grid,
        dt,
        advection_scheme=params["advection"] if "advection" in fx else None,
        diffusion=params["diffusion"],
        time_scheme=params["time_scheme"],
        solver=params["solver"],
        body_force="body_force" in fx,
    )
    return grid, dt, n_steps, init_fn, step_fn


def fluid_params(scene, dtype, body_force=None) -> FluidParams:
    d = scene.domain.ndim
    bf = np.zeros(d) if body_force is None else np.asarray(body_force, float)
    return FluidParams(
        rho=jnp.asarray(scene.fluid.rho, dtype),
        mu=jnp.asarray(scene.fluid.mu, dtype),
        body_force=jnp.asarray(bf, dtype),
    )


def fluid_bounds(scene, grid, dt: float):
    """The :class:`~ibmdem_jax.core.bounds.Bounds` of a fluid scene: with
    advection, a velocity component above twice the CFL speed ``h / dt``
    stops the run (without it there is no advective speed limit)."""
    from ..core.bounds import Bounds

    return Bounds(
        h=float(min(grid.spacing)), dt=float(dt), fluid="advection" in scene.effects, pairs=False
    )


def run_fluid(grid, n_steps, init_fn, step_fn, prm, u0, *, progress: bool, desc: str, bounds=None):
    """Roll out a fluid scene, recording kinetic energy and divergence;
    ``bounds`` (e.g. :func:`fluid_bounds`) are checked on every step."""
    cell = grid.cell_volume

    def observe(s):
        ke = 0.5 * sum(jnp.sum(c**2) for c in s.u) * cell
        umax = jnp.max(jnp.stack([jnp.max(jnp.abs(c)) for c in s.u]))
        div = jnp.max(jnp.abs(divergence(s.u, grid))) * min(grid.spacing)
        return {"t": s.t, "kinetic_energy": ke, "max_div": div / jnp.maximum(umax, 1e-300)}

    from ..io.recording import current

    state = init_fn(u0)
    rec = current()
    if rec is None:
        return rollout(
            lambda s: step_fn(s, prm),
            state,
            n_steps,
            observe=observe,
            progress=progress,
            desc=desc,
            bounds=bounds,
        )
    ph = rec.begin("run", n_steps, state, grid=grid)
    state, series = rollout(
        lambda s: step_fn(s, prm),
        ph.state,
        n_steps,
        observe=observe,
        progress=progress,
        desc=desc,
        hook=ph.hook,
        start=ph.start,
        bounds=bounds,
    )
    return state, rec.finish(ph, series, state)


def staggered_fields(state, grid) -> tuple[dict, dict]:
    """Final fields and their offsets for the output file."""
    fields = {f"u{a}": np.asarray(c) for a, c in enumerate(state.u)}
    fields["p"] = np.asarray(state.p)
    attrs = {f"offset_u{a}": grid.offset(a) for a in range(grid.ndim)}
    attrs["offset_p"] = grid.offset(None)
    attrs["spacing"] = grid.spacing
    attrs["bc"] = str(grid.bc)
    return fields, attrs


def relative_l2(u: tuple, exact: tuple) -> float:
    num = sum(float(jnp.sum((a - b) ** 2)) for a, b in zip(u, exact))
    den = sum(float(jnp.sum(b**2)) for b in exact)
    return float(np.sqrt(num / den))

"""``poiseuille``: body-force-driven channel flow between walls (2D or 3D).

The channel is periodic along x (and z in 3D) with walls at ``y = 0`` and
``y = H``. From rest, a uniform body force ``g`` drives the flow to the
steady profile

    u(y) = g / (2 nu) y (H - y)            (no-slip top)
    u(y) = g / (2 nu) y (2H - y)           (free-slip top: half a channel of 2H)

``linf_error`` is ``max|u - u_exact| / u_centreline``; ``l2_error`` the
relative L2 error. On the MAC grid the discrete steady state is the exact
parabola shifted by ``g h^2 / (8 nu)`` (the odd-ghost wall condition), so
``linf_error -> (h/H)^2`` at no-slip walls: 0.39% at 16 cells.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..core.dtypes import use_dtype
from ..scene import Domain, Effects, Fluid, Scene, TimeControl
from .fluid_common import (
    NUMERICS,
    fluid_bounds,
    fluid_params,
    fluid_solver_from_scene,
    relative_l2,
    run_fluid,
    staggered_fields,
)
from .registry import Param, RunResult, SceneSpec, register

PARAMS = (
    (
        Param("n", 16, "-", "cells across the channel", int, 4, 1024),
        Param("dim", 2, "-", "number of dimensions", int, choices=(2, 3)),
        Param("t_end", 0.0, "s", "simulated time (0: 1.5 H^2/nu, converged to 1e-6)", float, 0.0),
        Param("mu", 0.1, "Pa s", "dynamic viscosity", float, 0.0, None, lo_open=True),
        Param("rho", 1.0, "kg/m^3", "fluid density", float, 0.0, None, lo_open=True),
        Param("height", 1.0, "m", "channel height H", float, 0.0, None, lo_open=True),
        Param(
            "g", 1.0, "m/s^2", "body force per unit mass along x", float, 0.0, None, lo_open=True
        ),
        Param("top", "no-slip", "-", "top wall type", str, choices=("no-slip", "free-slip")),
    )
    + tuple(p for p in NUMERICS if p.name != "diffusion")
    + (
        Param(
            "diffusion",
            "crank_nicolson",
            "-",
            "viscous term treatment",
            str,
            choices=("explicit", "crank_nicolson"),
        ),
    )
)


def _t_end(p):
    t = p["t_end"]
    if t > 0:
        return t
    scale = 4.0 if p["top"] == "free-slip" else 1.0  # slowest mode decays 4x slower
    return 1.5 * scale * p["height"] ** 2 * p["rho"] / p["mu"]


def build(p: dict) -> Scene:
    d, n, H = p["dim"], p["n"], p["height"]
    h = H / n
    cells = (max(4, n // 2), n, max(4, n // 4))[:d]
    lengths = tuple(c * h for c in cells)
    bc = (("periodic", "periodic"), ("no-slip", p["top"]), ("periodic", "periodic"))[:d]
    # Crank-Nicolson: 60 steps per viscous time H^2/nu keep time errors < 1e-5
    dt = 0.02 * H**2 * p["rho"] / p["mu"] if p["diffusion"] == "crank_nicolson" else None
    return Scene(
        name="poiseuille",
        effects=Effects(frozenset({"fluid", "advection", "body_force"})),
        time=TimeControl(t_end=_t_end(p), dt=dt, cfl=p["cfl"]),
        domain=Domain(lengths, cells, bc),
        fluid=Fluid(rho=p["rho"], mu=p["mu"]),
    )


def exact_profile(y, p):
    nu = p["mu"] / p["rho"]
    H = p["height"]
    if p["top"] == "free-slip":
        return p["g"] / (2 * nu) * y * (2 * H - y)
    return p["g"] / (2 * nu) * y * (H - y)


def run(scene: Scene, p: dict, progress: bool = True) -> RunResult:
    dtype = use_dtype(p["dtype"])
    d = scene.domain.ndim
    u_peak = float(
        exact_profile(jnp.asarray(p["height"] / 2 if p["top"] == "no-slip" else p["height"]), p)
    )
    grid, dt, n_steps, init_fn, step_fn = fluid_solver_from_scene(scene, p, u_max=u_peak)
    bf = [p["g"]] + [0.0] * (d - 1)
    u0 = tuple(jnp.zeros(grid.shape, dtype) for _ in range(d))
    state, series = run_fluid(
        grid,
        n_steps,
        init_fn,
        step_fn,
        fluid_params(scene, dtype, bf),
        u0,
        progress=progress,
        desc="poiseuille",
        bounds=fluid_bounds(scene, grid, dt),
    )
    y = grid.mesh(0, dtype)[1]
    exact = (exact_profile(y, p),) + tuple(jnp.zeros_like(y) for _ in range(d - 1))
    fields, attrs = staggered_fields(state, grid)
    metrics = {
        "l2_error": relative_l2(state.u, exact),
        "linf_error": float(jnp.max(jnp.abs(state.u[0] - exact[0]))) / u_peak,
        "u_centreline": float(jnp.max(state.u[0])),
        "max_divergence": float(series["max_div"].max()),
        "dt": dt,
    }
    return RunResult(
        metrics=metrics, steps=n_steps, series=series, fields=fields, attrs=attrs, state=state
    )


SPEC = register(
    SceneSpec("poiseuille", __doc__.splitlines()[0].split(": ", 1)[1], PARAMS, build, run)
)

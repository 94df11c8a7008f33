"""``taylor-green``: decaying Taylor-Green vortex in a periodic box (2D or 3D).

2D (exact Navier-Stokes solution, Taylor & Green 1937)::

    u =  U sin(kx) cos(ky) F(t),  v = -U cos(kx) sin(ky) F(t),
    F(t) = exp(-2 nu k^2 t),  k = 2 pi / L.

3D initial field ``u = U sin kx cos ky cos kz, v = -U cos kx sin ky cos kz,
w = 0``. Its Stokes-limit decay ``F(t) = exp(-3 nu k^2 t)`` is the analytic
reference, valid at low Reynolds number ``Re = U / (nu k)`` (the nonlinear
correction to the energy is O(Re^2) there); ``l2_error`` and ``ke_ratio``
compare against it.
"""

from __future__ import annotations

import math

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
    Param("n", 32, "-", "cells per axis", int, 4, 1024),
    Param("dim", 2, "-", "number of dimensions", int, choices=(2, 3)),
    Param("t_end", 1.0, "s", "simulated time", float, 0.0, None, lo_open=True),
    Param("mu", 0.05, "Pa s", "dynamic viscosity", float, 0.0, None, lo_open=True),
    Param("rho", 1.0, "kg/m^3", "fluid density", float, 0.0, None, lo_open=True),
    Param("length", 2 * math.pi, "m", "box side L", float, 0.0, None, lo_open=True),
    Param("u0", 1.0, "m/s", "velocity amplitude U", float, 0.0, None, lo_open=True),
) + NUMERICS


def build(p: dict) -> Scene:
    d = p["dim"]
    return Scene(
        name="taylor-green",
        effects=Effects(frozenset({"fluid", "advection"})),
        time=TimeControl(t_end=p["t_end"], cfl=p["cfl"]),
        domain=Domain((p["length"],) * d, (p["n"],) * d, (("periodic", "periodic"),) * d),
        fluid=Fluid(rho=p["rho"], mu=p["mu"]),
    )


def analytic(grid, t, p, dtype) -> tuple:
    """Analytic velocity at time ``t`` on the staggered grid (see module doc)."""
    d = grid.ndim
    k = 2 * math.pi / p["length"]
    nu = p["mu"] / p["rho"]
    decay = math.exp(-(2 if d == 2 else 3) * nu * k * k * t)
    out = []
    for a in range(d):
        x = grid.mesh(a, dtype)
        if d == 2:
            c = (jnp.sin(k * x[0]) * jnp.cos(k * x[1]), -jnp.cos(k * x[0]) * jnp.sin(k * x[1]))[a]
        else:
            cz = jnp.cos(k * x[2])
            c = (
                jnp.sin(k * x[0]) * jnp.cos(k * x[1]) * cz,
                -jnp.cos(k * x[0]) * jnp.sin(k * x[1]) * cz,
                jnp.zeros_like(x[0]),
            )[a]
        out.append(p["u0"] * decay * c)
    return tuple(out)


def run(scene: Scene, p: dict, progress: bool = True) -> RunResult:
    dtype = use_dtype(p["dtype"])
    grid, dt, n_steps, init_fn, step_fn = fluid_solver_from_scene(scene, p, u_max=p["u0"])
    u0 = analytic(grid, 0.0, p, dtype)
    state, series = run_fluid(
        grid,
        n_steps,
        init_fn,
        step_fn,
        fluid_params(scene, dtype),
        u0,
        progress=progress,
        desc="taylor-green",
        bounds=fluid_bounds(scene, grid, dt),
    )
    exact = analytic(grid, float(state.t), p, dtype)
    ke_exact = 0.5 * sum(float(jnp.sum(c**2)) for c in exact) * grid.cell_volume
    k = 2 * math.pi / p["length"]
    fields, attrs = staggered_fields(state, grid)
    metrics = {
        "l2_error": relative_l2(state.u, exact),
        "ke_ratio": float(series["kinetic_energy"][-1]) / ke_exact,
        "max_divergence": float(series["max_div"].max()),
        "reynolds": p["u0"] / (p["mu"] / p["rho"] * k),
        "dt": dt,
    }
    return RunResult(
        metrics=metrics, steps=n_steps, series=series, fields=fields, attrs=attrs, state=state
    )


SPEC = register(
    SceneSpec("taylor-green", __doc__.splitlines()[0].split(": ", 1)[1], PARAMS, build, run)
)

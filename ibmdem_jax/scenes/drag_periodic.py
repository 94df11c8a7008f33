"""``drag-periodic``: Stokes drag of a sphere in a triply periodic cube (a simple cubic array).

The sphere (diameter D) sits in a periodic cube of side L and the fluid is
driven by a uniform body force adjusted every step so that the mean
(superficial) velocity of the box, sphere interior included, stays at ``U``
(flow-rate control: ``G_n = (U - <u*>)/dt`` added uniformly; at steady state
``G = F / (rho L^3)``). The sphere may also be translated at a constant
velocity ``sphere_velocity`` along x through the grid (prescribed motion);
the relative superficial velocity is then ``U - sphere_velocity``.

Reference (Stokes flow): Hasimoto 1959 (J. Fluid Mech. 5, 317), extended by
Sangani & Acrivos 1982 (Int. J. Multiphase Flow 8, 343), which reproduces
Zick & Homsy 1982 (J. Fluid Mech. 115, 13) for the simple cubic array:

    K = F / (6 pi mu a U) = 1 / (1 - 1.7601 c^(1/3) + c - 1.5593 c^2
                                 + 3.9799 c^(8/3) - 3.0734 c^(10/3)),

with ``c = (pi/6) (D/L)^3`` the solid fraction.

Metrics: ``drag_over_stokes`` (K measured from the last step), ``hasimoto``
(K of the formula), ``reynolds`` (rho |U_rel| D / mu), ``force_oscillation``
(peak-to-peak / mean of the drag over the last ``measure_fraction`` of the
run), ``body_force`` (G at the end [m/s^2]).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..core.driver import rollout
from ..core.dtypes import use_dtype
from ..coupling import CoupledParams, make_coupled_step
from ..coupling.models import PrescribedMotion
from ..dem import DEMParams, make_particles
from ..fluid import FluidParams, StaggeredGrid
from ..scene import Domain, Effects, Fluid, Particles, Scene, TimeControl
from .common import forcing_part
from .registry import FORCING_PARAMS, Param, RunResult, SceneSpec, register

PARAMS = (
    Param("diameter", 1e-3, "m", "sphere diameter D", float, 0.0, None, lo_open=True),
    Param(
        "box_over_d", 3.0, "-", "cube side L / D (L is rounded to whole cells)", float, 1.5, 20.0
    ),
    Param("resolution", 8, "-", "cells per diameter D/dx", int, 5, 64),
    Param("mu", 1.0, "Pa s", "dynamic viscosity", float, 0.0, None, lo_open=True),
    Param("rho_f", 1000.0, "kg/m^3", "fluid density", float, 0.0, None, lo_open=True),
    Param("U", 1e-4, "m/s", "mean superficial fluid velocity along x", float),
    Param("sphere_velocity", 0.0, "m/s", "prescribed sphere velocity along x", float),
    Param(
        "offset",
        (0.0, 0.0, 0.0),
        "cells",
        "sphere centre offset from the box centre",
        tuple,
        -1.0,
        1.0,
        length=3,
    ),
    Param(
        "diffusion_number", 0.5, "-", "nu dt / dx^2 (Crank-Nicolson)", float, 0.0, 2.0, lo_open=True
    ),
    Param(
        "viscous_times",
        12.0,
        "-",
        "run length in units of L^2 / (4 pi^2 nu)",
        float,
        0.0,
        None,
        lo_open=True,
    ),
    Param("advection", False, "-", "include the nonlinear advection term", bool),
    *FORCING_PARAMS,
    Param(
        "measure_fraction",
        0.5,
        "-",
        "last part of the run for force_oscillation",
        float,
        0.0,
        1.0,
        lo_open=True,
    ),
    Param("dtype", "float64", "-", "floating-point precision", str, choices=("float32", "float64")),
    Param("solver", "fft", "-", "pressure solver", str, choices=("fft", "cg")),
)


def hasimoto(c: float) -> float:
    """Drag ratio K(c) of a simple cubic array in Stokes flow (module doc)."""
    return 1.0 / (
        1
        - 1.7601 * c ** (1 / 3)
        + c
        - 1.5593 * c**2
        + 3.9799 * c ** (8 / 3)
        - 3.0734 * c ** (10 / 3)
    )


def _timing(p: dict, h: float, L: float) -> tuple[float, int]:
    nu = p["mu"] / p["rho_f"]
    dt = p["diffusion_number"] * h * h / nu
    n_steps = max(2, int(math.ceil(p["viscous_times"] * L * L / (4 * math.pi**2 * nu) / dt)))
    return dt, n_steps


def build(p: dict) -> Scene:
    D, res = p["diameter"], p["resolution"]
    h = D / res
    n = max(4, int(round(p["box_over_d"] * res)))
    L = n * h
    centre = np.full(3, L / 2) + np.asarray(p["offset"]) * h
    fx = {"fluid", "ibm"} | ({"advection"} if p["advection"] else set())
    return Scene(
        name="drag-periodic",
        effects=Effects(frozenset(fx)),
        time=TimeControl(t_end=_timing(p, h, L)[0] * _timing(p, h, L)[1]),
        domain=Domain((L,) * 3, (n,) * 3, (("periodic", "periodic"),) * 3),
        fluid=Fluid(rho=p["rho_f"], mu=p["mu"]),
        particles=Particles(
            position=centre[None],
            velocity=np.array([[p["sphere_velocity"], 0.0, 0.0]]),
            omega=np.zeros((1, 3)),
            radius=np.array([D / 2]),
            density=np.array([2 * p["rho_f"]]),
            fixed=(True,),
        ),
    )


def run(scene: Scene, p: dict, progress: bool = True) -> RunResult:
    dtype = use_dtype(p["dtype"])
    grid = StaggeredGrid.from_domain(scene.domain)
    h, L = grid.spacing[0], grid.lengths[0]
    dt, n_steps = _timing(p, h, L)
    radius = float(scene.particles.radius[0])
    init, step = make_coupled_step(
        grid,
        dt,
        radius_max=radius,
        motion=PrescribedMotion(),
        advection_scheme="central" if "advection" in scene.effects else None,
        diffusion="crank_nicolson",
        solver=p["solver"],
        forcing=forcing_part(p),
    )
    prm = CoupledParams(
        FluidParams(
            jnp.asarray(p["rho_f"], dtype), jnp.asarray(p["mu"], dtype), jnp.zeros(3, dtype)
        ),
        DEMParams(dtype=dtype),
        jnp.asarray([2 * p["rho_f"]], dtype),
        jnp.zeros(3, dtype),
    )
    sp = scene.particles
    parts = make_particles(sp.position, sp.radius, sp.density, vel=sp.velocity, dtype=dtype)
    U = p["U"]
    u0 = (
        jnp.full(grid.shape, U, dtype),
        jnp.zeros(grid.shape, dtype),
        jnp.zeros(grid.shape, dtype),
    )
    state = init(u0, parts, prm)

    def controlled(s):
        s = step(s, prm)
        u = s.fluid.u
        return eqx.tree_at(lambda q: q.fluid.u, s, (u[0] + (U - jnp.mean(u[0])),) + tuple(u[1:]))

    def observe(s):
        return {"t": s.fluid.t, "drag": s.drag[0], "x": s.particles.pos[0, 0]}

    state, series = rollout(
        controlled, state, n_steps, observe=observe, progress=progress, desc="drag-periodic"
    )
    u_rel = U - p["sphere_velocity"]
    a = radius
    drag = series["drag"][:, 0]
    K = float(drag[-1]) / (6 * math.pi * p["mu"] * a * u_rel)
    m0 = int(n_steps * (1 - p["measure_fraction"]))
    tail = drag[m0:]
    c = (4 / 3) * math.pi * a**3 / L**3
    metrics = {
        "drag_over_stokes": K,
        "hasimoto": hasimoto(c),
        "solid_fraction": c,
        "reynolds": p["rho_f"] * abs(u_rel) * 2 * a / p["mu"],
        "force_oscillation": float((tail.max() - tail.min()) / abs(tail.mean())),
        "cells_crossed": float(abs(series["x"][-1] - series["x"][m0]) / h),
        "body_force": float(drag[-1]) / (p["rho_f"] * L**3),
        "dt": dt,
    }
    attrs = {"spacing": grid.spacing, "bc": str(grid.bc), "box": L}
    return RunResult(metrics=metrics, steps=n_steps, series=series, attrs=attrs, state=state)


SPEC = register(
    SceneSpec("drag-periodic", __doc__.splitlines()[0].split(": ", 1)[1], PARAMS, build, run)
)

"""The ``rebound`` scene run on the ODE tier: series shaped like the resolved run's.

:func:`simulate_ode` reads the resolved scene's parameter dict (keys of
``scenes/settling_params.py``) and returns the series that
``scenes.settling.observe`` produces for one sphere, sampled at the end of
each outer step of the resolved run (``t = dt, 2 dt, ..., t_end``, with the
resolved run's own ``dt`` unless ``dt_out`` is given):

- the prescribed approach (``approach_length`` at ``release_velocity``, from
  ``release_height``) is the analytic constant-velocity motion over the
  first ``n_pre = round(t_approach / dt)`` samples, as in
  ``coupling.assemble``; its ``force`` is the model's steady viscous force;
- the ODE then starts free at the release point, ``t = n_pre dt``, gap
  ``release_height - R - release_velocity n_pre dt``, ``w0 = -release_velocity``;
- ``vz_min``/``vz_max``: the extrema of w over each output interval, from
  the Hermite interpolant of the solver's steps (:mod:`.extrema`), so a
  contact (~t_c) inside an interval is seen;
- ``force``: the dynamic fluid force ``F_visc - C_M rho_f V dw/dt`` (buoyancy
  excluded, as the resolved ``F_s``; it includes the film part, which the
  resolved run's DEM applies outside ``F_s``);
- x (and y) of the position: the centre of the grid-rounded box; the
  axisymmetric geometry gives (r, z) = (0, z).

The ODE runs in float64 whatever the scene's ``dtype`` (it is cheap and its
tolerances need it). Lateral walls and the box's finite height are not
modelled (an unbounded fluid above an infinite wall).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .model import accel, branch_of, hydro_force, viscous_force
from .params import ode_params_from_scene
from .solve import ode_solve

#: Solver settings of :func:`simulate_ode` (rtol; atol in m and m/s; phases: 5 a bounce).
RTOL, ATOL, N_PHASES = 1e-8, 1e-12, 40


def max_steps_for(t_end: float, t_c: float) -> int:
    """Steps per phase: a sphere resting in contact takes ~3 explicit steps per t_c
    (the spring's stability limit), so ``max(4096, 4 t_end / t_c)``."""
    return max(4096, int(4 * t_end / t_c))


def resolved_time_axis(p: dict, dt_out: float | None = None) -> tuple[float, int, int]:
    """``(dt, n_steps, n_pre)`` of the resolved run of ``p`` (``coupling.assemble``),
    or with the output interval ``dt_out`` [s] (rounded to whole steps of ``t_end``)."""
    t_end = float(p["t_end"])
    if dt_out is None:
        from ..coupling.assemble import natural_dt
        from ..scenes.settling import build

        dt_out = natural_dt(build(p, name="rebound"))
    n_steps = max(1, int(math.ceil(t_end / float(dt_out) - 1e-9)))
    dt = t_end / n_steps
    t_app = 0.0
    if p["approach_length"] > 0:
        if p["release_velocity"] <= 0:
            raise ValueError(
                f"approach_length = {p['approach_length']!r} m needs release_velocity > 0; "
                f"got {p['release_velocity']!r} m/s"
            )
        t_app = p["approach_length"] / p["release_velocity"]
    n_pre = min(int(round(t_app / dt)), n_steps)
    return dt, n_steps, n_pre


def _box_centre(p: dict, axi: bool) -> tuple:
    if axi:
        return (0.0,)
    box = tuple(float(x) for x in p["box"])
    if len(box) != 3:
        raise ValueError(f"box = {box!r}: the ODE tier models a sphere; give (Lx, Ly, Lz)")
    h = p["diameter"] / p["resolution"] if "resolution" in p else None
    lengths = box if h is None else tuple(max(4, int(round(L / h))) * h for L in box)
    return tuple(L / 2 for L in lengths[:2])


def _approach(prm, z_start, u, t) -> dict:
    """The prescribed constant-velocity approach at the sample times ``t``."""
    gap = z_start - u * t
    g = jnp.asarray(gap)
    force = viscous_force(prm, g, -u, branch_of(prm, g, -u))
    const = np.full(t.shape, -u)
    return dict(gap=gap, w=const, vz_min=const, vz_max=const, force=np.asarray(force))


def _free(prm, z0, w0, t0, t, max_steps) -> tuple[dict, dict]:
    """The ODE from ``(z0, w0)`` at ``t0``, sampled at ``t``: (series part, run info)."""
    sol = ode_solve(
        prm,
        z0,
        w0,
        t,
        t0=t0,
        rtol=RTOL,
        atol=ATOL,
        max_steps=max_steps,
        n_phases=N_PHASES,
        extrema=True,
    )
    br = branch_of(prm, sol.gap, sol.w)
    force = hydro_force(prm, sol.gap, sol.w, accel(prm, sol.gap, sol.w, br), br)
    part = dict(gap=sol.gap, w=sol.w, vz_min=sol.w_min, vz_max=sol.w_max, force=force)
    used = np.asarray(sol.phase_t1 > sol.phase_t0)
    run = dict(solver_steps=int(sol.n_steps), phases=int(used.sum()))
    return {k: np.asarray(v) for k, v in part.items()}, run


def simulate_ode(p: dict, dt_out: float | None = None) -> tuple[dict, dict]:
    """Run the rebound case of ``p`` on the ODE tier: ``(series, info)``.

    ``series``: numpy arrays keyed as ``scenes.settling.observe`` (module doc):
    ``t`` (T,), ``position`` (T, d), ``velocity`` (T, d), ``omega`` (T, 3),
    ``gap`` (T,), ``force`` (T, d), ``vz_min`` (T,), ``vz_max`` (T,), with
    d = 3 (d = 2 for ``geometry = 'axisymmetric'``). ``info``: ``dt`` (output
    interval [s]), ``n_steps`` (T), ``n_pre`` (samples in the prescribed
    approach), ``n_sub`` (1), ``t_release`` [s], ``gap_release`` [m],
    ``solver_steps`` and ``phases`` (of the ODE run).
    """
    axi = p.get("geometry", "3d") == "axisymmetric"
    centre = _box_centre(p, axi)
    dt, n_steps, n_pre = resolved_time_axis(p, dt_out)
    R, u = 0.5 * p["diameter"], float(p["release_velocity"])
    t = dt * np.arange(1, n_steps + 1)
    t_rel = n_pre * dt
    z_start = p["release_height"] - R
    z_rel = z_start - u * t_rel
    run = dict(solver_steps=0, phases=0)
    with jax.enable_x64(True):
        prm = ode_params_from_scene(p)
        parts = [_approach(prm, z_start, u, t[:n_pre])]
        if n_pre < n_steps:
            steps = max_steps_for(p["t_end"], p["t_c"])
            part, run = _free(prm, z_rel, -u, t_rel, t[n_pre:], steps)
            parts.append(part)
    cols = {k: np.concatenate([q[k] for q in parts]) for k in parts[0]}
    zeros = np.zeros((n_steps, len(centre)))
    series = {
        "t": t,
        "position": np.concatenate([zeros + np.asarray(centre), (cols["gap"] + R)[:, None]], 1),
        "velocity": np.concatenate([zeros, cols["w"][:, None]], 1),
        "omega": np.zeros((n_steps, 3)),
        "gap": cols["gap"],
        "force": np.concatenate([zeros, cols["force"][:, None]], 1),
        "vz_min": cols["vz_min"],
        "vz_max": cols["vz_max"],
    }
    info = dict(dt=dt, n_steps=n_steps, n_pre=n_pre, n_sub=1, t_release=t_rel, gap_release=z_rel)
    info.update(run)
    return series, info

"""Where the coupled IBM/DEM step spends its time: a per-stage breakdown.

    python benchmarks/run.py coupled [--quick] [--json FILE]

Cases (float32, the scenes' own dt and DEM substeps):

- ``rebound_3d``: one sphere at D/dx = 20 (``--quick``: 8) in the 3D
  geometry of the rebound scene (the Gondret St = 152 case of
  ``benchmarks/accuracy_cases.py``: 4 D x 4 D x 7 D box, lateral walls);
- ``rebound_axisymmetric``: the same case on the (r, z) tier, D/dx = 20;
- ``inclined_plane``: the paper's 250-grain bed at D/dx = 10 (``--quick``:
  5), 10 D x 3 D x 10 D.

Method. Each case assembles the scene's step (``coupling.assemble``), and a
fluid-only step of the same grid and dt (the scene's effects without
``ibm`` and the particles: the same advection, Crank-Nicolson diffusion and
pressure projection). Both are compiled once as a ``lax.scan`` of K steps;
one such rollout is run first and its end state (the flow and the particles
already moving) is the input of every timing. Then:

1. whole step: the wall time of the K-step rollout / K, coupled and
   fluid-only timed in turns, median of repeats; ``1 - t_fluid/t_coupled``
   is the wall-clock share of everything the particles add (IBM, DEM and
   their assembly): the ``ibm_dem_share_wall`` and, for the inclined plane,
   the ratio ``coupled_over_fluid`` (target <= 2); the wall-clock share
   counts the implicit-forcing Helmholtz solve (``ibm_implicit_solve``, a
   full-grid solve the IBM adds), ``ibm_kernels_dem_share_profile`` leaves
   it out;
2. stage breakdown: one rollout of the same executable under
   ``jax.profiler`` (:mod:`benchmarks.op_profile`): the exclusive time of
   every executed HLO op, attributed to the innermost named stage of its
   ``op_name`` (:data:`STAGES`). Shares are of the summed op time (CPU time
   over all threads, so it may exceed the wall time); "other" holds ops
   outside every stage (loop control, copies XLA inserts). The profiler's
   own cost per op event inflates stages made of many tiny ops (the DEM
   substeps on the small axisymmetric grid): there the wall-clock share of
   step 1 is the one to trust.

Target: IBM and DEM together at most 30 % of the step (rebound cases).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import equinox as eqx
import jax

from benchmarks.common import RESULTS, machine, write_json
from benchmarks.op_profile import by_stage, hlo_scopes, op_times

#: Innermost ``jax.named_call`` scope -> stage of the breakdown.
STAGES = {
    "advection_central": "advection",
    "advection_van_leer": "advection",
    "implicit_solve": "diffusion",
    "viscous_explicit": "diffusion",
    "projection": "pressure",
    "body_force": "fluid_other",
    "navier_stokes_ab2": "fluid_other",
    "ibm_forcing": "ibm_forcing",
    "ibm_implicit_solve": "ibm_implicit_solve",
    "ibm_windows": "ibm_windows",
    "internal_momentum": "internal_momentum",
    "force_integration": "force_integration",
    "hydro_force": "force_integration",
    "dem_substeps": "dem_substeps",
    "ibm_dem_step": "step_other",
}

#: Stage -> group of the summary.
GROUPS = {
    "advection": "fluid",
    "diffusion": "fluid",
    "pressure": "fluid",
    "fluid_other": "fluid",
    "ibm_forcing": "ibm",
    "ibm_implicit_solve": "ibm",
    "ibm_windows": "ibm",
    "internal_momentum": "ibm",
    "force_integration": "dem",
    "dem_substeps": "dem",
    "step_other": "other",
    "other": "other",
}

IBM_DEM_TARGET = 0.30
RATIO_TARGET = 2.0


def _fluid_only(scene):
    """The scene's fluid alone: its effects without the IBM and the particles."""
    from ibmdem_jax.scene import Effects

    keep = {"fluid", "advection", "body_force", "gravity"} & set(scene.effects.names)
    return eqx.tree_at(lambda s: s.effects, scene, Effects(frozenset(keep)))


def rebound_scene(resolution: int, geometry: str):
    from benchmarks.accuracy_cases import rebound_params
    from ibmdem_jax.scenes import registry

    spec = registry.get("rebound")
    prm = rebound_params(152, resolution, geometry=geometry, approach_length=0.0)
    return spec.build(spec.resolve(**prm, dtype="float32"))


def inclined_scene(resolution: int):
    from ibmdem_jax.scenes import registry

    spec = registry.get("inclined-plane")
    return spec.build(spec.resolve(resolution=resolution, dtype="float32", t_end=0.01))


def _rollout(sim, k: int):
    def roll(state, params):
        return jax.lax.scan(lambda s, _: (sim.step(s, params), None), state, None, length=k)[0]

    return roll


def _compiled(sim, k: int):
    t0 = time.perf_counter()
    comp = jax.jit(_rollout(sim, k)).lower(sim.state, sim.params).compile()
    compile_s = time.perf_counter() - t0
    state = jax.block_until_ready(comp(sim.state, sim.params))  # warm-up: a running state
    return comp, state, compile_s


def _interleaved(calls: dict, repeats: int) -> dict:
    times = {name: [] for name in calls}
    for _ in range(repeats):
        for name, (comp, args) in calls.items():
            t0 = time.perf_counter()
            jax.block_until_ready(comp(*args))
            times[name].append(time.perf_counter() - t0)
    return times


def bench_case(name: str, scene, k: int, repeats: int) -> dict:
    from ibmdem_jax.coupling.assemble import make_simulation

    sim = make_simulation(scene)
    fsim = make_simulation(_fluid_only(scene), dt=sim.dt)
    assert fsim.kind == "fluid" and fsim.grid.shape == sim.grid.shape
    comp, state, c_s = _compiled(sim, k)
    fcomp, fstate, fc_s = _compiled(fsim, k)
    wall = _interleaved(
        {"coupled": (comp, (state, sim.params)), "fluid": (fcomp, (fstate, fsim.params))},
        repeats,
    )
    t_c = statistics.median(wall["coupled"]) / k
    t_f = statistics.median(wall["fluid"]) / k
    scopes = hlo_scopes(comp.as_text())
    ops = op_times(comp, state, sim.params)
    stages = by_stage(ops, scopes, STAGES)
    total = sum(stages.values())
    groups = {}
    for st, t in stages.items():
        groups[GROUPS.get(st, "other")] = groups.get(GROUPS.get(st, "other"), 0.0) + t
    ibm_dem = (groups.get("ibm", 0.0) + groups.get("dem", 0.0)) / total
    out = {
        "case": name,
        "grid": list(sim.grid.shape),
        "cells": math.prod(sim.grid.shape),
        "particles": int(scene.particles.count),
        "dt": sim.dt,
        "n_sub": sim.n_sub,
        "steps_per_rollout": k,
        "repeats": repeats,
        "compile_s": {"coupled": c_s, "fluid": fc_s},
        "step_ms": 1e3 * t_c,
        "fluid_step_ms": 1e3 * t_f,
        "times_ms": {n: [1e3 * x / k for x in v] for n, v in wall.items()},
        "coupled_over_fluid": t_c / t_f,
        "ibm_dem_share_wall": 1.0 - t_f / t_c,
        "method": "wall: K-step scan, coupled and fluid-only in turns; stages: jax.profiler "
        "exclusive HLO op times by innermost named_call scope",
        "profile_op_ms_per_step": 1e3 * total / k,
        "stages_ms": {s: 1e3 * t / k for s, t in sorted(stages.items(), key=lambda x: -x[1])},
        "stage_shares": {s: t / total for s, t in stages.items()},
        "group_shares": {g: t / total for g, t in groups.items()},
        "ibm_dem_share_profile": ibm_dem,
        "ibm_kernels_dem_share_profile": ibm_dem - stages.get("ibm_implicit_solve", 0.0) / total,
    }
    return out


def _print(r: dict) -> None:
    print(
        f"{r['case']}: grid {r['grid']}, N = {r['particles']}, n_sub = {r['n_sub']}: "
        f"{r['step_ms']:.2f} ms/step, fluid alone {r['fluid_step_ms']:.2f} ms "
        f"(x{r['coupled_over_fluid']:.2f}); IBM+DEM share: wall "
        f"{100 * r['ibm_dem_share_wall']:.0f} %, profile {100 * r['ibm_dem_share_profile']:.0f} %",
        flush=True,
    )
    for s, ms in r["stages_ms"].items():
        print(f"    {s:20s} {ms:9.3f} ms  {100 * r['stage_shares'][s]:5.1f} %")
    print(
        f"    {'sum of op times':20s} {r['profile_op_ms_per_step']:9.3f} ms "
        f"(wall {r['step_ms']:.3f})"
    )


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py coupled")
    ap.add_argument("--quick", action="store_true", help="3D rebound D/dx 8, bed D/dx 5")
    ap.add_argument("--json", default=str(RESULTS / "coupled.json"))
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--cases", default="rebound_3d,rebound_axisymmetric,inclined_plane")
    args = ap.parse_args(argv)
    quick = args.quick
    repeats = args.repeats or (2 if quick else 5)
    cases = [
        ("rebound_3d", lambda: rebound_scene(8 if quick else 20, "3d"), 1 if quick else 4),
        ("rebound_axisymmetric", lambda: rebound_scene(20, "axisymmetric"), 10 if quick else 20),
        ("inclined_plane", lambda: inclined_scene(5 if quick else 10), 1 if quick else 4),
    ]
    rows = []
    for name, build, k in cases:
        if name not in args.cases.split(","):
            continue
        r = bench_case(name, build(), k, repeats)
        _print(r)
        rows.append(r)
    out = {"benchmark": "coupled", "dtype": "float32", "machine": machine(), "cases": rows}
    out["summary"] = summary_rows(out)
    path = write_json(out, args.json)
    print(f"wrote {path}")
    return out


def summary_rows(results: dict) -> list[dict]:
    """Flat rows (case, metric, value, target, met) for the suite table."""
    rows = []
    for r in results["cases"]:
        c = r["case"]
        rows.append(dict(case=c, metric="step_ms", value=r["step_ms"], target=None, met=None))
        if c.startswith("rebound"):
            keys = ("ibm_dem_share_wall", "ibm_dem_share_profile", "ibm_kernels_dem_share_profile")
            for key in keys:
                v = r[key]
                rows.append(
                    dict(
                        case=c,
                        metric=key,
                        value=v,
                        target=f"<= {IBM_DEM_TARGET}",
                        met=v <= IBM_DEM_TARGET,
                    )
                )
        else:
            v = r["coupled_over_fluid"]
            rows.append(
                dict(
                    case=c,
                    metric="coupled_over_fluid",
                    value=v,
                    target=f"<= {RATIO_TARGET}",
                    met=v <= RATIO_TARGET,
                )
            )
        for g, v in r["group_shares"].items():
            rows.append(dict(case=c, metric=f"share_{g}", value=v, target=None, met=None))
    return rows


if __name__ == "__main__":
    main()

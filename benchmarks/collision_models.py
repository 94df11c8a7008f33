"""Collision models compared on the same runs: added mass against a stretched contact.

    python benchmarks/run.py collision_models [--quick] [--json FILE] [--parts ...]

Two ways to couple a contact that lasts t_c = 1e-4 s (the paper's) with a
fluid step dt ~ 1.7e-4 s (``scenes.settling``, ``collision``):

- ``added_mass``: the contact lasts t_c inside one fluid step; the DEM
  carries (rho_p + C_M rho_f) V and the held force adds C_M rho_f V
  (U^n - U^{n-1})/dt (``coupling.models.MeasuredInternal``), C_M = 1/2;
- ``stretched``: the contact lasts t_c_eff = max(t_c, N_c dt) with e_max
  kept (Kempe & Froehlich 2012; Costa et al. 2015), so the resolved fluid
  follows the collision over N_c steps; C_M is 0 or 1/2 (measured).

Parts (each scene run in a fresh process: the wall time includes compilation;
the axisymmetric tier at D/dx = 20, 8 D cylinder, the paper's contact
parameters e_max = 0.97, t_c = 1e-4 s, eta/R = 4e-4, as the input):

1. ``tune``: N_c in (5, 10, 20) x C_M in (0, 1/2) on both Gondret
   trajectories; N_c and C_M are chosen on one trajectory (the sum of the
   absolute first-apex and second-impact-time errors) and the choice is
   scored on the other, both ways round;
2. ``gondret``: the two models (stretched with the St 27-tuned choice) on
   St 27 and St 152: first apex, second impact time (``observables``, read
   the same way off the data and the run), experiment-defined restitution,
   wall time, dt and DEM substeps;
3. ``sweep``: the restitution over St = 10..1000 (viscosity varied, the
   St 152 sphere; one vmapped batch per model, D/dx = 12) against the trend
   e_max exp(-35/St) (Legendre et al. 2006), for the added mass, the tuned
   stretched model and N_c = 10, C_M = 1/2;
4. ``3d``: St 27 and St 152 on the 3D tier at D/dx = 12, both models;
5. ``wall`` (not in the default parts; ``--json`` to keep the file): the
   added mass with each wall's potential-flow increment
   (``wall_added_mass``, C_M 0.803 at contact; no tuned parameter) on both
   Gondret cases and the St = 10..1000 sweep;
6. ``separation`` (not in the default parts; ``--json`` to keep the file):
   the wall added mass with eq. (6) times s while the gap opens, s in
   :data:`SEPARATION`, on St 27. s is chosen there by the larger of the
   |first-apex| and |second-impact| errors (the acceptance's form: both
   within 5 %); the choice is run on the held-out St 152, on the St sweep
   and on the 3D tier at D/dx = 16. That choice is the scenes' default;
7. ``phase3d`` and ``phase`` (not in the default parts; ``--json`` to keep
   the file): the scenes' default on the 3D tier at D/dx = 16 (``phase3d``)
   or the axisymmetric tier at D/dx = 20 (``phase``) with the t_end values of
   :data:`PHASE_T_END`, which change dt by under 0.1 % and so move where the
   contact falls within a fluid step: the spread that the phase leaves on
   each count (``--width``: the duct's side over D, default the tier's;
   ``--lub-form`` and ``--separation``: eq. (6)'s form and s, default the
   scenes');
8. ``paper3d`` (not in the default parts; ``--json`` to keep the file): the
   scenes' default on the 3D tier at the paper's D/dx = 20 in an 8 D duct
   (the axisymmetric tier's confinement), both cases; a run takes 21-23
   minutes alone on 2 cores;
9. ``timing``: the cost of one coupled step (St 152, axisymmetric D/dx = 20
   and 3D D/dx = 12), both models timed in turns (``time_interleaved``), so
   that the machine's load hits both alike: the speed-up of fewer substeps.

Results: ``benchmarks/results/collision_models.json``.
"""

from __future__ import annotations

import argparse
import time

from benchmarks.accuracy_cases import run_isolated
from benchmarks.common import RESULTS, machine, write_json

#: the plain added mass (isolated sphere's C_M, no wall increment, cavitating film)
ADDED_MASS = {
    "collision": "added_mass",
    "added_mass": 0.5,
    "wall_added_mass": False,
    "lub_separation": 0.0,
}
WALL = dict(ADDED_MASS, wall_added_mass=True)
#: the scenes' default collision treatment (wall added mass, s = 0.24, eq. (6) as written)
DEFAULT = dict(WALL, lub_separation=0.24, lub_form="paper")
#: the separation factor s of eq. (6) scanned with the wall added mass (part ``separation``)
SEPARATION = (0.0, 0.1, 0.2, 0.225, 0.24, 0.25, 0.3)
STEPS = (5, 10, 20)
C_M = (0.0, 0.5)
SWEEP_ST = (10.0, 30.0, 100.0, 300.0, 1000.0)
#: t_end [s] of parts ``phase3d`` and ``phase``: dt within 0.1 %, the contact at other phases
PHASE_T_END = {27: (0.10, 0.105, 0.11), 152: (0.11505, 0.12, 0.12005)}
#: long enough for the second impact (St 27 ~ 42 ms, St 152 ~ 83 ms after the first)
T_END = {27: 0.11, 152: 0.12}


def stretched(n_c: int, c_m: float) -> dict:
    return dict(ADDED_MASS, collision="stretched", collision_steps=n_c, added_mass=c_m)


def walled(s: float) -> dict:
    """The wall added mass with eq. (6) times ``s`` while the gap opens."""
    return dict(WALL, lub_separation=s)


def gondret_run(
    st: int,
    model: dict,
    geometry="axisymmetric",
    res: int = 20,
    t_end: float | None = None,
    width: float | None = None,
    timeout: float = 1800.0,
) -> dict:
    """One Gondret case with ``model``'s parameters: errors against the data
    (``t_end`` [s]: default :data:`T_END`; ``width``: the duct's side over D,
    default 8 axisymmetric, 4 in 3D; ``timeout`` [s] of the child process)."""
    from ibmdem_jax.data import measured_rebound

    if width is None:
        width = 8.0 if geometry == "axisymmetric" else 4.0
    extra = dict(model, box_width=width, t_end=T_END[st] if t_end is None else t_end)
    job = dict(kind="rebound", st=st, geometry=geometry, resolution=res, extra=extra)
    r = run_isolated(job, timeout=timeout)
    m, d = r["metrics"], measured_rebound(st)
    t2 = m.get("second_impact_time")
    row = {
        "st": st,
        "geometry": geometry,
        "resolution": res,
        "width": width,
        "model": model,
        "apex_m": m["apex_gap"],
        "apex_error": r["error"],
        "second_impact_s": t2,
        "second_impact_error": None if t2 is None else t2 / d["second_impact_time"] - 1,
        "restitution": m["restitution"],
        "measured_restitution": d["restitution"],
        "rebound_velocity": m["rebound_velocity"],
        "measured_rebound_velocity": d["rebound_velocity"],
        "gap_rms_over_D": r["gap_rms_over_D"],
        "dt": m["dt"],
        "t_end": extra["t_end"],
        "frame_restitution": m.get("frame_restitution"),
        "substeps": m["substeps"],
        "steps": r["steps"],
        "wall_s": r["wall_s"],
    }
    print(
        f"St {st:3d} {geometry} D/dx {res} {model}: apex {r['error']:+.3f}, second impact "
        f"{row['second_impact_error']}, e {m['restitution']:.3f} (data "
        f"{d['restitution']:.3f}), n_sub {m['substeps']}, wall {r['wall_s']:.1f} s",
        flush=True,
    )
    return row


def _errors(row: dict) -> tuple[float, float] | None:
    """(|first-apex error|, |second-impact-time error|), None without a second impact."""
    if row["second_impact_error"] is None:
        return None
    return abs(row["apex_error"]), abs(row["second_impact_error"])


def score(row: dict) -> float:
    """|first-apex error| + |second-impact-time error| (inf without a second impact)."""
    e = _errors(row)
    return float("inf") if e is None else sum(e)


def tune(rows: list[dict]) -> list[dict]:
    """Pick (N_c, C_M) on one trajectory, score it on the other, both ways."""
    out = []
    for train, test in ((27, 152), (152, 27)):
        cand = [r for r in rows if r["st"] == train and r["model"]["collision"] == "stretched"]
        best = min(cand, key=score)["model"]
        held = next(r for r in rows if r["st"] == test and r["model"] == best)
        out.append(
            {
                "tuned_on": train,
                "validated_on": test,
                "model": best,
                "train_score": score(min(cand, key=score)),
                "held_out_apex_error": held["apex_error"],
                "held_out_second_impact_error": held["second_impact_error"],
                "held_out_score": score(held),
            }
        )
    return out


def sweep(model: dict, res: int) -> dict:
    """Restitution over :data:`SWEEP_ST` in one vmapped batch (module doc, part 3)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from ibmdem_jax.data import E_DRY, RHO_STEEL, legendre_trend
    from ibmdem_jax.jobs.rebound_sweep import case_params
    from ibmdem_jax.scenes import registry
    from ibmdem_jax.scenes.batch import simulate_batch

    spec = registry.get("rebound")
    base = dict(case_params(152, res, "axisymmetric"), t_end=0.045, **model)
    v, D = base["release_velocity"], base["diameter"]
    sets = [spec.resolve(**dict(base, mu=RHO_STEEL * v * D / (9 * st))) for st in SWEEP_ST]
    t0 = time.perf_counter()
    _, metrics, info = simulate_batch("rebound", sets, progress=False)
    wall = time.perf_counter() - t0
    e = [m["restitution"] for m in metrics]
    st_sim = [m["stokes_dry"] for m in metrics]
    trend = [float(E_DRY * legendre_trend(s)) for s in st_sim]
    print(f"sweep {model}: e = {e} at St {st_sim}; trend {trend}; wall {wall:.1f} s", flush=True)
    return {
        "model": model,
        "resolution": res,
        "target_st": list(SWEEP_ST),
        "stokes_dry": st_sim,
        "restitution": e,
        "trend": trend,
        "rms_minus_trend": float(
            sum((a - b) ** 2 for a, b in zip(e, trend) if a is not None) / len(e)
        )
        ** 0.5,
        "wall_s": wall,
        "dt": info["dt"],
        "substeps": info["n_sub"],
    }


def worst(row: dict) -> float:
    """max(|first-apex error|, |second-impact-time error|) (inf without a second impact)."""
    e = _errors(row)
    return float("inf") if e is None else max(e)


def separation(quick: bool = False) -> dict:
    """Part 6 (module doc): s tuned on St 27, validated on St 152, the sweep and 3D."""
    rows = [gondret_run(27, walled(s)) for s in SEPARATION]
    best = min(rows, key=worst)["model"]
    out = {"tune_rows": rows, "criterion": "max(|apex error|, |second impact error|)"}
    out["chosen"] = best
    out["validated"] = gondret_run(152, best)
    if not quick:
        out["sweep"] = sweep(best, 12)
        out["3d"] = [gondret_run(st, best, "3d", 16) for st in (27, 152)]
    return out


def step_timing(models: dict, geometry: str, res: int, repeats: int = 20) -> dict:
    """Median time [s] of one free coupled step per model (module doc, part 5)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from benchmarks.accuracy_cases import rebound_params
    from benchmarks.common import time_interleaved
    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.scenes import registry

    spec = registry.get("rebound")
    width = 8.0 if geometry == "axisymmetric" else 4.0
    fns, info = {}, {}
    for name, model in models.items():
        p = spec.resolve(**rebound_params(152, res, geometry, width, **model))
        sim = make_simulation(spec.build(p))
        fns[name] = (lambda s, sim=sim: sim.step(s, sim.params), sim.state)
        info[name] = {"substeps": sim.n_sub, "dt": sim.dt}
    times = time_interleaved(fns, repeats)
    out = {"geometry": geometry, "resolution": res}
    for name in models:
        out[name] = dict(info[name], median_s=times[name]["median_s"], min_s=times[name]["min_s"])
    names = list(models)
    out["speedup"] = out[names[0]]["median_s"] / out[names[1]]["median_s"]
    print(f"step timing {geometry} D/dx {res}: {out}", flush=True)
    return out


def main(argv=None) -> dict:
    desc = __doc__.splitlines()[0]
    ap = argparse.ArgumentParser(prog="run.py collision_models", description=desc)
    ap.add_argument("--quick", action="store_true", help="the two models on the two cases only")
    ap.add_argument("--json", default=str(RESULTS / "collision_models.json"))
    ap.add_argument("--parts", default="tune,gondret,sweep,3d,timing")
    ap.add_argument("--stretched", default=None, help="N_c,C_M (instead of tuning)")
    ap.add_argument("--width", type=float, default=None, help="duct side / D (phase parts)")
    ap.add_argument("--lub-form", default="paper", help="eq. (6)'s form (phase parts)")
    ap.add_argument("--separation", type=float, default=0.24, help="s (phase parts)")
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    out: dict = {"machine": machine(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    chosen = stretched(10, 0.5)
    if args.stretched:
        n_c, c_m = args.stretched.split(",")
        chosen = stretched(int(n_c), float(c_m))
    if "tune" in parts and not args.quick:
        grid = [stretched(n, c) for n in STEPS for c in C_M]
        rows = [gondret_run(st, m) for m in grid for st in (27, 152)]
        out["tune_rows"] = rows
        out["tune"] = tune(rows)
        chosen = out["tune"][0]["model"]  # tuned on St 27, validated on St 152
    out["stretched_model"] = chosen
    if "gondret" in parts:
        out["gondret"] = [gondret_run(st, m) for m in (ADDED_MASS, chosen) for st in (27, 152)]
    literature = stretched(10, 0.5)  # N_c = 10 (Kempe & Froehlich 2012) with C_M = 1/2
    if "sweep" in parts and not args.quick:
        models = (ADDED_MASS, chosen) + (() if chosen == literature else (literature,))
        out["sweep"] = [sweep(m, 12) for m in models]
    if "3d" in parts and not args.quick:
        out["3d"] = [gondret_run(st, m, "3d", 12) for m in (ADDED_MASS, chosen) for st in (27, 152)]
    if "wall" in parts:
        out["wall"] = [gondret_run(st, WALL) for st in (27, 152)]
        if not args.quick:
            out["wall_sweep"] = sweep(WALL, 12)
    if "separation" in parts:
        out["separation"] = separation(args.quick)
    phase_model = dict(walled(args.separation), lub_form=args.lub_form)
    for part, geometry, res in (("phase3d", "3d", 16), ("phase", "axisymmetric", 20)):
        if part in parts:
            out[part] = [
                gondret_run(st, phase_model, geometry, res, t_end=t, width=args.width)
                for st, ends in PHASE_T_END.items()
                for t in ends
            ]
    if "paper3d" in parts:
        out["paper3d"] = [
            gondret_run(st, DEFAULT, "3d", 20, width=8.0, timeout=4 * 3600.0) for st in (27, 152)
        ]
    if "timing" in parts:
        models = {"added_mass": ADDED_MASS, "stretched": chosen}
        out["timing"] = [step_timing(models, "axisymmetric", 20)]
        if not args.quick:
            out["timing"].append(step_timing(models, "3d", 12))
    write_json(out, args.json)
    return out


if __name__ == "__main__":
    main()

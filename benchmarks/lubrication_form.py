"""Eq. (6) as written against eq. (6) made continuous at its cut-off, on the Gondret cases.

    python benchmarks/run.py lubrication_form [--parts tune,sweep,wide3d,confinement] [--json FILE]

Eq. (6) of Izard et al. 2013 acts below a gap of R/2 and jumps there from
6 pi mu R^2 v / (R/2 + eta) to zero, on top of a resolved flow that already
carries the drag of that gap. ``lub_form = 'continuous'``
(:mod:`ibmdem_jax.dem.lubrication`) subtracts that value, as the
lubrication corrections of Kempe & Froehlich 2012 and Costa et al. 2015
vanish at their cut-offs. Everything else is the scenes' default (the wall
added mass, ``cfl = 0.3``); the film factor s while the gap opens is
re-chosen for the new form, since the subtraction also lowers the suction.

Parts (each run in a fresh process, ``collision_models.gondret_run``):

1. ``tune``: the continuous form with s in :data:`SEPARATION` on St 27
   (axisymmetric, D/dx = 20, 8 D duct): s is chosen by the larger of the
   |first-apex| and |second-impact| errors (the acceptance's form). The
   choice is run on the held-out St 152, and both cases are run at D/dx = 16
   with the choice and with the default;
2. ``sweep``: the main job's restitution sweep
   (:func:`ibmdem_jax.jobs.rebound_sweep.batched_sweep`, D/dx = 20, 8 St in
   one vmapped run) with the continuous form, read at the records' 2 ms
   frames, against e_max exp(-35/St);
3. ``wide3d``: the 3D tier at D/dx = 16 in an 8 D duct (the axisymmetric
   tier's confinement; ``collision_models`` runs 3D in a 4 D duct), both
   cases, the default and the continuous form with the s chosen in part 1
   (or ``--separation``, as for part 2);
4. ``confinement`` (not in the default parts; ``--json`` to keep the file):
   both forms (s from part 1 or ``--separation``) on both cases on the
   axisymmetric tier at D/dx = 16 and 20 in cylinders of :data:`WIDTHS` D:
   how far the 8 D confinement is from an unbounded fluid.

Results: ``benchmarks/results/lubrication_form.json``.
"""

from __future__ import annotations

import argparse
import json
import time

from benchmarks.collision_models import DEFAULT, WALL, gondret_run, worst
from benchmarks.common import RESULTS, machine, write_json

#: s scanned with the continuous form (part ``tune``)
SEPARATION = (0.3, 0.35, 0.4, 0.42, 0.45, 0.5)
#: cylinder diameters over D of part ``confinement``
WIDTHS = (8.0, 12.0, 16.0)


def continuous(s: float) -> dict:
    return dict(WALL, lub_separation=s, lub_form="continuous")


def tune() -> dict:
    """Part 1 (module doc)."""
    rows = [gondret_run(27, continuous(s)) for s in SEPARATION]
    best = min(rows, key=worst)
    out = {
        "criterion": "max(|apex error|, |second impact error|)",
        "tune_rows": rows,
        "chosen": best["model"],
        "chosen_worst": worst(best),
        "validated": gondret_run(152, best["model"]),
        "default_d20": [gondret_run(st, DEFAULT) for st in (27, 152)],
    }
    out["d16"] = [gondret_run(st, m, res=16) for m in (DEFAULT, best["model"]) for st in (27, 152)]
    return out


def sweep(s: float) -> dict:
    """Part 2 (module doc): e - e_max exp(-35/St) at the frames, rms over St <= 1000."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from ibmdem_jax.data import E_DRY, legendre_trend
    from ibmdem_jax.jobs.rebound_sweep import batched_sweep

    rows, info = batched_sweep(20, 8, progress=False, **continuous(s))
    for r in rows:
        e = r["frame_restitution"]
        trend = float(E_DRY * legendre_trend(r["stokes_dry"]))
        r.update(trend=trend, minus_trend=None if e is None else e - trend)
    d = [r["minus_trend"] for r in rows if r["minus_trend"] is not None and r["stokes_dry"] <= 1e3]
    rms = (sum(x * x for x in d) / len(d)) ** 0.5
    print(f"sweep, continuous s = {s}: rms {rms:.3f}, wall {info['wall_s']:.0f} s", flush=True)
    return {
        "model": continuous(s),
        "rows": rows,
        "rms_minus_trend_st_le_1000": rms,
        "wall_s": info["wall_s"],
        "dt": info["dt"],
    }


def main(argv=None) -> dict:
    desc = __doc__.splitlines()[0]
    ap = argparse.ArgumentParser(prog="run.py lubrication_form", description=desc)
    ap.add_argument("--json", default=str(RESULTS / "lubrication_form.json"))
    ap.add_argument("--parts", default="tune,sweep,wide3d")
    ap.add_argument(
        "--separation", type=float, default=None, help="s of parts wide3d and confinement"
    )
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    out: dict = {"machine": machine(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    s = args.separation
    if "tune" in parts:
        out["tune"] = tune()
        s = out["tune"]["chosen"]["lub_separation"]
    if "sweep" in parts:
        if s is None:
            raise SystemExit("part sweep needs part tune or --separation")
        out["sweep"] = sweep(s)
    for part in ("wide3d", "confinement"):
        if part in parts and s is None:
            raise SystemExit(f"part {part} needs part tune or --separation")
    models = (DEFAULT, continuous(s))
    if "wide3d" in parts:
        out["wide3d"] = [
            gondret_run(st, m, "3d", 16, width=8.0) for m in models for st in (27, 152)
        ]
    if "confinement" in parts:
        out["confinement"] = [
            gondret_run(st, m, "axisymmetric", res, width=w)
            for res in (16, 20)
            for w in WIDTHS
            for m in models
            for st in (27, 152)
        ]
    write_json(out, args.json)
    print(json.dumps({k: v for k, v in out.items() if k != "machine"}, default=str)[:2000])
    return out


if __name__ == "__main__":
    main()

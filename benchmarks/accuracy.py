"""Accuracy against cost of the IBM/DEM coupling, 3D and axisymmetric.

``python benchmarks/run.py accuracy [--quick] [--json FILE]``. Float64, CPU.
Every scene run below is a fresh process (``accuracy_cases.run_isolated``):
its wall time includes compilation and its peak resident memory is its own.

1. Knobs (error against experiment or correlation vs wall time, log-log,
   ``accuracy_cost.png``), each in the 3D and the axisymmetric tier:
   - the St = 152 Gondret rebound (first apex vs the measured one) across
     D/dx and across DEM substeps per contact time (``steps_per_tc``);
   - the settling sphere (Re ~ 0.2, Stokes x confinement factor) across D/dx.
2. Same case, two tiers: St = 152, St = 27 and a settling sphere at Re ~ 8,
   3D vs axisymmetric at the same D/dx; relative differences and speed-up.
3. Gondret validation at the paper's resolution D/dx = 20 (axisymmetric, 8 D
   cylinder): the validated coupling (scene defaults), the paper's literal
   model and St = 27 without lubrication; gap(t) against the data
   (``gondret_rebound.png``). The St = 152 run is the timed single rebound.
4. The main job's batched sweep: 8 Stokes numbers in one vmapped rollout at
   D/dx = 20 (``ibmdem_jax.jobs.rebound_sweep.batched_sweep``), timed.
5. Stokes drag of a periodic array across D/dx (``accuracy_drag.png``).

Results: ``benchmarks/results/accuracy.json`` (``--json`` to change) and the
plots; ``--quick`` uses fewer, coarser cases and ``_quick`` file names.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from benchmarks.accuracy_cases import PAPER, run_isolated  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
RESULTS = HERE / "results"


def knob_cases(quick: bool) -> list[dict]:
    res3 = (5, 6, 8) if quick else (5, 6, 8, 10, 12)
    resa = (6, 8, 12, 20) if quick else (5, 6, 8, 10, 12, 16, 20, 24)
    subs = (10, 20) if quick else (5, 10, 20, 40)
    cases = []
    for g, rs in (("3d", res3), ("axisymmetric", resa)):
        for r in rs:
            cases.append(dict(kind="rebound", st=152, geometry=g, resolution=r, knob="D/dx"))
            cases.append(dict(kind="settling", geometry=g, resolution=r, knob="D/dx"))
    for g, r in (("3d", 8), ("axisymmetric", 20)):
        for n in subs:
            cases.append(
                dict(
                    kind="rebound",
                    st=152,
                    geometry=g,
                    resolution=r,
                    knob="steps_per_tc",
                    extra={"steps_per_tc": n},
                )
            )
    return cases


#: Settling at Re ~ 7 for the two-tier comparison (box 4 D x 4 D x 12 D; it
#: falls ~4.5 D and reaches its terminal velocity ~5 D above the bottom).
TIER_SETTLING = dict(
    mu=0.03, rho_p=4000.0, box=(8e-3, 8e-3, 24e-3), release_height=19e-3, t_end=0.09
)


def tier_cases(res: int) -> list[dict]:
    out = []
    for g in ("3d", "axisymmetric"):
        out.append(dict(kind="rebound", st=152, geometry=g, resolution=res, knob="tiers"))
        out.append(dict(kind="rebound", st=27, geometry=g, resolution=res, knob="tiers"))
        out.append(
            dict(kind="settling", geometry=g, resolution=res, knob="tiers", extra=TIER_SETTLING)
        )
    return out


def compare_tiers(rows: list[dict]) -> list[dict]:
    out = []
    keys = {"rebound": ("restitution", "apex_gap"), "settling": ("terminal_velocity",)}
    for r3 in (r for r in rows if r["geometry"] == "3d"):
        ra = next(
            r
            for r in rows
            if r["geometry"] == "axisymmetric"
            and r["kind"] == r3["kind"]
            and r.get("st") == r3.get("st")
        )
        item = {"kind": r3["kind"], "st": r3.get("st"), "resolution": r3["resolution"]}
        for k in keys[r3["kind"]]:
            item[k] = {"3d": r3["metrics"][k], "axisymmetric": ra["metrics"][k]}
            item[k]["rel_diff"] = ra["metrics"][k] / r3["metrics"][k] - 1
        item["wall_s"] = {"3d": r3["wall_s"], "axisymmetric": ra["wall_s"]}
        item["speedup"] = r3["wall_s"] / ra["wall_s"]
        item["peak_rss_mb"] = {"3d": r3["peak_rss_mb"], "axisymmetric": ra["peak_rss_mb"]}
        out.append(item)
    return out


def gondret_cases(res: int) -> list[dict]:
    base = dict(kind="rebound", geometry="axisymmetric", resolution=res, series=True)
    wide = {"box_width": 8.0}
    return [
        dict(base, st=152, label="validated", extra=dict(wide)),
        dict(base, st=27, label="validated", extra=dict(wide)),
        dict(base, st=152, label="paper eq. (3), symmetric eq. (6)", extra=dict(wide, **PAPER)),
        dict(base, st=27, label="paper eq. (3), symmetric eq. (6)", extra=dict(wide, **PAPER)),
        dict(base, st=27, label="validated, no lubrication", extra=dict(wide, lubrication=False)),
    ]


def plot_cost(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    panels = (("rebound", "St = 152 rebound: |apex / measured - 1|"),)
    panels += (("settling", "settling, Re 0.2: |U_T / U_ref - 1|"),)
    for ax, (kind, title) in zip(axes, panels):
        for g, mk in (("3d", "o"), ("axisymmetric", "s")):
            for knob, ls in (("D/dx", "-"), ("steps_per_tc", "--")):
                sel = [r for r in rows if r["kind"] == kind and r["geometry"] == g]
                sel = [r for r in sel if r["knob"] == knob]
                if not sel:
                    continue
                w = [r["wall_s"] for r in sel]
                e = [max(abs(r["error"]), 1e-4) for r in sel]
                ax.loglog(w, e, ls + mk, label=f"{g}, {knob}")
                for r, x, y in zip(sel, w, e):
                    tag = r["resolution"] if knob == "D/dx" else r["extra"]["steps_per_tc"]
                    ax.annotate(str(tag), (x, y), textcoords="offset points", xytext=(3, 3))
        ax.set_xlabel("wall time per run [s] (2-core CPU, float64, incl. compile)")
        ax.set_ylabel("relative error")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_gondret(runs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ibmdem_jax.data import GONDRET_CASES, load_gondret

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, st in zip(axes, (27, 152)):
        D = GONDRET_CASES[st]["diameter"]
        t, g = load_gondret(st)
        ax.plot(t * 1e3, g / D, "k.", label="Gondret et al. 2002")
        for r in (r for r in runs if r["st"] == st):
            s, m = r["series"], r["metrics"]
            ts = [(x - m["t_contact"]) * 1e3 for x in s["t"]]
            ax.plot(
                ts,
                [x / D for x in s["gap"]],
                label=f"{r['label']} (D/dx={r['resolution']}, apex {r['error']:+.0%})",
            )
        ax.set_xlim(-20, 80 if st == 152 else 50)
        ax.set_ylim(-0.05, 3.0 if st == 152 else 0.8)
        ax.set_xlabel("t - t_contact [ms]")
        ax.set_ylabel("gap / D")
        ax.set_title(f"steel sphere, St = {st} (axisymmetric tier)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="accuracy", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer, coarser cases (~5 min)")
    ap.add_argument("--json", default=None, help="output JSON file")
    ap.add_argument("--parts", default="knobs,tiers,gondret,sweep,drag")
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    RESULTS.mkdir(parents=True, exist_ok=True)
    sfx = "_quick" if args.quick else ""
    out: dict = {"quick": args.quick, "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    from benchmarks.common import machine

    out["machine"] = machine()

    def run_all(cases, tag):
        rows = []
        for c in cases:
            r = run_isolated(c)
            rows.append(r)
            print(
                f"[{tag}] {c['kind']:8s} {c['geometry']:12s} D/dx={c['resolution']:2d} "
                f"{c.get('extra', {})}: error {r['error']:+.4f}, wall {r['wall_s']:.1f} s, "
                f"peak {r['peak_rss_mb']:.0f} MB",
                flush=True,
            )
        return rows

    if "knobs" in parts:
        out["knobs"] = run_all(knob_cases(args.quick), "knobs")
        plot_cost(out["knobs"], RESULTS / f"accuracy_cost{sfx}.png")
    if "tiers" in parts:
        res = 8 if args.quick else 16
        out["tiers"] = compare_tiers(run_all(tier_cases(res), "tiers"))
    if "gondret" in parts:
        runs = run_all(gondret_cases(12 if args.quick else 20), "gondret")
        plot_gondret(runs, RESULTS / f"gondret_rebound{sfx}.png")
        for r in runs:
            r.pop("series", None)
        out["gondret"] = runs
    if "sweep" in parts:
        job = dict(kind="sweep", resolution=12 if args.quick else 20, members=8)
        out["sweep"] = run_isolated(job)
        print(f"[sweep] 8 Stokes numbers batched: {out['sweep']['wall_s']:.1f} s", flush=True)
    if "drag" in parts:
        from benchmarks.accuracy_drag import plot_drag, run_drag

        out["drag_periodic"] = [run_drag(r) for r in ((6, 8) if args.quick else (6, 8, 12, 16))]
        plot_drag(out["drag_periodic"], RESULTS / f"accuracy_drag{sfx}.png")
    path = pathlib.Path(args.json) if args.json else RESULTS / f"accuracy{sfx}.json"
    path.write_text(
        json.dumps(out, indent=2, default=lambda x: None if not math.isfinite(x) else x)
    )
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()

"""The whole benchmark suite: every benchmark, one table, one summary figure.

    python benchmarks/run.py all [--quick] [--json FILE] [--only a,b] [--skip a,b] [--reuse a,b]

Runs each benchmark of :data:`SUITE` in a fresh Python process (so one
benchmark's XLA caches, x64 switch or memory do not touch the next; float32
and float64 benchmarks live side by side), each writing its own JSON. The
parent then reads every JSON back and asks the benchmark module for its
``summary_rows(results)``: flat rows ``{case, metric, value, unit, target,
met}``. From these it writes

- ``suite.json``: the machine (CPU model, cores, devices), the versions, the
  git commit, each benchmark's wall time and exit status and all rows;
- ``suite.md``: the markdown table that ``docs/performance.md`` shows;
- ``suite_targets.png``: every row with a numeric target as measured / target
  (a bar right of 1 meets a lower bound, left of 1 an upper bound).

Each benchmark's own figures (``scaling.png``, ``accuracy_cost.png`` ...) are
written by that benchmark. Results go to ``benchmarks/results/``, or to
``benchmarks/results/quick/`` with ``--quick`` so that a quick run never
overwrites the full figures. ``--reuse a,b`` takes those benchmarks' stored
JSON instead of running them (their rows say so, with the file's date and
commit), for the long ones (``accuracy`` takes about an hour). A benchmark
that fails is reported (exit code, last lines of its output) and the others
still run; the suite exits 1.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import pathlib
import subprocess
import sys
import time

from benchmarks.common import RESULTS, machine, write_json

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: (name, what it measures). Order = run order.
SUITE = (
    ("fluid", "fluid step vs jax-cfd, roofline, wall-bounded cost"),
    ("dem", "DEM vs JAX-MD, like for like and full model"),
    ("coupled", "coupled step: per-stage breakdown"),
    ("scaling", "time per step against grid size and particle count"),
    ("compile_time", "compile time of coupled rollouts against step count"),
    ("sharding", "fluid grid sharded over virtual devices: collectives, bytes"),
    ("bounds", "cost of the divergence guard (finite + physical bounds)"),
    ("gradient", "gradient through a coupled rebound: FD check, cost, memory"),
    ("effects", "inclined-plane step cost as effects are switched on"),
    ("accuracy", "accuracy against cost (resolution, tiers, Gondret, sweep)"),
)
NAMES = tuple(n for n, _ in SUITE)


def row(case, metric, value, unit="", target=None, met=None) -> dict:
    """One table row. ``target``: text such as ``">= 2"`` or ``"<= 0.3"``;
    ``met``: None where there is no target."""
    return dict(case=case, metric=metric, value=value, unit=unit, target=target, met=met)


def _bound(target):
    """``">= 2"`` -> (">=", 2.0); anything else -> None."""
    if not isinstance(target, str):
        return None
    for op in (">=", "<="):
        if target.strip().startswith(op):
            try:
                return op, float(target.strip()[2:].split()[0])
            except ValueError:
                return None
    return None


def rows_for(name: str, results: dict) -> list[dict]:
    """The benchmark module's ``summary_rows`` (or the fallbacks below)."""
    module = importlib.import_module(f"benchmarks.{name}")
    fn = getattr(module, "summary_rows", None) or FALLBACK_ROWS.get(name)
    if fn is None:
        return [row(name, "result keys", ", ".join(sorted(results))[:80])]
    return [{**row(None, None, None), **r} for r in fn(results)]  # every key present


def _accuracy_rows(r: dict) -> list[dict]:
    out = []
    for c in r.get("gondret", []):
        case = f"St {c['st']} rebound, {c['geometry']}, D/dx {c['resolution']}"
        out.append(row(case, "first apex error vs Gondret 2002", c["error"], "", None, None))
        out.append(row(case, "wall time (incl. compile)", c["wall_s"], "s"))
    for c in r.get("tiers", []):
        out.append(
            row(
                f"St {c['st']}, D/dx {c['resolution']}",
                "axisymmetric speed-up over 3D",
                c["speedup"],
                "x",
            )
        )
    if "sweep" in r:
        s = r["sweep"]
        out.append(
            row(
                f"{s['members']} Stokes numbers, D/dx {s['resolution']}",
                "batched sweep wall time",
                s["wall_s"],
                "s",
            )
        )
    for c in r.get("drag_periodic", []):
        out.append(row(f"periodic array, D/dx {c['resolution']}", "drag error", c["error"]))
    return out


def _gradient_rows(r: dict) -> list[dict]:
    case = f"rebound gradient, axisymmetric D/dx {r['resolution']}, float64"
    out = [row(case, "max rel. error vs finite differences", r["fd"]["fd_rel_error"])]
    for k, v in r["timing"].items():
        out.append(row(case, f"value_and_grad / forward time ({k})", v["bwd_fwd_ratio"], "x"))
    for k, v in r["memory"].items():
        out.append(row(case, f"peak memory exponent in steps ({k})", v["exponent"]))
    return out


def _effects_rows(r: dict) -> list[dict]:
    case = f"inclined plane, D/dx {r['resolution']}, {r['grains']} grains"
    return [
        row(case, f"step / fluid-only step: {x['variant']}", x["ratio_to_fluid_step"], "x")
        for x in r["rows"]
        if x.get("ratio_to_fluid_step") is not None
    ]


def _bounds_rows(r: dict) -> list[dict]:
    return [
        row(
            x["scene"],
            "guarded step with bounds / without (paired median)",
            x["paired_ratio_median"],
            "x",
        )
        for x in r["rows"]
    ]


FALLBACK_ROWS = {
    "bounds": _bounds_rows,
    "accuracy": _accuracy_rows,
    "gradient": _gradient_rows,
    "effects": _effects_rows,
}


def _fmt(v) -> str:
    if isinstance(v, bool) or v is None:
        return "-" if v is None else str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.3g}" if 1e-3 <= abs(v) < 1e5 or v == 0 else f"{v:.2e}"
    return str(v)


def markdown(rows: list[dict], mach: dict, runs: list[dict] = ()) -> str:
    """The suite table, grouped by benchmark, with the machine named and, for
    benchmarks read from stored results, when and at which commit they ran."""
    lines = [
        f"Machine: {mach.get('cpu_model', '?')}, {mach.get('cpu_count')} cores, "
        f"{mach.get('device')} ({mach.get('devices')} device(s)), jax {mach.get('jax')}.",
    ]
    stored = [f"{r['name']} ({r['stored']})" for r in runs if r.get("stored")]
    if stored:
        lines.append("Read from stored results: " + ", ".join(stored) + ".")
    lines += [
        "",
        "| benchmark | case | metric | value | target | met |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        met = {True: "yes", False: "**no**", None: ""}[r.get("met")]
        val = _fmt(r["value"]) + (f" {r['unit']}" if r.get("unit") else "")
        lines.append(
            f"| {r['benchmark']} | {r['case']} | {r['metric']} | {val} | "
            f"{r.get('target') or ''} | {met} |"
        )
    return "\n".join(lines) + "\n"


def plot_targets(rows: list[dict], path) -> pathlib.Path | None:
    """Bars of measured / target for every row with a numeric bound."""
    items = []
    for r in rows:
        b = _bound(r.get("target"))
        if b and isinstance(r["value"], int | float) and b[1] != 0 and r["value"] is not None:
            items.append((f"{r['benchmark']}: {r['case']}\n{r['metric']}", r["value"] / b[1], b[0]))
    if not items:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 0.45 * len(items) + 1.2))
    y = range(len(items))
    colors = [
        "tab:green" if (op == ">=" and q >= 1) or (op == "<=" and q <= 1) else "tab:red"
        for _, q, op in items
    ]
    ax.barh(list(y), [q for _, q, _ in items], color=colors)
    ax.axvline(1.0, color="k", lw=1)
    ax.set_yticks(list(y), [f"{lab} ({op} target)" for lab, _, op in items], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("measured / target (green: met)")
    fig.tight_layout()
    path = pathlib.Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_one(name: str, quick: bool, out_dir: pathlib.Path, timeout_s: float) -> dict:
    """Run ``benchmarks/run.py NAME`` in a fresh process; return its record."""
    js = out_dir / f"{name}.json"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "run.py"), name, "--json", str(js)]
    if quick:
        cmd.append("--quick")
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout_s)
        rc, log = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired as e:
        rc, log = "timeout", f"{e.stdout or ''}{e.stderr or ''}"
    rec = {"name": name, "rc": rc, "wall_s": time.perf_counter() - t0, "json": str(js)}
    if rc != 0 or not js.exists():
        rec["log_tail"] = (log if isinstance(log, str) else "")[-3000:]
    return rec


def stored(name: str, out_dir: pathlib.Path) -> dict:
    """The record of a benchmark read from its stored JSON (not run now)."""
    js = out_dir / f"{name}.json"
    if not js.exists():
        return {"name": name, "rc": "no stored JSON", "json": str(js), "wall_s": 0.0}
    res = json.loads(js.read_text())
    m = res.get("machine", {})
    when = res.get("started") or time.strftime("%Y-%m-%d", time.gmtime(js.stat().st_mtime))
    what = f"{when}, commit {m['git_commit']}" if m.get("git_commit") else when
    return {"name": name, "rc": 0, "json": str(js), "wall_s": 0.0, "stored": what}


def main(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="benchmarks/run.py all", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small cases (a few minutes in all)")
    ap.add_argument("--json", default=None, help="suite JSON (default results/[quick/]suite.json)")
    ap.add_argument("--only", default="", help="comma-separated subset of " + ",".join(NAMES))
    ap.add_argument("--skip", default="", help="comma-separated benchmarks to leave out")
    ap.add_argument("--reuse", default="", help="comma-separated benchmarks read from stored JSON")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per benchmark [s]")
    args = ap.parse_args(argv)
    only = [n for n in args.only.split(",") if n] or list(NAMES)
    skip = {n for n in args.skip.split(",") if n}
    reuse = {n for n in args.reuse.split(",") if n}
    for n in [*only, *skip, *reuse]:
        if n not in NAMES:
            raise SystemExit(f"unknown benchmark {n!r}; choose from {', '.join(NAMES)}")
    out_dir = RESULTS / "quick" if args.quick else RESULTS
    out_dir.mkdir(parents=True, exist_ok=True)
    mach = machine()
    suite = {"machine": mach, "quick": args.quick, "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    suite["runs"], rows = [], []
    for name in [n for n in NAMES if n in only and n not in skip]:
        print(f"== {name}: {dict(SUITE)[name]}", flush=True)
        if name in reuse:
            rec = stored(name, out_dir)
        else:
            rec = run_one(name, args.quick, out_dir, args.timeout)
        suite["runs"].append(rec)
        if rec["rc"] != 0 or not pathlib.Path(rec["json"]).exists():
            print(f"   FAILED (rc {rec['rc']}):\n{rec.get('log_tail', '')}", flush=True)
            rows.append(dict(row(name, "run", f"failed (rc {rec['rc']})"), benchmark=name))
            continue
        res = json.loads(pathlib.Path(rec["json"]).read_text())
        got = [dict(r, benchmark=name) for r in rows_for(name, res)]
        rows.extend(got)
        print(f"   {rec['wall_s']:.0f} s, {len(got)} rows", flush=True)
        for r in got:
            if r.get("met") is not None:
                print(
                    f"   {r['case']}: {r['metric']} = {_fmt(r['value'])} "
                    f"(target {r['target']}: {'met' if r['met'] else 'NOT met'})",
                    flush=True,
                )
    suite["rows"] = rows
    suite["machine"]["load_average_end"] = __import__("os").getloadavg()
    path = write_json(suite, args.json or out_dir / "suite.json")
    (out_dir / "suite.md").write_text(markdown(rows, mach, suite["runs"]))
    fig = plot_targets(rows, out_dir / "suite_targets.png")
    print(f"wrote {path}, {out_dir / 'suite.md'}" + (f", {fig}" if fig else ""))
    failed = [r["name"] for r in suite["runs"] if r["rc"] != 0]
    if failed:
        print("failed: " + ", ".join(failed))
    suite["failed"] = failed
    return suite

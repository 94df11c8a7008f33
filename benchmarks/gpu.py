"""The prepared GPU run: one process, each part under a shared time budget.

    bash benchmarks/gpu.sh [OUT_DIR]        (the wrapper; this file does the work)

Parts, in order (each prints one JSON line as it ends, so a run stopped at
its limit still leaves the parts it finished):

1. ``device``: jax sees a GPU (exits 3 otherwise), its kind, memory and the
   settings that decide matmul precision: ``jax_default_matmul_precision``
   and ``NVIDIA_TF32_OVERRIDE`` (TF32 touches only matrix products; the FFT,
   stencils and DEM kernels of this code run in plain float32/float64);
2. ``fluid``: cell updates per second of the float32 fluid step (forward
   Euler + central advection + spectral projection, as ``benchmarks/fluid``)
   at 128^3 and 256^3 periodic; target >= 3e9 at 256^3;
3. ``dem``: particle-steps per second of the full DEM model (tangential
   history, rotation, lubrication), float32 dense packing, cell list, at
   N = 25,000 and 250,000; target >= 1e7 at 25k;
4. ``rebound_3d``: the St = 152 rebound (``ib.run("rebound")``, float64) at
   D/dx = 20 in 3D, wall time including compilation; target < 60 s;
5. ``sweep``: a batched axisymmetric sweep of 8 viscosities (one vmapped
   rollout) at D/dx = 20, wall time including compilation;
6. ``gradient``: ``benchmarks/gradient --quick`` (FD check, backward/forward
   cost, memory) in its own process.

The whole run is planned for about 6 minutes on one H100 (the 8-minute limit
leaves room for start-up); a part that would start after ``--budget``
seconds is skipped and marked so. Results: ``OUT_DIR/gpu_<device>.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

T0 = time.perf_counter()


def _emit(out: dict, part: str, rec: dict) -> None:
    rec["elapsed_s"] = time.perf_counter() - T0
    out["parts"][part] = rec
    print(json.dumps({part: rec}, default=str), flush=True)


def part_device() -> dict:
    import jax

    devs = jax.devices()
    rec = {
        "platform": devs[0].platform,
        "device_kind": getattr(devs[0], "device_kind", str(devs[0])),
        "n_devices": len(devs),
        "jax": jax.__version__,
        "jax_default_matmul_precision": str(jax.config.jax_default_matmul_precision),
        "NVIDIA_TF32_OVERRIDE": os.environ.get("NVIDIA_TF32_OVERRIDE"),
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", ""),
    }
    try:
        stats = devs[0].memory_stats() or {}
        rec["memory_bytes_limit"] = stats.get("bytes_limit")
    except Exception as e:  # noqa: BLE001 (reported, not fatal)
        rec["memory_stats_error"] = repr(e)
    return rec


def part_fluid(quick: bool) -> dict:
    import numpy as np

    from benchmarks.common import time_compiled
    from benchmarks.fluid import ours
    from ibmdem_jax.fluid import StaggeredGrid

    rec = {}
    for n, steps in ((32, 20), (48, 20)) if quick else ((128, 50), (256, 20)):
        grid = StaggeredGrid((n,) * 3, (2 * np.pi,) * 3, (("periodic", "periodic"),) * 3)
        roll, s0 = ours(grid, steps, "euler")
        t = time_compiled(roll, s0, repeats=5)
        rec[f"{n}^3"] = {
            "cell_updates_per_s": n**3 * steps / t["median_s"],
            "step_s": t["median_s"] / steps,
            "compile_s": t["compile_s"],
        }
    big = rec.get("256^3")
    if big:
        big["target"] = ">= 3e9"
        big["met"] = big["cell_updates_per_s"] >= 3e9
    return rec


def part_dem(quick: bool) -> dict:
    from benchmarks.dem import bench_ours

    rec = {}
    for n, steps in ((2500, 20),) if quick else ((25000, 100), (250000, 20)):
        r = bench_ours(n, "cell", steps, 5)
        rec[str(n)] = {k: r[k] for k in ("particle_steps_per_s", "no_overflow", "compile_s")}
    r25 = rec.get("25000")
    if r25:
        r25["target"] = ">= 1e7"
        r25["met"] = r25["particle_steps_per_s"] >= 1e7
    return rec


def part_rebound(quick: bool) -> dict:
    import ibmdem_jax as ib

    res = 8 if quick else 20
    t0 = time.perf_counter()
    r = ib.run("rebound", resolution=res, geometry="3d")
    wall = time.perf_counter() - t0
    rec = {"resolution": res, "wall_s_incl_compile": wall}
    rec["metrics"] = {k: v for k, v in r.metrics.items() if isinstance(v, int | float)}
    if not quick:
        rec["target"] = "< 60 s"
        rec["met"] = wall < 60
    return rec


def part_sweep(quick: bool) -> dict:
    import ibmdem_jax as ib

    res = 8 if quick else 20
    mus = [0.5, 0.3, 0.2, 0.1, 0.06, 0.04, 0.02, 0.01]
    t0 = time.perf_counter()
    sw = ib.sweep("rebound", mu=mus, resolution=res, geometry="axisymmetric")
    wall = time.perf_counter() - t0
    return {
        "resolution": res,
        "members": len(mus),
        "wall_s_incl_compile": wall,
        "batched": bool(getattr(sw, "batched", True)),
    }


def part_gradient(quick: bool, out_dir: pathlib.Path, timeout: float) -> dict:
    js = out_dir / "gpu_gradient.json"
    cmd = [
        sys.executable,
        str(ROOT / "benchmarks" / "run.py"),
        "gradient",
        "--quick",
        "--json",
        str(js),
        "--repeats",
        "3",
    ]
    try:
        p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as e:
        printed = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        stop = f"did not finish in the {timeout:.0f} s left"
        return {"stopped": stop, "printed": printed[-2000:]}
    if p.returncode != 0:
        return {"rc": p.returncode, "log_tail": (p.stdout + p.stderr)[-2000:]}
    g = json.loads(js.read_text())
    return {
        "fd_rel_error": g["fd"]["fd_rel_error"],
        "bwd_fwd_ratio": {k: v["bwd_fwd_ratio"] for k, v in g["timing"].items()},
        "json": js.name,
    }


def _left(hard_stop: float) -> float:
    """Seconds until ``hard_stop`` (at least 30)."""
    return max(30.0, hard_stop - (time.perf_counter() - T0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks/gpu.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--budget", type=float, default=390.0, help="no part starts after this [s]")
    ap.add_argument("--hard-stop", type=float, default=465.0, help="the gradient part ends by then")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test, any device)")
    ap.add_argument("--allow-cpu", action="store_true", help="run without a GPU (smoke test)")
    args = ap.parse_args(argv)
    out_dir = pathlib.Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = {"started": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick, "parts": {}}
    dev = part_device()
    _emit(out, "device", dev)
    if dev["platform"] != "gpu" and not args.allow_cpu:
        print(f"jax sees no GPU (platform {dev['platform']!r}); stopping", file=sys.stderr)
        return 3
    from benchmarks.common import machine

    out["machine"] = machine()
    parts = [
        ("fluid", lambda: part_fluid(args.quick)),
        ("dem", lambda: part_dem(args.quick)),
        ("rebound_3d", lambda: part_rebound(args.quick)),
        ("sweep", lambda: part_sweep(args.quick)),
        ("gradient", lambda: part_gradient(args.quick, out_dir, _left(args.hard_stop))),
    ]
    for name, fn in parts:
        if time.perf_counter() - T0 > args.budget:
            _emit(out, name, {"skipped": f"budget of {args.budget:.0f} s spent"})
            continue
        t0 = time.perf_counter()
        try:
            rec = fn()
        except Exception as e:  # noqa: BLE001 (one failed part must not lose the others)
            rec = {"error": f"{type(e).__name__}: {e}"[:2000]}
        rec["part_wall_s"] = time.perf_counter() - t0
        _emit(out, name, rec)
    kind = "".join(c if c.isalnum() else "_" for c in dev["device_kind"]).strip("_").lower()
    path = out_dir / f"gpu_{kind or 'device'}{'_quick' if args.quick else ''}.json"
    path.write_text(json.dumps(out, indent=2, default=str))
    print(f"wrote {path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

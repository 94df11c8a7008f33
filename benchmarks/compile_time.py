"""Compile time of a coupled rollout against its step count.

    python benchmarks/run.py compile_time [--quick] [--json FILE]

For each scene (the 3D rebound at D/dx = 8 and the 250-grain inclined plane
at D/dx = 5, float32; ``--quick``: the rebound only) and each step count
(100, 1000, 10,000; ``--quick``: 100 and 10,000, the free phase's
compile only) the rollout is built as
the scenes run it: :func:`ibmdem_jax.core.driver.make_chunk` (the guarded
``lax.scan`` over a chunk of steps, with the scene's status check, the
chunk length the driver picks for that step count) around the free step,
and, for a scene with a prescribed approach, the approach phase's chunk.
Measured, each in a fresh Python process (no in-process cache helps; the
persistent compilation cache is off):

- ``compile_s``: ``jax.jit(...).lower(...).compile()`` wall time, summed
  over the phases, and ``compile_cpu_s`` the process CPU time of the same
  (less sensitive to a loaded machine);
- ``first_call_s``: the wall time of the first call of a fresh jitted
  chunk (trace + compile + one chunk of steps), summed over the phases.

Targets: ``compile_s`` at most 30 s for 1000 steps, and flat in the step
count (10,000 against 100 within 10 %).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import subprocess
import sys
import time

from benchmarks.common import RESULTS, machine, write_json

ROOT = pathlib.Path(__file__).resolve().parents[1]
TARGET_S = 30.0
FLAT_TOL = 0.10


def _scene(case: str):
    from ibmdem_jax.scenes import registry

    if case == "rebound_3d":
        from benchmarks.accuracy_cases import rebound_params

        spec = registry.get("rebound")
        return spec.build(spec.resolve(**rebound_params(152, 8), dtype="float32"))
    spec = registry.get("inclined-plane")
    return spec.build(spec.resolve(resolution=5, dtype="float32", t_end=0.01))


def _chunk_len(n_steps: int) -> int:
    """The chunk :func:`~ibmdem_jax.core.driver.rollout` picks for ``n_steps``."""
    return max(1, min(n_steps, max(50, math.ceil(n_steps / 40))))


def measure_one(case: str, n_steps: int, quick: bool = False) -> dict:
    """In this process: compile and first-call times of ``case``'s phases
    (``quick``: the free phase's compile only)."""
    import jax
    import jax.numpy as jnp

    from ibmdem_jax.core.driver import make_chunk
    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.coupling.rollout import prescribed_state

    sim = make_simulation(_scene(case))
    n_pre = min(sim.n_pre, n_steps // 10)
    phases = [("free", lambda s: sim.step(s, sim.params), sim.state, n_steps - n_pre, sim.status)]
    if n_pre > 0 and not quick:
        pre = (lambda s: sim.pre_step(s, sim.params), prescribed_state(sim.state))
        phases.insert(0, ("approach", *pre, n_pre, None))
    out = {"case": case, "n_steps": n_steps, "phases": []}
    for name, step, state, n, status in phases:
        chunk = _chunk_len(n)
        run = make_chunk(step, None, chunk, status=status)
        t0, c0 = time.perf_counter(), time.process_time()
        run.lower(state, jnp.int32(chunk)).compile()
        r = {"phase": name, "steps": n, "chunk": chunk}
        r.update(compile_s=time.perf_counter() - t0, compile_cpu_s=time.process_time() - c0)
        if not quick:
            fresh = make_chunk(step, None, chunk, status=status)
            t0 = time.perf_counter()
            jax.block_until_ready(fresh(state, jnp.int32(chunk)))
            r["first_call_s"] = time.perf_counter() - t0
        out["phases"].append(r)
    for key in ("compile_s", "compile_cpu_s", "first_call_s"):
        if all(key in p for p in out["phases"]):
            out[key] = sum(p[key] for p in out["phases"])
    return out


def run_isolated(case: str, n_steps: int, quick: bool = False) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAX_ENABLE_COMPILATION_CACHE="false")
    code = (
        "import json, sys; from benchmarks.compile_time import measure_one; "
        f"print('RESULT' + json.dumps(measure_one({case!r}, {n_steps}, {quick})))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True
    )
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT"))
    return json.loads(line[len("RESULT") :])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py compile_time")
    ap.add_argument(
        "--quick", action="store_true", help="rebound, free phase, 100 and 10,000 steps"
    )
    ap.add_argument("--json", default=str(RESULTS / "compile_time.json"))
    args = ap.parse_args(argv)
    cases = ("rebound_3d",) if args.quick else ("rebound_3d", "inclined_plane")
    counts = (100, 10000) if args.quick else (100, 1000, 10000)
    rows = []
    for case in cases:
        for n in counts:
            r = run_isolated(case, n, args.quick)
            rows.append(r)
            first = f", first call {r['first_call_s']:6.2f} s" if "first_call_s" in r else ""
            print(
                f"{case} {n:6d} steps: compile {r['compile_s']:6.2f} s "
                f"(CPU {r['compile_cpu_s']:6.2f} s){first}",
                flush=True,
            )
    out = {"benchmark": "compile_time", "dtype": "float32", "machine": machine(), "rows": rows}
    out["summary"] = summary_rows(out)
    path = write_json(out, args.json)
    print(f"wrote {path}")
    return out


def _row(case, metric, value, target=None, met=None):
    return dict(case=case, metric=metric, value=value, target=target, met=met)


def summary_rows(results: dict) -> list[dict]:
    """Flat rows (case, metric, value, target, met) for the suite table."""
    rows = []
    by_case: dict = {}
    for r in results["rows"]:
        by_case.setdefault(r["case"], {})[r["n_steps"]] = r
        n, c = r["n_steps"], r["case"]
        ok = r["compile_s"] <= TARGET_S if n == 1000 else None
        tgt = f"<= {TARGET_S}" if n == 1000 else None
        rows.append(_row(c, f"compile_s_{n}", r["compile_s"], tgt, ok))
        rows.append(_row(c, f"compile_cpu_s_{n}", r["compile_cpu_s"]))
        if "first_call_s" in r:
            rows.append(_row(c, f"first_call_s_{n}", r["first_call_s"]))
    for c, rs in by_case.items():
        if 100 in rs and 10000 in rs:
            ratio = rs[10000]["compile_s"] / rs[100]["compile_s"]
            flat = abs(ratio - 1) <= FLAT_TOL
            rows.append(_row(c, "compile_10000_over_100", ratio, f"1 +- {FLAT_TOL}", flat))
    return rows


if __name__ == "__main__":
    main()

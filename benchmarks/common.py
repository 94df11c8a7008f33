"""Timing helpers shared by the benchmarks: compiled rollouts, median of repeats."""

from __future__ import annotations

import json
import os
import pathlib
import platform
import statistics
import subprocess
import time

import jax

RESULTS = pathlib.Path(__file__).resolve().parent / "results"


def time_compiled(fn, *args, repeats: int = 5) -> dict:
    """Median wall time [s] of a jitted ``fn(*args)``; compile + warm-up excluded."""
    jfn = jax.jit(fn)
    t0 = time.perf_counter()
    jax.block_until_ready(jfn(*args))
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(jfn(*args))
        times.append(time.perf_counter() - t0)
    return {
        "median_s": statistics.median(times),
        "min_s": min(times),
        "compile_s": compile_s,
        "repeats": repeats,
    }


def time_interleaved(fns: dict, repeats: int = 5) -> dict:
    """Median wall times [s] of several jitted ``fn(x0)``, timed in turns.

    ``fns`` maps a name to ``(fn, x0)``. Each is compiled and run once
    (excluded), then the repeats go round-robin over all of them, so a change
    in the machine's load during the run hits every solver alike. Returns, per
    name, ``median_s``, ``min_s``, ``compile_s``, ``repeats`` and the list of
    ``times_s`` (in round order, for paired ratios)."""
    jfns, out = {}, {}
    for name, (fn, x0) in fns.items():
        jfns[name] = (jax.jit(fn), x0)
        t0 = time.perf_counter()
        jax.block_until_ready(jfns[name][0](x0))
        out[name] = {"compile_s": time.perf_counter() - t0, "times_s": []}
    for _ in range(repeats):
        for name, (jfn, x0) in jfns.items():
            t0 = time.perf_counter()
            jax.block_until_ready(jfn(x0))
            out[name]["times_s"].append(time.perf_counter() - t0)
    for r in out.values():
        r.update(median_s=statistics.median(r["times_s"]), min_s=min(r["times_s"]), repeats=repeats)
    return out


def _cpu_model() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("jax", "jaxlib", "numpy", "equinox", "jax-cfd", "jax-md"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _git_commit() -> str | None:
    try:
        return (
            subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"],
                cwd=RESULTS.parent,
                capture_output=True,
                text=True,
                timeout=5,
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.SubprocessError):
        return None


def machine() -> dict:
    """The machine and software a result was measured on."""
    dev = jax.devices()[0]
    return {
        "platform": dev.platform,
        "device": getattr(dev, "device_kind", str(dev)),
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "jax": jax.__version__,
        "versions": _versions(),
        "git_commit": _git_commit(),
        "devices": len(jax.devices()),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "load_average": os.getloadavg(),
    }


def write_json(data: dict, path) -> pathlib.Path:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, default=str))
    return path

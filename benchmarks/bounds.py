"""What the physical bounds cost: a guarded chunk with and without them.

    python benchmarks/run.py bounds [--quick] [--json FILE]

One chunk of ``CHUNK`` outer steps of the driver
(:func:`ibmdem_jax.core.driver.make_chunk`) is timed twice, in turns
(compiled, warm-up excluded, median of repeats): guarded as before the
bounds (finiteness and the scene's own status, e.g. a pair-list overflow),
and with the :func:`~ibmdem_jax.coupling.rollout.simulation_bounds` on top
(max |u| per velocity component, max particle speed, pair and wall overlaps,
every step). Scenes: a 3D settling sphere at D/dx = 5 (``--quick``) and the
inclined plane (250 grains, D/dx = 5, float32). Reported: the ratio of the
medians, of the minima, and the median of the paired (same round) ratios;
on a loaded machine the minima and the paired ratio are the ones to read.
"""

from __future__ import annotations

import argparse
import statistics

import jax.numpy as jnp

from benchmarks.common import RESULTS, machine, time_interleaved, write_json

CHUNK = 10


def _cases(quick: bool):
    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.scenes import registry
    from ibmdem_jax.scenes.inclined_plane import record_dt

    spec = registry.get("settling")
    scene = spec.build(spec.resolve(resolution=5, t_end=0.05))
    yield "settling D/dx=5", make_simulation(scene), scene
    if not quick:
        spec = registry.get("inclined-plane")
        p = spec.resolve(resolution=5, dtype="float32", t_end=0.01)
        scene = spec.build(p)
        yield "inclined-plane D/dx=5", make_simulation(scene, dt=record_dt(scene, 1)), scene


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py bounds")
    ap.add_argument("--quick", action="store_true", help="the settling sphere only")
    ap.add_argument("--json", default=str(RESULTS / "bounds.json"))
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)

    from ibmdem_jax.core.driver import _combine, make_chunk
    from ibmdem_jax.coupling.rollout import simulation_bounds

    rows = []
    for name, sim, scene in _cases(args.quick):
        step = lambda s, sim=sim: sim.step(s, sim.params)  # noqa: E731
        bounds = simulation_bounds(sim, scene.walls)
        plain = make_chunk(step, None, CHUNK, True, sim.status)
        guarded = make_chunk(step, None, CHUNK, True, _combine([sim.status, bounds], False))
        fns = {
            "finite + status": (lambda s, f=plain: f(s, jnp.int32(CHUNK))[0], sim.state),
            "+ bounds": (lambda s, f=guarded: f(s, jnp.int32(CHUNK))[0], sim.state),
        }
        t = time_interleaved(fns, repeats=args.repeats)
        base, with_b = t["finite + status"]["median_s"], t["+ bounds"]["median_s"]
        rows.append(
            {
                "scene": name,
                "grid": list(sim.grid.shape),
                "particles": int(scene.particles.count),
                "chunk_steps": CHUNK,
                "plain_ms_per_step": 1e3 * base / CHUNK,
                "bounds_ms_per_step": 1e3 * with_b / CHUNK,
                "ratio": with_b / base,
                "ratio_of_minima": t["+ bounds"]["min_s"] / t["finite + status"]["min_s"],
                "paired_ratio_median": statistics.median(
                    b / a for a, b in zip(t["finite + status"]["times_s"], t["+ bounds"]["times_s"])
                ),
                "times_ms": {k: [1e3 * x for x in v["times_s"]] for k, v in t.items()},
            }
        )
        r = rows[-1]
        print(
            f"{name:>24s}: {1e3 * base / CHUNK:8.2f} -> {1e3 * with_b / CHUNK:8.2f} ms/step "
            f"(medians {r['ratio']:5.3f} x, minima {r['ratio_of_minima']:5.3f} x, "
            f"paired {r['paired_ratio_median']:5.3f} x)",
            flush=True,
        )
    out = {"benchmark": "bounds", "machine": machine(), "rows": rows}
    write_json(out, args.json)
    return out


if __name__ == "__main__":
    main()

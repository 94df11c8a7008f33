"""Fluid demo (``python -m ibmdem_jax.jobs.fluid_demo``).

Runs the Taylor-Green convergence study at n = 16, 32, 64 through the scene
API, writes one JSON summary and one HDF5 file per run, and plots the error
against the grid spacing with the second-order slope. Output: ``out/fluid_demo/``.
"""

from __future__ import annotations

import math
import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..cli import versions  # noqa: E402
from ..io.summary import write_outputs  # noqa: E402
from ..scenes import registry  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    out = pathlib.Path(argv[0] if argv else "out/fluid_demo")
    out.mkdir(parents=True, exist_ok=True)
    spec = registry.get("taylor-green")
    rows = []
    for n in (16, 32, 64):
        params = spec.resolve(n=n)
        t0 = time.perf_counter()
        res = spec.run(spec.build(params), params, progress=True)
        wall = time.perf_counter() - t0
        write_outputs(
            out,
            f"taylor_green_n{n}",
            spec.name,
            params,
            res,
            wall,
            versions(),
            spec.effect_names(params),
        )
        rows.append((n, res.metrics["l2_error"], wall))
        print(f"n={n:4d}  l2_error={res.metrics['l2_error']:.3e}  wall={wall:.2f}s", flush=True)
    order = math.log2(rows[-2][1] / rows[-1][1])
    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    h = [2 * math.pi / n for n, _, _ in rows]
    ax.loglog(h, [e for _, e, _ in rows], "o-", label=f"ibmdem_jax (order {order:.2f})")
    ax.loglog(h, [rows[0][1] * (x / h[0]) ** 2 for x in h], "k--", label="slope 2")
    ax.set_xlabel("grid spacing h [m]")
    ax.set_ylabel("relative L2 error")
    ax.set_title("2D Taylor-Green vortex")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "taylor_green_convergence.png", dpi=120)
    print(f"observed order {order:.2f}; wrote {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

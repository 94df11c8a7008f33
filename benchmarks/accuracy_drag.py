"""Stokes drag of a simple cubic array (scene ``drag-periodic``) against
Hasimoto/Zick-Homsy across D/dx: error versus wall time."""

from __future__ import annotations

import time


def run_drag(resolution: int, box_over_d: float = 3.0):
    from ibmdem_jax.scenes import registry

    spec = registry.get("drag-periodic")
    p = spec.resolve(resolution=resolution, box_over_d=box_over_d)
    t0 = time.perf_counter()
    m = spec.run(spec.build(p), p, progress=False).metrics
    wall = time.perf_counter() - t0
    return {
        "resolution": resolution,
        "box_over_d": box_over_d,
        "K": m["drag_over_stokes"],
        "K_ref": m["hasimoto"],
        "error": m["drag_over_stokes"] / m["hasimoto"] - 1,
        "wall_s": wall,
    }


def plot_drag(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    w = [r["wall_s"] for r in rows]
    e = [max(abs(r["error"]), 1e-5) for r in rows]
    ax.loglog(w, e, "o-")
    for r, x, y in zip(rows, w, e):
        ax.annotate(f"D/dx={r['resolution']}", (x, y), textcoords="offset points", xytext=(4, 4))
    ax.set_xlabel("wall time [s] (CPU, float64)")
    ax.set_ylabel("|K / K_Hasimoto - 1|")
    ax.set_title("Stokes drag, simple cubic array, L/D = 3")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

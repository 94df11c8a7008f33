"""Limits a scene is checked against before anything is allocated.

:func:`check_fixed_dt`: a fixed outer step within the advective Courant
bound. :func:`check_memory`: the grid fits in the device's free memory.

Memory: a run holds its state and the temporaries of one compiled step at once. For
the coupled step, XLA's buffer assignment (``compiled.memory_analysis()``:
arguments + outputs + temporaries - aliased) gives, per grid cell, in units
of the float size (measured on the rebound and settling scenes at 24x24x42 to
40x40x70 cells and on the axisymmetric tier):

- 3D coupled: 30.7 float64 words per cell (245 B), 35.8 float32 words (143 B);
- axisymmetric coupled: 23.3 float64 words (186 B).

The estimate is ``ARRAYS_PER_CELL = 40`` float-sized words per cell (the
largest of these plus a margin for the recorded series, snapshots and the
runtime), times the cell count and the float size. A scene whose estimate
exceeds :data:`USABLE` of the memory the device has free is refused with a
``ValueError`` naming the cell count, the estimate, the memory and the largest
grid that fits. Free memory: a GPU's ``memory_stats()['bytes_limit']`` minus
``bytes_in_use``; on a CPU host ``MemAvailable`` of ``/proc/meminfo``
(unknown elsewhere: the check is then skipped).
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

#: float-sized words per grid cell held by a run (module doc)
ARRAYS_PER_CELL = 40
#: fraction of the free memory a run may plan to use
USABLE = 0.9


def estimate_bytes(cells, dtype: str = "float64") -> int:
    """Bytes a run on a grid of ``cells`` (a tuple of cell counts) needs."""
    word = 4 if dtype == "float32" else 8
    return int(ARRAYS_PER_CELL * word * math.prod(int(n) for n in cells))


def available_bytes() -> int | None:
    """Free memory of the default JAX device [bytes], or None if unknown."""
    import jax

    dev = jax.devices()[0]
    if dev.platform != "cpu":
        try:
            stats = dev.memory_stats() or {}
        except Exception:  # noqa: BLE001 (a backend without statistics)
            stats = {}
        if "bytes_limit" in stats:
            return int(stats["bytes_limit"]) - int(stats.get("bytes_in_use", 0))
        return None
    try:
        for line in pathlib.Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def check_memory(cells, dtype: str = "float64", available: int | None = None) -> None:
    """``ValueError`` when a grid of ``cells`` would not fit in memory.

    ``available``: free bytes (default: :func:`available_bytes`); nothing is
    checked when that is unknown."""
    free = available_bytes() if available is None else int(available)
    if free is None:
        return
    need = estimate_bytes(cells, dtype)
    if need <= USABLE * free:
        return
    n = math.prod(int(c) for c in cells)
    fit = USABLE * free / need  # allowed fraction of today's cells
    scale = fit ** (1.0 / len(cells))
    raise ValueError(
        f"domain.cells = {tuple(int(c) for c in cells)} ({n:.3g} cells, {dtype}) needs about "
        f"{need / 2**30:.3g} GiB ({ARRAYS_PER_CELL} words per cell) but the device has "
        f"{free / 2**30:.3g} GiB free; allowed at most {int(n * fit):.3g} cells "
        f"(scale every axis by {scale:.2f} or less: a lower resolution or a smaller box)"
    )


def cells_fitting(free_bytes: int, dtype: str = "float64") -> int:
    """The largest cell count :func:`check_memory` accepts with ``free_bytes`` free."""
    word = 4 if dtype == "float32" else 8
    return int(np.floor(USABLE * free_bytes / (ARRAYS_PER_CELL * word)))


def check_fixed_dt(time, domain, particles) -> None:
    """A fixed ``time.dt`` within the advective limit ``u_ref dt / h <= 1``
    (the explicit advection's Courant bound, the top of ``time.cfl``'s
    range); ``u_ref`` defaults to the largest initial particle speed. The
    viscous term sets no bound here: the coupled scenes integrate it by
    Crank-Nicolson, and the fluid scenes check their own scheme."""
    from ..core.validate import is_concrete

    if time.dt is None or not is_concrete(time.dt):
        return
    u_ref = time.u_ref
    if u_ref is None and particles is not None and is_concrete(particles.velocity):
        u_ref = float(np.max(np.linalg.norm(np.asarray(particles.velocity), axis=-1)))
    if not u_ref:
        return
    h = min(domain.spacing)
    limit = h / float(u_ref)
    if float(time.dt) > limit:
        raise ValueError(
            f"time.dt = {float(time.dt):g} s is above the stability limit {limit:.4g} s "
            f"(advective Courant number u_ref dt / h <= 1, u_ref = {float(u_ref):.4g} m/s, "
            f"h = {h:.4g} m); allowed (0, {limit:.4g}]"
        )

"""Substep scans for the IBM coupling and a host loop for neighbour-list overflow.

- ``substep_count(dt_outer, t_c, steps_per_tc=20)``: DEM substeps per outer
  (fluid) step so that a contact spans at least ``steps_per_tc`` steps.
- ``run_substeps``: ``n_sub`` DEM steps with the external force and torque
  held constant (``lax.scan``; compile time independent of ``n_sub``).
- ``rollout_dem``: chunked host loop; when a chunk ends with the pair list's
  overflow flag set, the list is reallocated from the sizes it recorded and
  the chunk is replayed from its saved initial state (nothing is dropped).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import equinox as eqx
import jax
import numpy as np

from ..core.validate import check_int, check_range
from .pairs import reallocate


def substep_count(dt_outer: float, t_c: float, steps_per_tc: int = 20) -> int:
    """ceil(dt_outer * steps_per_tc / t_c), at least 1 (host-side, concrete)."""
    check_range("dt_outer", dt_outer, 0.0, None, lo_open=True)
    check_range("t_c", t_c, 0.0, None, lo_open=True)
    check_int("steps_per_tc", steps_per_tc, 1, None)
    return max(1, math.ceil(float(dt_outer) * steps_per_tc / float(t_c) - 1e-9))


def run_substeps(
    step_fn,
    state,
    params,
    external_force,
    external_torque,
    dt,
    n_sub: int,
    observe=None,
    unroll: int = 1,
):
    """``n_sub`` DEM steps of size ``dt``; returns (state, observations or None).

    ``unroll`` (static) unrolls the scan body that many times: on CPU this
    amortises the per-iteration loop overhead (compile time grows with
    ``unroll``, never with ``n_sub``).
    """

    def body(s, _):
        s = step_fn(s, params, external_force, external_torque, dt)
        return s, (observe(s) if observe is not None else None)

    return jax.lax.scan(body, state, None, length=n_sub, unroll=unroll)


@functools.lru_cache(maxsize=64)
def make_chunk_runner(step_fn, chunk: int, observe: Callable | None = None):
    """Jitted ``(state, params, f_ext, t_ext, dt) -> (state, obs)`` running ``chunk`` steps.

    Cached per (``step_fn``, ``chunk``, ``observe``) (by identity), so repeated
    rollouts with one step function reuse its compiled chunks."""

    @eqx.filter_jit
    def run(state, params, f_ext, t_ext, dt):
        return run_substeps(step_fn, state, params, f_ext, t_ext, dt, chunk, observe)

    return run


def rollout_dem(
    step_fn,
    state,
    params,
    n_steps: int,
    dt,
    *,
    space=None,
    external_force=None,
    external_torque=None,
    observe: Callable | None = None,
    chunk: int = 100,
    grow: float = 1.5,
    max_retries: int = 8,
    on_realloc: Callable | None = None,
    until: Callable | None = None,
):
    """Run ``n_steps`` steps in chunks; reallocate and replay on pair-list overflow.

    Returns ``(state, obs)`` with ``obs`` the observations stacked over steps
    (or None). ``space`` is needed for cell lists. ``on_realloc(old, new)``
    is called with the old and new capacities after each reallocation.
    ``until(state) -> bool`` is called on the host after each completed chunk;
    True ends the run there (fewer than ``n_steps`` steps, ``obs`` as far as run).
    """
    check_int("n_steps", n_steps, 0, None)
    check_int("chunk", chunk, 1, None)
    runners: dict = {}
    pieces = []
    done = 0
    while done < n_steps:
        length = min(chunk, n_steps - done)
        key = (
            length,
            None if state.pairs is None else (state.pairs.capacity, state.pairs.cell_capacity),
        )
        start = state
        for _attempt in range(max_retries + 1):
            if key not in runners:
                runners[key] = make_chunk_runner(step_fn, length, observe)
            new, obs = runners[key](start, params, external_force, external_torque, dt)
            if new.pairs is None or not bool(new.pairs.overflow):
                break
            need_k, need_c = (int(x) for x in np.asarray(new.pairs.needed))
            pl = start.pairs
            cap = max(math.ceil(grow * need_k), pl.capacity + 1)
            ccap = max(math.ceil(grow * need_c), pl.cell_capacity)
            if need_c <= pl.cell_capacity:
                ccap = pl.cell_capacity
            p = start.particles
            new_pl, hist = reallocate(pl, p.pos, p.radius, space, cap, ccap, start.pair_hist)
            if on_realloc is not None:
                on_realloc((pl.capacity, pl.cell_capacity), (cap, ccap))
            start = eqx.tree_at(
                lambda s: (s.pairs, s.pair_hist), start, (new_pl, hist), is_leaf=lambda x: x is None
            )
            key = (length, (cap, ccap))
        else:
            raise RuntimeError(f"pair list still overflows after {max_retries} reallocations")
        state = new
        if obs is not None:
            pieces.append(jax.tree_util.tree_map(np.asarray, obs))
        done += length
        if until is not None and until(state):
            break
    out = None
    if pieces:
        out = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, 0), *pieces)
    return state, out

"""Host-side run driver: chunked ``lax.scan`` rollouts with progress and guards.

A scene's pure ``step_fn(state) -> state`` is advanced in fixed-length jitted
chunks (one compilation whatever the number of steps). Between chunks the host
updates a tqdm progress bar. Inside a chunk every new state is classified by a
:class:`~ibmdem_jax.core.results.RESULTS` code: non-finite, or whatever the
caller's ``status(state)`` reports (e.g. a neighbour-list overflow). The first
state that is not ``successful`` is *not* accepted and the chunk stops there,
keeping the last good state. On the host:

- ``neighbor_overflow`` (or any code the caller's ``recover`` handles): the
  last good state is handed to ``recover(good, bad)``, which returns it with
  larger capacities (``bad`` holds the sizes needed), and the run goes on
  from it, so the rejected step is re-run and nothing is dropped;
- ``nonfinite``: :class:`~ibmdem_jax.core.results.SimulationError` names the
  step, the quantity (pytree path) and the index where it went wrong, and
  carries the last good state.

A ``hook`` (e.g. :class:`ibmdem_jax.io.recording.PhaseHook`) sees the state
at fixed step counts: chunks end where ``hook.offset + done`` is a multiple
of ``hook.every`` (the same compiled chunk, run with a smaller
``n_active``), and ``hook(done, state, pieces)`` is called after every chunk
(``pieces``: the observations so far, one dict per chunk). ``start`` resumes
a rollout after ``start`` of its ``n_steps`` steps: the chunk length is that
of the whole rollout, so a resumed run executes the same chunk program.

For differentiation use the pure functions directly (``lax.scan`` over
``step_fn``); this driver is for running, recording and writing output.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .results import RESULTS, SimulationError

Observe = Callable[[Any], dict]


def _all_finite(tree) -> jax.Array:
    leaves = [x for x in jax.tree_util.tree_leaves(tree) if jnp.issubdtype(x.dtype, jnp.inexact)]
    if not leaves:
        return jnp.array(True)
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in leaves]))


def first_nonfinite(tree) -> tuple[str, tuple] | None:
    """Host-side: the pytree path and index of the first non-finite entry."""
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        arr = np.asarray(leaf)
        if not np.issubdtype(arr.dtype, np.inexact):
            continue
        bad = ~np.isfinite(arr)
        if bad.any():
            idx = np.unravel_index(int(np.argmax(bad)), arr.shape) if arr.ndim else ()
            return jax.tree_util.keystr(path), tuple(int(i) for i in idx)
    return None


def make_chunk(
    step_fn, observe: Observe | None, chunk: int, check_finite: bool = True, status=None
):
    """Jitted ``(state, n_active) -> (state, n_done, result, observations)``.

    Runs ``chunk`` scan iterations; iterations ``>= n_active`` and all
    iterations after a rejected step leave the state unchanged. ``n_done`` is
    the number of accepted steps, ``result`` the :class:`RESULTS` code of the
    first rejected step (``successful`` if none). ``status(state) -> RESULTS``
    classifies a new state beyond finiteness.
    """

    def classify(new):
        code = RESULTS.successful if status is None else status(new)
        if check_finite:
            code = RESULTS.where(_all_finite(new), code, RESULTS.nonfinite)
        return code

    @jax.jit
    def run(state, n_active):
        def body(carry, i):
            state, n_done, result = carry
            active = (result == RESULTS.successful) & (i < n_active)

            def advance(s):
                new = step_fn(s)
                code = classify(new)
                ok = code == RESULTS.successful
                new = jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, s)
                return new, code

            state, code = jax.lax.cond(active, advance, lambda s: (s, RESULTS.successful), state)
            n_done = n_done + (active & (code == RESULTS.successful)).astype(jnp.int32)
            result = RESULTS.where(result == RESULTS.successful, code, result)  # sticky
            obs = observe(state) if observe is not None else {}
            return (state, n_done, result), obs

        init = (state, jnp.int32(0), RESULTS.successful)
        (state, n_done, result), obs = jax.lax.scan(body, init, jnp.arange(chunk))
        return state, n_done, result, obs

    return run


def rollout(
    step_fn: Callable,
    state,
    n_steps: int,
    *,
    observe: Observe | None = None,
    chunk: int | None = None,
    progress: bool = True,
    desc: str = "run",
    check_finite: bool = True,
    status: Callable | None = None,
    recover: Callable | None = None,
    max_recoveries: int = 16,
    events: list | None = None,
    hook=None,
    start: int = 0,
):
    """Advance ``state`` by ``n_steps`` applications of ``step_fn``.

    Returns ``(state, series)`` where ``series`` maps each observable name to
    a NumPy array of shape ``(n_steps, ...)`` (the value after each step).
    ``status``/``recover``: see the module doc (``recover(good, bad, result)``
    returns the state to go on from, or None if it cannot handle ``result``);
    each recovery appends ``(step, message)`` to ``events`` when given.
    ``hook``/``start``: see the module doc; the series then holds the steps
    after ``start`` only, ``(n_steps - start, ...)``.
    Raises :class:`SimulationError` on a non-finite state, keeping the last
    good state in the exception, and on a code nothing recovers.
    """
    n_steps = int(n_steps)
    if chunk is None:
        chunk = max(1, min(n_steps, max(50, math.ceil(n_steps / 40))))
    run = make_chunk(step_fn, observe, chunk, check_finite, status)
    done = int(start)
    if not 0 <= done <= n_steps:
        raise ValueError(f"start = {done} must lie in [0, {n_steps}] (the rollout's steps)")
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_steps, initial=done, desc=desc, unit="step", leave=False)
    pieces: list[dict] = []
    every = int(getattr(hook, "every", 0) or 0)
    offset = int(getattr(hook, "offset", 0) or 0)
    recoveries = 0
    try:
        while done < n_steps:
            want = min(chunk, n_steps - done)
            if every > 0:
                want = min(want, every - (offset + done) % every)
            state, n_done, result, obs = run(state, jnp.int32(want))
            n_done = int(n_done)
            pieces.append(jax.tree_util.tree_map(lambda x, n=n_done: np.asarray(x)[:n], obs))
            done += n_done
            if bar is not None:
                bar.update(n_done)
            if hook is not None:
                hook(done, state, pieces)
            if n_done == want:
                continue
            bad = jax.jit(step_fn)(state)
            if bool(result == RESULTS.nonfinite):
                where = first_nonfinite(bad) or ("<unknown>", ())
                raise SimulationError(
                    f"non-finite value in {where[0]} at index {where[1]} at step {done + 1}; "
                    f"the last good state (after step {done}) is kept",
                    step=done + 1,
                    quantity=where[0],
                    index=where[1],
                    last_good_state=state,
                )
            fixed = recover(state, bad, result) if recover is not None else None
            if fixed is None or recoveries >= max_recoveries:
                raise SimulationError(
                    f"run stopped at step {done + 1}: {RESULTS[result]}; the last good state "
                    f"(after step {done}) is kept",
                    step=done + 1,
                    quantity="result",
                    index=(),
                    last_good_state=state,
                )
            if events is not None:
                events.append((done + 1, RESULTS[result]))
            state = fixed
            recoveries += 1
    finally:
        if bar is not None:
            bar.close()
    series = {}
    if pieces and pieces[0]:
        series = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs, axis=0), *pieces)
    return state, series

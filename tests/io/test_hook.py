"""The driver's hook: chunks end on multiples of ``every`` (offset by ``offset``),
and ``start`` resumes a rollout with the same chunk program and result."""

import jax.numpy as jnp
import numpy as np

from ibmdem_jax.core.driver import rollout


class Hook:
    def __init__(self, every, offset=0):
        self.every, self.offset, self.calls = every, offset, []

    def __call__(self, done, state, pieces):
        self.calls.append((done, float(state), sum(len(p["x"]) for p in pieces)))


def _step(x):
    return x * 1.01 + 0.5


def test_hook_sees_multiples_and_start_resumes_identically():
    observe = lambda s: {"x": s}  # noqa: E731
    full, series = rollout(_step, jnp.float64(1.0), 23, observe=observe, chunk=10, progress=False)
    hook = Hook(every=4, offset=1)
    out, s2 = rollout(
        _step, jnp.float64(1.0), 23, observe=observe, chunk=10, progress=False, hook=hook
    )
    assert [c[0] for c in hook.calls] == [3, 7, 11, 15, 19, 23]  # offset + done = 4k, and the end
    assert float(out) == float(full) and np.array_equal(s2["x"], series["x"])
    # resume after 11 steps from the hook's state: same steps, same final value
    s11 = hook.calls[2][1]
    out2, tail = rollout(
        _step, jnp.float64(s11), 23, observe=observe, chunk=10, progress=False, start=11
    )
    assert float(out2) == float(full) and np.array_equal(tail["x"], series["x"][11:])

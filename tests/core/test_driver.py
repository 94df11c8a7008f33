"""The guarded driver: result codes, recovery, last good state, aligned records."""

import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.core.driver import rollout
from ibmdem_jax.core.results import RESULTS, SimulationError


def _counter():
    """State (x, cap): x counts steps; ``status`` flags an overflow once x
    exceeds cap, and ``recover`` doubles cap (as a pair list is grown)."""

    def step(s):
        x, cap = s
        return (x + 1.0, cap)

    def status(s):
        return RESULTS.where(s[0] > s[1], RESULTS.neighbor_overflow, RESULTS.successful)

    def recover(good, bad, result):
        assert bool(result == RESULTS.neighbor_overflow)
        assert float(bad[0]) == float(good[0]) + 1  # the rejected step's state
        return (good[0], good[1] * 2)

    return step, status, recover


@pytest.mark.parametrize("chunk", [1, 3, 7, 50])
def test_recovered_run_rejects_the_failing_step_and_keeps_records_aligned(chunk):
    step, status, recover = _counter()
    events = []
    state, ser = rollout(
        step,
        (jnp.float64(0.0), jnp.float64(2.0)),
        40,
        observe=lambda s: {"x": s[0]},
        chunk=chunk,
        progress=False,
        status=status,
        recover=recover,
        events=events,
    )
    np.testing.assert_array_equal(ser["x"], np.arange(1, 41))  # every step once, in order
    assert float(state[0]) == 40 and float(state[1]) >= 40
    assert [e[0] for e in events] == [3, 5, 9, 17, 33]  # the steps that overflowed


def test_unrecovered_code_stops_with_the_last_good_state():
    step, status, _ = _counter()
    with pytest.raises(SimulationError, match="neighbour list") as err:
        rollout(
            step, (jnp.float64(0.0), jnp.float64(5.0)), 20, chunk=4, progress=False, status=status
        )
    assert err.value.step == 6 and float(err.value.last_good_state[0]) == 5


def test_nonfinite_state_names_step_and_keeps_last_good():
    def step(x):
        return jnp.where(x > 2.5, jnp.nan, x + 1.0)

    with pytest.raises(SimulationError, match="step 4") as err:
        rollout(step, jnp.float64(0.0), 10, chunk=3, progress=False)
    assert float(err.value.last_good_state) == 3.0

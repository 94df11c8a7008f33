"""A stopped run's file: the last good state and why the run stopped.

The run is the collision scene with a contact so soft (t_c = 3 ms at 1 m/s on
R = 1 mm) that the wall overlap passes R/2 (tests/stability/test_divergence.py).
"""

import numpy as np
import pytest

import ibmdem_jax as ib
from ibmdem_jax.cli import main
from ibmdem_jax.core.results import SimulationError
from ibmdem_jax.io.state import state_leaves


def test_api_run_writes_the_last_good_state_and_the_stop_record(tmp_path):
    path = tmp_path / "soft.h5"
    with pytest.raises(SimulationError, match=str(path)) as err:
        ib.run("collision", t_c=3e-3, checkpoint=path)
    e = err.value
    back = ib.load(path)
    rec = back.stopped
    assert (rec["code"], rec["quantity"], rec["place"]) == ("overlap_bound", "wall overlap", [0, 0])
    assert (rec["step"], rec["time"], rec["value"]) == (e.step, e.time, e.value)
    assert back.steps == e.step - 1 and len(back.series["t"]) == e.step - 1
    kept = {k: np.asarray(v) for k, v in state_leaves(e.last_good_state).items()}
    assert set(back.state) == set(kept)
    for k, v in kept.items():
        np.testing.assert_array_equal(back.state[k], v)  # written as is, bit for bit
        assert not np.issubdtype(v.dtype, np.inexact) or np.all(np.isfinite(v))


def test_cli_prints_one_line_and_exits_3(tmp_path, capsys):
    path = tmp_path / "soft.h5"
    rc = main(["run", "collision", "--set", "t_c=0.003", "--out", str(path), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 3 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("error: run stopped: wall overlap at particle 0 / wall 0")
    assert ib.load(path).stopped["quantity"] == "wall overlap"


def test_resuming_a_stopped_file_stops_at_the_same_step(tmp_path):
    """The file's last good state is a checkpoint: resuming it re-runs the
    rejected step and stops there again, with the same value (same machine
    and dtype, bit for bit)."""
    path = tmp_path / "soft.h5"
    with pytest.raises(SimulationError) as first:
        ib.run("collision", t_c=3e-3, checkpoint=path)
    with pytest.raises(SimulationError) as again:
        ib.resume(path)
    a, b = first.value, again.value
    assert (b.step, b.quantity, b.index, b.time, b.value) == (
        a.step,
        a.quantity,
        a.index,
        a.time,
        a.value,
    )
    assert ib.load(path).stopped["step"] == a.step  # the rewritten file says so again

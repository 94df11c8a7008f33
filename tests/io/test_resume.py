"""Checkpoint and resume survive ``kill -9``: a real ``ibmdem run`` subprocess is
killed before its first checkpoint, in the prescribed approach and in the free
phase (after a resume), and ``ibmdem resume`` ends bit-identical to an
uninterrupted run (rebound, axisymmetric, D/h = 6, 62 steps: 41 approach, 21 free)."""

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from ibmdem_jax.cli import main
from ibmdem_jax.io.hdf5 import read_run

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARGS = ["--set", "resolution=6", "--set", "geometry=axisymmetric", "--set", "t_end=0.035"]
ARGS += ["--quiet", "--snapshot-every", "5"]
ENV = dict(
    os.environ,
    PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""),
    JAX_ENABLE_COMPILATION_CACHE="false",
    JAX_PLATFORMS="cpu",
)


def _cli(*args):
    return [sys.executable, "-m", "ibmdem_jax.cli", *args]


def _popen(*args):
    return subprocess.Popen(
        _cli(*args), env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


def _progress(path):
    """``(complete, phase_index, phase_done)`` of a run file, None if unreadable yet."""
    try:
        with h5py.File(path, "r") as f:
            ck = json.loads(f.attrs.get("checkpoint_json", "null"))
            if ck is None:
                return (True, None, None)
            return (False, ck["phase_index"], ck["phase_done"])
    except (OSError, KeyError):
        return None


def _kill_when(proc, path, cond, timeout=120.0):
    """SIGKILL ``proc`` as soon as the run file satisfies ``cond``; the file's progress."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        st = _progress(path)
        if st is not None and cond(st):
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            return _progress(path)
        assert proc.poll() is None, f"run ended before the kill: {proc.stderr.read()}"
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    raise AssertionError(f"{path} never reached the kill moment")


@pytest.mark.slow
def test_kill9_then_resume_is_bit_identical(tmp_path, capsys):
    ref_path, path, early = tmp_path / "ref.h5", tmp_path / "run.h5", tmp_path / "early.h5"
    ref = _popen("run", "rebound", *ARGS, "--out", str(ref_path))
    # killed before its first checkpoint: resume says so, exit 2
    proc = _popen("run", "rebound", *ARGS, "--checkpoint-every", "1", "--out", str(early))
    st = _kill_when(proc, early, lambda s: True)
    assert st == (False, -1, 0)
    assert main(["resume", str(early)]) == 2
    err = capsys.readouterr().err
    assert "no checkpoint yet" in err and len(err.strip().splitlines()) == 1
    # killed in the prescribed approach (phase 0) after a few checkpoints
    proc = _popen("run", "rebound", *ARGS, "--checkpoint-every", "1", "--out", str(path))
    st = _kill_when(proc, path, lambda s: s[1] == 0 and s[2] >= 3)
    assert st[0] is False and st[1] == 0 and 3 <= st[2] < 41
    assert read_run(path)["state"] is not None  # the last complete checkpoint reads back
    # resumed, then killed again in the free phase (phase 1)
    proc = _popen("resume", str(path), "--quiet")
    st = _kill_when(proc, path, lambda s: s[1] == 1 and s[2] >= 1)
    assert st[0] is False and st[1] == 1 and 1 <= st[2] < 21
    res = subprocess.run(_cli("resume", str(path), "--quiet"), env=ENV, capture_output=True)
    assert res.returncode == 0, res.stderr
    assert ref.wait(timeout=120) == 0, ref.stderr.read()
    a, b = read_run(ref_path), read_run(path)
    assert a["complete"] and b["complete"] and a["steps"] == b["steps"] == 62
    assert a["metrics"] == b["metrics"]
    for key in ("series", "fields", "state"):
        assert a[key].keys() == b[key].keys()
        for k in a[key]:
            assert np.array_equal(a[key][k], b[key][k]), (key, k)
    assert [s.step for s in a["snapshots"]] == [s.step for s in b["snapshots"]]
    for sa, sb in zip(a["snapshots"], b["snapshots"]):
        for k in sa.fields:
            assert np.array_equal(sa.fields[k], sb.fields[k]), (sa.step, k)
    assert main(["resume", str(path)]) == 2
    assert "finished run" in capsys.readouterr().err
    assert main(["resume", str(ref_path.with_suffix(".xmf"))]) == 2  # not a run file
    assert "not a readable HDF5 run file" in capsys.readouterr().err

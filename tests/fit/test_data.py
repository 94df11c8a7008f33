"""``load_fit_data``: the three kinds of file and every bad-data case."""

import numpy as np
import pytest

from ibmdem_jax.data import data_file
from ibmdem_jax.fit.data import load_fit_data
from ibmdem_jax.io.hdf5 import write_run
from ibmdem_jax.scenes import registry


def test_gondret_files_are_trajectories():
    d27 = load_fit_data(str(data_file("gondret2002", "gondret27_expy.dat")))
    d152 = load_fit_data(str(data_file("gondret2002", "gondret152_expy.dat")))
    assert (d27.kind, d27.source, d27.params, len(d27)) == ("trajectory", "text", None, 21)
    assert (d152.kind, len(d152)) == ("trajectory", 98)
    # first and last rows of the digitised St = 27 file
    assert d27["t"][0] == 0.00063012 and d27["gap"][0] == 0.0001578
    assert d27["gap"][-1] == 9.96e-05
    # the apex of the first rebound at St = 27: 1.97 mm (shared/data/README.md)
    assert d27["gap"].max() == pytest.approx(1.97e-3, abs=0.01e-3)


@pytest.mark.parametrize("sep", [",", " ", "\t"])
def test_points_file_with_header(tmp_path, sep):
    path = tmp_path / "points.csv"
    path.write_text(f"# Gondret et al. 2002\nSt{sep}e\n27{sep}0.38\n152{sep}0.75\n742{sep}0.9\n")
    d = load_fit_data(path)
    assert d.kind == "points" and d.source == "text"
    np.testing.assert_array_equal(d["St"], [27.0, 152.0, 742.0])
    np.testing.assert_array_equal(d["e"], [0.38, 0.75, 0.9])


def test_explicit_kind_and_trajectory_header(tmp_path):
    path = tmp_path / "p.txt"
    path.write_text("10 0.1\n100 0.6\n1000 0.9\n")
    assert load_fit_data(path, kind="points").kind == "points"
    assert load_fit_data(path).kind == "trajectory"  # no header: a trajectory (rises 3 times)
    path.write_text("t,gap\n0,1e-4\n1e-3,2e-4\n2e-3,3e-4\n")
    assert load_fit_data(path).kind == "trajectory"


def _run_file(path, t, gap, params=None):
    params = params or registry.get("rebound").resolve()
    result = registry.RunResult(
        metrics={"restitution": 0.4, "rebounded": True},
        steps=len(t),
        series={"t": np.asarray(t), "gap": np.asarray(gap), "velocity": np.zeros((len(t), 3))},
    )
    write_run(path, "rebound", params, result, {"jax": "x"})
    return path


def test_hdf5_run_file(tmp_path):
    t = np.linspace(0.0, 0.01, 6)
    gap = np.array([1e-3, 5e-4, 1e-5, 3e-4, 5e-4, 6e-4])
    path = _run_file(tmp_path / "run.h5", t, gap)
    d = load_fit_data(path)
    assert (d.kind, d.source, d.path) == ("trajectory", "hdf5", str(path))
    np.testing.assert_array_equal(d["t"], t)
    np.testing.assert_array_equal(d["gap"], gap)
    p = registry.get("rebound").resolve()
    # plain Python values back: floats, bools, strings, tuples
    assert d.params["e_max"] == p["e_max"] and d.params["lubrication"] is True
    assert d.params["geometry"] == "3d" and d.params["box"] == p["box"]
    assert d.metrics == {"restitution": 0.4, "rebounded": True}
    with pytest.raises(ValueError, match="kind = 'points' but an HDF5 run file"):
        load_fit_data(path, kind="points")


def _write(tmp_path, text, name="bad.dat"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


RISING = "0,1e-4\n1e-3,2e-4\n2e-3,3e-4\n"


@pytest.mark.parametrize(
    "content, kind, match",
    [
        (b"\xff\xfe\x00\x01garbage", None, "unreadable"),
        (b"\x89HDF\r\n\x1a\n truncated", None, "unreadable HDF5 file"),
        ("0,1e-4\n1e-3,2e-4\n", None, "2 data rows; a fit needs at least 3"),
        ("", None, "0 data rows"),
        ("St,e\n10,0.1\n", None, "1 data row;"),
        ("0,1e-4\n1e-3,nan\n2e-3,3e-4\n", None, "gap holds nan at row 1"),
        ("0,1e-4\ninf,2e-4\n2e-3,3e-4\n", None, "t holds inf at row 1"),
        ("0,1e-4\n2e-3,2e-4\n2e-3,3e-4\n", None, "times not increasing: t = 0.002 then 0.002"),
        ("0,1e-4\n2e-3,2e-4\n1e-3,3e-4\n", None, "times not increasing"),
        ("0,3e-4\n1e-3,2e-4\n2e-3,1e-4\n3e-3,2e-4\n", None, "no rebound: .* longest rise has 2"),
        ("St,e\n10,0.1\n-1,0.5\n100,0.7\n", None, r"St = -1 at row 1 .* allowed \[0, inf\)"),
        ("St,e\n10,0.1\n50,1.2\n100,0.7\n", None, r"e = 1.2 at row 1 .* allowed \[0, 1\]"),
        ("St,e\n10,-0.1\n50,0.2\n100,0.7\n", None, r"e = -0.1 at row 0"),
        ("time,height\n" + RISING, None, "header 'time,height' is not one of 'St,e'"),
        ("0,1e-4,5\n1e-3,2e-4,5\n", None, "line 1: 3 columns; expected 2"),
        (RISING + "x,y\n", None, "line 4: 'x,y' is not two numbers"),
        ("St,e\n10,0.1\n50,0.2\n100,0.7\n", "trajectory", "kind = 'trajectory' but its header"),
        (RISING, "run", r"kind = 'run' is not allowed; choose one of \['points', 'trajectory'\]"),
    ],
)
def test_bad_text_data(tmp_path, content, kind, match):
    with pytest.raises(ValueError, match=match):
        load_fit_data(_write(tmp_path, content), kind=kind)


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match="data file .*nope.dat not found"):
        load_fit_data(tmp_path / "nope.dat")
    with pytest.raises(ValueError, match="not found"):
        load_fit_data(tmp_path)  # a folder
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match="no rebound"):
        load_fit_data(_run_file(tmp_path / "fall.h5", t, 1.0 - t))  # falls, never rises
    with pytest.raises(ValueError, match="gap holds nan"):
        load_fit_data(_run_file(tmp_path / "nan.h5", t, np.where(t > 0.5, np.nan, t)))
    other = tmp_path / "other.h5"
    registry_result = registry.RunResult(metrics={}, steps=1, series={"t": t})
    write_run(other, "taylor-green", {"n": 8}, registry_result)
    with pytest.raises(ValueError, match="run file has no series gap"):
        load_fit_data(other)
    import h5py

    with h5py.File(tmp_path / "plain.h5", "w") as f:
        f["x"] = t
    with pytest.raises(ValueError, match="an HDF5 file but not an ibmdem_jax run file"):
        load_fit_data(tmp_path / "plain.h5")

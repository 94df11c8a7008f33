"""``ibmdem fit``: the summary, the tier registry, and exit 2 on bad input."""

import json
import re

import numpy as np
import pytest

from ibmdem_jax.cli import main
from ibmdem_jax.fit import tiers

REQUIRED = {
    "fitted",
    "initial",
    "standard_error",
    "loss_initial",
    "loss_final",
    "iterations",
    "wall_s",
    "correlation",
    "loss_history",
    "converged",
    "message",
    "tier",
    "data",
    "params",
    "device",
    "versions",
}


@pytest.fixture
def toy_registered(monkeypatch, toy):
    """The toy tier as ``ode``, in place of the real one."""
    monkeypatch.setitem(tiers._REGISTRY, "ode", toy.tier)


def _fit(data, *extra):
    return main(["fit", "rebound", "--data", str(data), *extra])


def test_fit_writes_summary(toy, toy_registered, toy_trajectory_file, tmp_path, capsys):
    out = tmp_path / "fit.json"
    # start from the scene's defaults (e_max 0.97, eta 4e-4) with t_c = the truth
    with pytest.raises(SystemExit, match="2"):  # argparse: --summary is required
        _fit(toy_trajectory_file, "--params", "eta,e_max", "--set", "t_c=1e-4")
    assert "required: --summary" in capsys.readouterr().err
    rc = _fit(
        toy_trajectory_file, "--params", "eta,e_max", "--set", "t_c=1e-4", "--summary", str(out)
    )
    assert rc == 0
    table = capsys.readouterr().out
    assert "e_max" in table and "std error" in table and "converged: yes" in table
    s = json.loads(out.read_text())
    assert REQUIRED <= set(s)
    assert s["params"] == ["eta", "e_max"] and s["tier"] == "ode" and s["scene"] == "rebound"
    assert s["data"] == str(toy_trajectory_file) and s["data_kind"] == "trajectory"
    assert s["initial"] == {"eta": 4e-4, "e_max": 0.97}
    assert s["fixed"] == {"t_c": 1e-4} and s["case"]["t_c"] == 1e-4
    # noise-free toy data: the truth to the brief's 1e-3 (measured ~1e-10)
    for n in ("eta", "e_max"):
        assert s["fitted"][n] == pytest.approx(toy.TRUE[n], rel=1e-3)
    assert s["versions"]["jax"] and s["device"].startswith("cpu")
    assert len(s["loss_history"]) == s["iterations"] + 1


def test_quiet_prints_nothing(toy_registered, toy_trajectory_file, tmp_path, capsys):
    out = tmp_path / "fit.json"
    args = ["--params", "e_max", "--set", "eta=6e-4", "--quiet", "--summary", str(out)]
    assert _fit(toy_trajectory_file, *args, "--method", "adam", "--max-iter", "5") == 0
    assert capsys.readouterr().out == ""
    s = json.loads(out.read_text())
    assert s["method"] == "adam" and s["iterations"] == 5 and not s["converged"]


def _bad(tmp_path, content):
    path = tmp_path / "bad.dat"
    path.write_text(content)
    return path


@pytest.mark.parametrize(
    "case, match",
    [
        ("missing", "not found"),
        ("few", "2 data rows; a fit needs at least 3"),
        ("nan", "gap holds nan"),
        ("params", "unknown fit parameter 'bogus'; choose from t_c, e_max, eta"),
        ("empty_params", "no parameter to fit"),
        ("tier", r"tier = 'bogus' is not allowed; choose one of \['3d', 'axisymmetric', 'ode'\]"),
        ("scene", "scene 'settling' cannot be fitted; fittable: rebound"),
        ("set_key", "unknown parameter 'bogus' for scene 'rebound'; valid keys: diameter"),
        ("set_value", r"e_max = 2 is out of range; allowed \(0, 1\]"),
        ("method", "method = 'newton' is not allowed"),
        ("points_for_toy", "toy tier fits a trajectory, not points"),
        ("not_in_tier", "tier 'ode' cannot fit lub_cutoff; it takes t_c, e_max, eta"),
    ],
)
def test_bad_inputs_exit_2_with_one_line(
    toy_registered, toy_trajectory_file, tmp_path, capsys, case, match
):
    data, params, extra, scene = toy_trajectory_file, "eta", [], "rebound"
    if case == "missing":
        data = tmp_path / "nope.dat"
    elif case == "few":
        data = _bad(tmp_path, "0,1e-4\n1e-3,2e-4\n")
    elif case == "nan":
        data = _bad(tmp_path, "0,1e-4\n1e-3,nan\n2e-3,3e-4\n")
    elif case == "not_in_tier":
        params = "eta,lub_cutoff"
    elif case == "params":
        params = "eta,bogus"
    elif case == "empty_params":
        params = ","
    elif case == "tier":
        extra = ["--tier", "bogus"]
    elif case == "scene":
        scene = "settling"
    elif case == "set_key":
        extra = ["--set", "bogus=1"]
    elif case == "set_value":
        extra = ["--set", "e_max=2"]
    elif case == "method":
        extra = ["--method", "newton"]
    elif case == "points_for_toy":
        data = _bad(tmp_path, "St,e\n10,0.1\n50,0.2\n100,0.7\n")
    summary = tmp_path / "fit.json"
    argv = ["fit", scene, "--data", str(data), "--params", params, "--summary", str(summary)]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert re.search(match, err), err
    assert not summary.exists()


def test_missing_tier_module_is_a_clear_error(monkeypatch, tmp_path, capsys, toy_trajectory_file):
    monkeypatch.delitem(tiers._REGISTRY, "3d", raising=False)
    monkeypatch.setitem(tiers.TIER_MODULES, "3d", "ibmdem_jax.no_such_tier_module")
    with pytest.raises(ValueError, match="tier '3d' is not available: its module"):
        tiers.get_tier("3d")
    out = tmp_path / "fit.json"
    rc = _fit(toy_trajectory_file, "--params", "eta", "--tier", "3d", "--summary", str(out))
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no module named 'ibmdem_jax.no_such_tier_module'" in err


def test_module_that_does_not_register(monkeypatch):
    monkeypatch.delitem(tiers._REGISTRY, "3d", raising=False)
    monkeypatch.setitem(tiers.TIER_MODULES, "3d", "ibmdem_jax.fit.transforms")
    with pytest.raises(ValueError, match="ibmdem_jax.fit.transforms did not register it"):
        tiers.get_tier("3d")


def test_names_table_and_values():
    p = {"t_c": 2e-4, "e_max": 0.9, "eta": 1e-3, "mu": 0.1}
    assert tiers.initial_values(p, ["eta", "t_c"]) == {"eta": 1e-3, "t_c": 2e-4}
    assert tiers.with_values(p, {"e_max": 0.5})["e_max"] == 0.5 and p["e_max"] == 0.9
    with pytest.raises(ValueError, match="repeat"):
        tiers.check_names(["eta", "eta"])
    assert np.all([k in tiers.FIT_PARAMETERS for k in ("t_c", "e_max", "eta", "lub_cutoff")])

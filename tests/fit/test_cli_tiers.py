"""The ODE tier from the command line: ``ibmdem run rebound --set tier=ode``
writes the resolved run's metrics and series; ``ibmdem fit rebound --tier
ode`` fits a packaged Gondret trajectory and writes the summary."""

import json

import pytest

from ibmdem_jax.cli import main
from ibmdem_jax.data import GONDRET_CASES, data_file


def test_run_rebound_on_the_ode_tier(tmp_path):
    out = tmp_path / "ode.json"
    assert main(["run", "rebound", "--set", "tier=ode", "--quiet", "--summary", str(out)]) == 0
    s = json.loads(out.read_text())
    m = s["metrics"]
    for key in ("restitution", "contact_restitution", "impact_velocity", "apex_gap", "stokes"):
        assert key in m
    assert m["reached_wall"] and m["rebounded"] and m["tier"] == "ode"
    # the St = 27 case: rebound speed and apex near the measured 0.22 m/s and 1.97 mm
    assert 0.2 < m["restitution"] < 0.8 and 1e-3 < m["apex_gap"] < 4e-3
    assert len(s["series"]["gap"]) == len(s["series"]["t"]) > 100
    # the scalar series of the resolved run's observe, with the substep extrema
    assert {"t", "gap", "vz_min", "vz_max"} <= set(s["series"])
    assert all(lo <= hi for lo, hi in zip(s["series"]["vz_min"], s["series"]["vz_max"]))


@pytest.mark.stress  # about 2 minutes, nearly all compilation of the L-BFGS step
def test_fit_gondret_trajectory_on_the_ode_tier(tmp_path):
    out = tmp_path / "fit.json"
    path = str(data_file("gondret2002", GONDRET_CASES[27]["file"]))
    args = ["fit", "rebound", "--data", path, "--params", "eta,e_max", "--tier", "ode"]
    rc = main(args + ["--max-iter", "4", "--quiet", "--summary", str(out)])
    assert rc == 0
    s = json.loads(out.read_text())
    for key in ("fitted", "initial", "standard_error", "loss_initial", "loss_final"):
        assert key in s
    assert s["loss_final"] < s["loss_initial"]
    assert s["iterations"] <= 4 and s["wall_s"] > 0

"""Same case, two tiers: 3D vs axisymmetric at the same D/dx.

The Gondret St = 152 and St = 27 rebounds (4 D duct / cylinder of equal
area, the scenes' validated coupling) and a settling sphere at Re ~ 7 run in
3D and in (r, z) at D/dx = 16 (rebounds) and 12 (settling, a taller box),
the largest the 3D runs afford in CI (measured settling gap 0.6 % at 16). The
tiers solve the same equations on different grids, so they differ by the
discretisation error: for the St = 152 apex the gap shrinks with D/dx
(measured 7.8 % at 8, 3.8 % at 12, 1.4 % at 16), so 3 % is asserted where
the 3D grid makes it meaningful. Speed-ups: benchmarks/accuracy.py.
"""

import sys

import pytest

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))

RES = 16  # rebounds; the settling pair runs at 12 (a 3D box 12 D tall)


def _pair(res=RES, **case):
    from benchmarks.accuracy_cases import run_case

    return [run_case(dict(case, geometry=g, resolution=res)) for g in ("3d", "axisymmetric")]


def _rel(a, b, key):
    return abs(b["metrics"][key] / a["metrics"][key] - 1)


@pytest.mark.parametrize(
    "st", [pytest.param(152, marks=pytest.mark.stress), pytest.param(27, marks=pytest.mark.stress)]
)
def test_rebound_tiers_agree_within_3_percent(st):
    r3, ra = _pair(kind="rebound", st=st)
    assert r3["metrics"]["rebounded"] and ra["metrics"]["rebounded"]
    assert _rel(r3, ra, "restitution") < 0.03
    assert _rel(r3, ra, "apex_gap") < 0.03
    assert ra["wall_s"] < r3["wall_s"]


@pytest.mark.slow
def test_settling_tiers_agree_within_3_percent():
    from benchmarks.accuracy import TIER_SETTLING

    r3, ra = _pair(res=12, kind="settling", extra=TIER_SETTLING)
    assert 1.0 < ra["metrics"]["reynolds"] < 30.0
    assert _rel(r3, ra, "terminal_velocity") < 0.03

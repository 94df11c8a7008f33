"""Parametrisations: round trips, bounds, and the default table."""

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ibmdem_jax.fit.transforms import DEFAULT_TRANSFORMS, Box, Positive, resolve_transforms

FIVE = ("t_c", "e_max", "eta", "lub_cutoff", "lub_separation")


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-12, 1e12))
def test_positive_round_trip(x):
    # exp(log x) in float64: a few ulps
    assert float(Positive().forward(Positive().inverse(x))) == pytest.approx(x, rel=1e-13)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1e3, 1e3),
    st.floats(1e-3, 1e3),
    st.floats(1e-4, 1.0 - 1e-4),
)
def test_box_round_trip_inside(lo, width, frac):
    box = Box(lo, lo + width)
    x = lo + frac * width
    # logit then logistic: error ~ eps |x| + eps width / (frac (1 - frac)) <= 2e-10 width here
    assert float(box.forward(box.inverse(x))) == pytest.approx(x, abs=1e-9 * width)


@settings(max_examples=60, deadline=None)
@given(st.floats(-30.0, 30.0))
def test_box_and_positive_map_every_real_inside(u):
    e = float(DEFAULT_TRANSFORMS["e_max"].forward(u))
    assert 0.0 < e <= 1.0  # e_max in (0, 1]
    s = float(DEFAULT_TRANSFORMS["lub_separation"].forward(u))
    assert 0.0 <= s <= 1.0
    assert float(Positive().forward(u)) > 0.0


def test_box_bounds_move_inside():
    box = Box(0.0, 1.0)
    u_hi, u_lo = float(box.inverse(1.0)), float(box.inverse(0.0))
    assert np.isfinite(u_hi) and np.isfinite(u_lo)
    # moved eps = 1e-6 of the width inside
    assert float(box.forward(u_hi)) == pytest.approx(1.0 - 1e-6, rel=1e-9)
    assert float(box.forward(u_lo)) == pytest.approx(1e-6, rel=1e-6)


def test_out_of_domain_names_the_field():
    with pytest.raises(ValueError, match=r"e_max = 1.5 is out of range; allowed \[0, 1\]"):
        Box(0.0, 1.0).inverse(1.5, "e_max")
    with pytest.raises(ValueError, match=r"t_c = -1 is out of range; allowed \(0, inf\)"):
        Positive().inverse(-1.0, "t_c")
    with pytest.raises(ValueError, match="lo = 1 must be below hi = 0"):
        Box(1.0, 0.0)


def test_default_table_and_unknown_names():
    assert set(FIVE) | {"mu", "rho_p"} == set(DEFAULT_TRANSFORMS)
    tr = resolve_transforms(FIVE)
    assert [type(t).__name__ for t in tr] == ["Positive", "Box", "LogBox", "Positive", "Box"]
    with pytest.raises(ValueError, match="'bogus' has no parametrisation; allowed: t_c, e_max"):
        resolve_transforms(("eta", "bogus"))
    # a caller's table extends the default one
    assert resolve_transforms(("a",), {"a": Box(-1.0, 1.0)})[0] == Box(-1.0, 1.0)


def test_transforms_are_differentiable():
    import jax

    # d exp(u)/du = exp(u); d sigmoid/du = s (1 - s) times the width
    assert float(jax.grad(Positive().forward)(jnp.log(2.0))) == pytest.approx(2.0, rel=1e-14)
    g = float(jax.grad(Box(0.0, 2.0).forward)(0.0))
    assert g == pytest.approx(0.5, rel=1e-14)


@settings(deadline=None)
@given(st.floats(-5.9, -1.1), st.floats(-40.0, 40.0))
def test_log_box_round_trip_and_range(log10_x, u):
    from ibmdem_jax.fit.transforms import LogBox

    box = LogBox(1e-6, 0.1)
    x = 10.0**log10_x
    assert abs(float(box.forward(box.inverse(x))) / x - 1) < 1e-9
    y = float(box.forward(jnp.asarray(u)))
    assert 1e-6 * (1 - 1e-12) <= y <= 0.1 * (1 + 1e-12)  # to round-off at the bounds

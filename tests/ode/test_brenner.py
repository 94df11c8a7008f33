"""Brenner's (1961) wall factor against its tabulated values and limits."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.ode.brenner import D_SWITCH, brenner_kappa, brenner_regular

#: shared/data/README.md, 400-term evaluations (6 significant digits).
TABLE = {
    0.4: 3.73562,
    0.3: 4.61072,
    0.2: 6.34089,
    0.1: 11.4592,
    0.05: 21.5858,
    0.025: 41.7176,
    0.01: 101.896,
}


@pytest.mark.parametrize("d", sorted(TABLE))
def test_kappa_matches_table(d):
    # 1e-4 relative: the table is given to 6 digits (rounding <= 1.3e-5 at 3.73562);
    # the series (truncation < 1e-13) and the near-contact branch (d = 0.01, < 1e-6)
    # are far more accurate than that.
    assert abs(float(brenner_kappa(d)) / TABLE[d] - 1) < 1e-4


def test_switch_is_continuous_with_its_slope():
    # the near-contact branch is fitted to the series' value and slope at D_SWITCH
    eps = 1e-7 * D_SWITCH
    lo, hi = brenner_kappa(D_SWITCH - eps), brenner_kappa(D_SWITCH + eps)
    assert abs(float(hi - lo)) < 1e-9 * float(hi) + 2 * eps * 1.0 / D_SWITCH**2
    g = jax.grad(brenner_regular)
    s_lo, s_hi = float(g(D_SWITCH * (1 - 1e-9))), float(g(D_SWITCH * (1 + 1e-9)))
    # slope of the defect matched by finite differences (step 1e-6 d): ~1e-8 relative
    assert abs(s_lo / s_hi - 1) < 1e-5


def test_far_field_reflection():
    # method of reflections (Lorentz 1907): kappa = 1 + (9/8) a/h + O((a/h)^2), h the
    # centre-to-wall distance; the next term is (9/8 a/h)^2, so 2 (a/h)^2 bounds the rest
    for d in (30.0, 100.0, 1000.0):
        x = 1.0 / (1.0 + d)
        assert abs(float(brenner_kappa(d)) - (1.0 + 9.0 / 8.0 * x)) < 2.0 * x * x


def test_regular_part_is_finite_near_contact():
    # kappa - 1/d ~ -(1/5) ln d + 0.97128: finite, with finite gradients, at small gaps
    d = jnp.array([1e-8, 1e-5, 1e-3])
    r = brenner_regular(d)
    np.testing.assert_allclose(np.asarray(r), -0.2 * np.log(np.asarray(d)) + 0.97128, atol=1e-3)
    assert np.all(np.isfinite(np.asarray(jax.vmap(jax.grad(brenner_regular))(d))))

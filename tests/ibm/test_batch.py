"""Batched scene runs (``scenes.batch``): one vmapped rollout equals the single runs."""

import numpy as np
import pytest

from ibmdem_jax.scenes import registry
from ibmdem_jax.scenes.batch import simulate_batch


def _sets(mus):
    spec = registry.get("rebound")
    base = dict(
        geometry="axisymmetric",
        resolution=6,
        diameter=3e-3,
        rho_f=935.0,
        box=(12e-3, 12e-3, 21e-3),
        release_height=7.5e-3,
        release_velocity=0.585,
        approach_length=3e-3,
        t_end=0.03,
    )
    return spec, [spec.resolve(**dict(base, mu=mu)) for mu in mus]


def test_batched_members_match_single_runs():
    """Two viscosities in one vmapped rollout: the member that sets the common
    dt (the more viscous one, by the viscous cap) reproduces its own single run
    to round-off; vmap only batches, it changes no arithmetic."""
    spec, sets = _sets([0.02, 0.05])
    series, metrics, info = simulate_batch("rebound", sets, progress=False)
    single = spec.run(spec.build(sets[1]), sets[1], progress=False)
    assert abs(single.metrics["dt"] - info["dt"]) < 1e-15
    for k in ("contact_impact_velocity", "impact_velocity", "apex_gap", "restitution"):
        assert abs(metrics[1][k] - single.metrics[k]) <= 1e-9 * max(abs(single.metrics[k]), 1e-3)
    np.testing.assert_allclose(series[1]["gap"], single.series["gap"], rtol=0, atol=1e-12)
    # and the less viscous sphere rebounds more
    assert metrics[0]["restitution"] > metrics[1]["restitution"]


def test_batch_refuses_members_with_other_statics():
    spec, sets = _sets([0.02, 0.05])
    sets[1] = dict(sets[1], resolution=8)
    with pytest.raises(ValueError, match=r"param_sets\[1\]\['resolution'\]"):
        simulate_batch("rebound", sets, progress=False)

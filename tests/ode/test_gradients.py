"""Gradients through the adaptive, event-split solve against central differences.

A 3 mm steel sphere at St ~ 120 (mu = 0.02 Pa s) released 0.5 D above the wall
at 0.5 m/s, run to its first apex (``until='apex'``): a misfit of the gap
trajectory and the apex (the located w = 0 after lift-off, ``z_final``),
differentiated w.r.t. e_max, eta/R, t_c and mu.

Tolerances. Every kink of the vector field is a phase boundary (module doc of
``ode.model``), so the discrete solution is smooth in the parameters up to the
solver's error, ~rtol = 1e-11 relative, which jumps where the step sequence
changes. Central differences then carry truncation O(h^2) and noise
~rtol / (h |d ln f / d ln p|); the weakest sensitivity is the apex's to t_c
(d ln apex / d ln t_c = -6e-3). With h = 1e-3 p and Richardson's combination
of h and 2h (truncation O(h^4)) the noise is < 2e-6 and the measured
agreement 3e-10 .. 1.0e-5 (worst: t_c), inside the 1e-4 asserted.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import pytest

from ibmdem_jax.ode import OdeParams, ode_solve

D, U = 3e-3, 0.5
BASE = OdeParams(mu=0.02, diameter=D, lub_separation=0.5)
TS = jnp.linspace(0.0, 0.04, 41)
OPTS = dict(extrema=False, n_phases=10, until="apex", rtol=1e-11, atol=1e-15, max_steps=2048)
NAMES = ("e_max", "eta_over_r", "t_c", "mu")


def _measures(prm, ref):
    """(misfit [-], apex [m]): the gap's misfit to ``ref`` (T,) [m] and the apex."""
    sol = ode_solve(prm, 0.5 * D, -U, TS, **OPTS)
    ok = jnp.isfinite(sol.gap) & jnp.isfinite(ref)
    misfit = jnp.sum(jnp.where(ok, (sol.gap - jnp.where(ok, ref, 0.0)) ** 2, 0.0)) / D**2
    return jnp.stack([misfit, sol.z_final])


@eqx.filter_jit
def _pullback(prm, ref, cotangent):
    return jax.vjp(lambda q: _measures(q, ref), prm)[1](cotangent)[0]


@pytest.fixture(scope="module")
def setup():
    """The reference (the base run's gap, 1 % higher) and both rows of the Jacobian."""
    ref = 1.01 * ode_solve(BASE, 0.5 * D, -U, TS, **OPTS).gap
    rows = [_pullback(BASE, ref, jnp.eye(2)[i]) for i in range(2)]
    return ref, rows


@pytest.mark.parametrize("name", NAMES)
def test_gradient_matches_central_differences(setup, name):
    ref, rows = setup
    x = float(getattr(BASE, name))

    def f(v):  # eagerly around the compiled solve that gave ``ref``
        v = jnp.asarray(v, dtype=jnp.float64)
        return _measures(eqx.tree_at(lambda q: getattr(q, name), BASE, v), ref)

    h = 1e-3 * x
    d1 = (f(x + h) - f(x - h)) / (2 * h)
    d2 = (f(x + 2 * h) - f(x - 2 * h)) / (4 * h)
    fd = (4 * d1 - d2) / 3
    ad = jnp.stack([getattr(r, name) for r in rows])
    assert jnp.all(jnp.abs(ad / fd - 1) < 1e-4), (name, ad, fd)

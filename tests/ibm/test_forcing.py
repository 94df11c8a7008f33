"""Direct forcing and its integrals (ibm/forcing.py, eq. (3) of Izard et al. 2013)."""

import math

import jax.numpy as jnp
import numpy as np

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.ibm import (
    direct_forcing,
    hydro_force,
    local_fraction,
    rigid_velocity,
    smoothed_fraction,
    window_size,
)


def _setup(res=8, dim=3):
    n = 3 * res
    g = StaggeredGrid((n,) * dim, (3.0,) * dim, (("periodic", "periodic"),) * dim)
    return g, 1.0 / res, window_size(g, 0.5)


def test_paper_forcing_sets_rigid_velocity_inside_and_integrates_exactly():
    """With beta = alpha, u* = 0: the forced field is alpha u_p, so int f dV =
    V_p int alpha dV / dt (the sphere volume to < 1e-3) and int r x f dV for a
    pure rotation is I_alpha Omega / dt with I_alpha = int alpha (x^2 + y^2) dV
    = (8 pi / 3) int alpha(r) r^4 dr (continuum, by quadrature of the profile;
    it exceeds the sharp sphere's (8/15) pi R^5 by O((w/R)^2)). Tolerance
    1e-2: the grid sum is a midpoint rule (measured error ~3e-3)."""
    g, h, W = _setup()
    dt = 0.1
    pos = jnp.asarray([[1.5, 1.47, 1.52]])
    vel = jnp.asarray([[0.3, -0.2, 0.1]])
    zero = tuple(jnp.zeros(g.shape) for _ in range(3))
    u, i_f, i_t = direct_forcing(g, zero, dt, pos, vel, jnp.zeros((1, 3)), jnp.asarray([0.5]), W=W)
    vol = (4 / 3) * math.pi * 0.125
    np.testing.assert_allclose(np.asarray(i_f[0]) * dt / vol, np.asarray(vel[0]), rtol=2e-3)
    np.testing.assert_allclose(np.asarray(i_t[0]), 0.0, atol=1e-3 * vol * 0.3 / dt)
    # deep inside (alpha = 1) the velocity is exactly the rigid one
    c = tuple(
        int(round(float(pos[0, a]) / h - 1.0)) if a == 0 else int(float(pos[0, a]) / h)
        for a in range(3)
    )
    assert abs(float(u[0][c]) - 0.3) < 1e-12
    omega = jnp.asarray([[0.0, 0.0, 2.0]])
    u, i_f, i_t = direct_forcing(
        g, zero, dt, pos, jnp.zeros((1, 3)), omega, jnp.asarray([0.5]), W=W
    )
    r = np.linspace(0.0, 1.0, 200001)
    prof = np.asarray(smoothed_fraction(jnp.asarray(r**2), 0.5, 1.25 * h))
    i_ref = (8 * math.pi / 3) * np.trapezoid(prof * r**4, r) * 2.0 / dt
    assert 1.0 < i_ref / ((8 / 15) * math.pi * 0.5**5 * 2.0 / dt) < 1.1
    np.testing.assert_allclose(float(i_t[0, 2]), i_ref, rtol=1e-2)
    np.testing.assert_allclose(np.asarray(i_t[0, :2]), 0.0, atol=1e-3 * i_ref)  # grid asymmetry
    np.testing.assert_allclose(np.asarray(i_f[0]), 0.0, atol=1e-3 * vol * 2.0 * 0.5 / dt)


def test_window_forcing_equals_full_grid_reference():
    """The windowed, vmapped forcing equals a dense full-grid evaluation (2 particles)."""
    g, h, W = _setup(res=6)
    pos = jnp.asarray([[0.9, 1.1, 1.3], [2.2, 2.0, 0.2]])
    vel = jnp.asarray([[0.1, 0.0, -0.3], [0.0, 0.2, 0.1]])
    om = jnp.asarray([[0.0, 1.0, 0.5], [-1.0, 0.0, 0.0]])
    rad = jnp.asarray([0.5, 0.4])
    rng = np.random.default_rng(1)
    us = tuple(jnp.asarray(rng.normal(size=g.shape)) for _ in range(3))
    u, i_f, _ = direct_forcing(g, us, 0.05, pos, vel, om, rad, W=W)
    for a in range(3):
        ref = np.asarray(us[a]).copy()
        for p in range(2):
            idx, rel, alpha = local_fraction(g, a, pos[p], rad[p], W)
            up = rigid_velocity(a, rel, vel[p], om[p])
            full = np.zeros(g.shape)
            upf = np.zeros(g.shape)
            ix = np.ix_(*[np.asarray(i) for i in idx])
            np.add.at(full, ix, np.asarray(alpha))
            upf[ix] = np.broadcast_to(np.asarray(up), alpha.shape)
            ref += full * (upf - np.asarray(us[a]))
        np.testing.assert_allclose(np.asarray(u[a]), ref, atol=1e-12)


def test_hydro_force_factor():
    i_f = jnp.asarray([[1.0, 0.0, -2.0]])
    i_t = jnp.asarray([[0.0, 3.0, 0.0]])
    f, t = hydro_force(i_f, i_t, 1000.0, jnp.asarray([8000.0]))
    fac = -1000.0 * 8000.0 / 7000.0
    np.testing.assert_allclose(np.asarray(f), fac * np.asarray(i_f))
    np.testing.assert_allclose(np.asarray(t), fac * np.asarray(i_t))


def test_overlapping_indicators_are_not_forced_twice():
    """Two spheres whose solid regions overlap (here: the same sphere twice,
    the extreme case), both moving at V, u* = 0, paper weights beta = alpha:
    without the limit a node inside both is over-corrected to 2 V (a factor
    |1 - sum beta| = 1 on any error, > 1 with penalised weights near 1); with
    it a node with sum alpha >= 1 gets exactly V, the rigid velocity, and one
    with sum alpha < 1 the two weights added (2 alpha V). Particles apart are
    unaffected: two distant spheres force as each alone (to round-off)."""
    g, h, W = _setup()
    zero = tuple(jnp.zeros(g.shape) for _ in range(3))
    v = jnp.asarray([[0.3, -0.2, 0.1]] * 2)
    w, r = jnp.zeros((2, 3)), jnp.asarray([0.5, 0.5])
    pos = jnp.asarray([[1.5, 1.47, 1.52]] * 2)
    u, _, _ = direct_forcing(g, zero, 0.1, pos, v, w, r, W=W)
    u2, _, _ = direct_forcing(g, zero, 0.1, pos, v, w, r, W=W, limit_overlap=False)
    assert float(jnp.max(u[0])) <= 0.3 * (1 + 1e-12)
    assert abs(float(jnp.max(u2[0])) - 0.6) < 1e-9  # the unlimited double forcing
    one, _, _ = direct_forcing(g, zero, 0.1, pos[:1], v[:1], w[:1], r[:1], W=W)
    a1 = np.asarray(one[0]) / 0.3  # the single sphere's alpha on the x faces
    got = np.asarray(u[0])
    both = a1 >= 0.5  # sum alpha >= 1: the node is set to the rigid velocity
    np.testing.assert_allclose(got[both], 0.3, rtol=1e-12)
    np.testing.assert_allclose(got[~both], 2 * 0.3 * a1[~both], rtol=1e-12, atol=1e-15)
    apart = jnp.asarray([[0.8, 0.8, 0.8], [2.2, 2.2, 2.2]])
    ua, ia, _ = direct_forcing(g, zero, 0.1, apart, v, w, r, W=W)
    for k in range(2):
        uk, ik, _ = direct_forcing(g, zero, 0.1, apart[k : k + 1], v[:1], w[:1], r[:1], W=W)
        np.testing.assert_allclose(np.asarray(ia[k]), np.asarray(ik[0]), rtol=1e-12)
    sum_single = sum(
        np.asarray(direct_forcing(g, zero, 0.1, apart[k : k + 1], v[:1], w[:1], r[:1], W=W)[0][0])
        for k in range(2)
    )
    np.testing.assert_allclose(np.asarray(ua[0]), sum_single, atol=1e-15)

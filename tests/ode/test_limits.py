"""Analytic limits of the ODE tier: Stokes settling, Brenner's factor, the dry contact."""

import jax.numpy as jnp
import pytest

from ibmdem_jax.correlations import G
from ibmdem_jax.dem.contact import clipped_law
from ibmdem_jax.ode import OdeParams, brenner_kappa, ode_solve

# A millimetre sphere in a very viscous liquid: u_St = 5.45e-6 m/s, Re = 5.5e-8, so the
# Schiller-Naumann correction 0.15 Re^0.687 = 1.5e-6; relaxation time
# (rho_p + rho_f/2) D^2 / (18 mu) = 1.4e-6 s, so t = 1e-4 s is terminal (e^-70).
CREEP = dict(diameter=1e-3, rho_p=2000.0, rho_f=1000.0, mu=100.0, lub_separation=1.0)


def _stokes_velocity(prm):
    return (prm.rho_p - prm.rho_f) * G * prm.diameter**2 / (18.0 * prm.mu)


def _terminal(prm, gap):
    ts = jnp.array([5e-5, 1e-4])
    sol = ode_solve(prm, gap, 0.0, ts, rtol=1e-10, atol=1e-20)
    return float(sol.w[-1])


def test_terminal_velocity_is_stokes_far_from_the_wall():
    prm = OdeParams(**CREEP)
    # gap 1e6 a: wall factor 1 + (9/8) a/h = 1 + 1.1e-6; with SN (1.5e-6) the speed is
    # u_St (1 - 2.6e-6); it moves 5e-10 m in 1e-4 s
    w = _terminal(prm, 1e6 * prm.radius)
    assert abs(-w / float(_stokes_velocity(prm)) - 1) < 1e-5


@pytest.mark.parametrize("cut", [0.5, 2.0])
def test_quasi_steady_approach_follows_brenner_at_the_rough_gap(cut):
    # approaching (w < 0, film factor 1) at Re -> 0 the viscous factor is exactly
    # kappa(gap/a + eta/R), whatever the cut-off splits off as the film (at gap = a,
    # inside the film for cut = 2): u = u_St / kappa, to the SN correction (1.5e-6)
    # and the gap's change over the run (1e-6 relative)
    prm = OdeParams(**CREEP, lub_cutoff_ratio=cut)
    gap = prm.radius
    w = _terminal(prm, gap)
    expected = float(_stokes_velocity(prm) / brenner_kappa(1.0 + prm.eta_over_r))
    assert abs(-w / expected - 1) < 1e-5


@pytest.mark.parametrize("e_max", [0.97, 0.5])
def test_dry_contact_follows_the_clipped_law(e_max):
    # no fluid (mu, rho_f -> 0): the contact restitutes e_clip and lasts tc_clip
    # (dem.contact.clipped_law; m_eff = the sphere's mass). Impact at 10 m/s: gravity
    # changes the speed by g t_c = 1e-3 m/s over the contact, 1e-4 relative.
    prm = OdeParams(e_max=e_max, t_c=1e-4, mu=1e-12, rho_f=1e-6)
    sol = ode_solve(prm, 0.0, -10.0, jnp.array([3e-4]), n_phases=4, rtol=1e-10, atol=1e-14)
    free = (~sol.phase_overlap) & (sol.phase_t1 > sol.phase_t0)
    k = int(jnp.argmax(free))
    e_clip, tc_clip = clipped_law(e_max, 1e-4)
    assert abs(float(sol.phase_w0[k]) / 10.0 / float(e_clip) - 1) < 1e-3
    assert abs(float(sol.phase_t0[k]) / float(tc_clip) - 1) < 1e-3
    # and the law is the clipped one: e_clip exceeds e_max by 10 % at e_max = 0.5
    if e_max == 0.5:
        assert float(sol.phase_w0[k]) / 10.0 > 1.09 * e_max

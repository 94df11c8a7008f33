"""The moment of inertia a coupled sphere integrates: no rotational added mass.

A sphere accelerating in a fluid drags fluid with it (added mass C_M rho_f V),
but a sphere spinning about its centre does not: the potential flow around it
is at rest and the viscous torque is resolved by the fluid solver. The DEM
of :class:`~ibmdem_jax.coupling.models.MeasuredInternal` therefore integrates
the mass (rho_p + C_M rho_f) V and the moment of inertia (2/5) rho_p V R^2.

The physical check is an oblique impact on the bottom wall. The contact force
acts at the contact point, at -R n from the centre (the wall term's lever is
R), so over the contact it changes ``m R v_x`` and ``I omega_y`` by opposite
amounts: the angular momentum about the contact point,
``L_c = m R v_x + I omega_y``, is kept by the contact, as in the dry model.
With the added mass wrongly in ``I`` as well, the DEM keeps
``m R v_x + (2/5) m R^2 omega_y`` instead, and ``L_c`` computed with the true
``I`` changes over the impact by ``C_M rho_f / (rho_p + C_M rho_f)`` of the
tangential impulse's moment, 1/6 for glass in water. In the fluid run the
held hydrodynamic force and torque also act during the impact step; they
are bounded by measuring the same change over the free-flight steps before it.
"""

import math

import equinox as eqx
import jax
import numpy as np
import pytest

from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.scenes import registry

D, RHO_P, RHO_F, C_M = 6e-3, 2500.0, 1000.0, 0.5


def _sim(inertia="explicit", c_m=C_M, resolution=6):
    spec = registry.get("settling")
    h = D / resolution
    p = spec.resolve(
        diameter=D,
        rho_p=RHO_P,
        rho_f=RHO_F,
        mu=0.01,
        box=(4 * D, 4 * D, 3 * D),
        release_height=D / 2 + 1.5 * h,
        release_velocity=0.3,
        approach_length=0.0,
        resolution=resolution,
        t_end=0.05,
        mu_c=0.4,
        lubrication=False,
        inertia=inertia,
        added_mass=c_m,
        wall_added_mass=False,  # a constant carried mass (rho_p + C_M rho_f) V
    )
    return make_simulation(spec.build(p))


@pytest.mark.parametrize("inertia,c_m", [("explicit", 0.5), ("explicit", 0.0), ("implicit", 0.0)])
def test_dem_mass_carries_added_mass_and_inertia_does_not(inertia, c_m):
    sim = _sim(inertia, c_m)
    p = sim.state.dem.particles
    vol = math.pi / 6 * D**3
    rho_m = RHO_P - RHO_F if inertia == "implicit" else RHO_P + c_m * RHO_F
    rho_i = RHO_P - RHO_F if inertia == "implicit" else RHO_P
    np.testing.assert_allclose(float(p.mass[0]), rho_m * vol, rtol=1e-13)
    np.testing.assert_allclose(float(p.inertia[0]), 0.4 * rho_i * vol * (D / 2) ** 2, rtol=1e-13)


def _contact_moments(sim):
    """Per outer step, with the true masses: the change of
    ``L_c = m R v_x + I omega_y`` and of ``m R v_x`` left once the held
    hydrodynamic force and torque are taken out. The held force is the
    reported surface force plus the added-mass term ``C_M rho_f V dU/dt``
    (``coupling.models.MeasuredInternal``); the DEM integrates it exactly
    over the substeps, so what remains is the contact's share."""
    R = D / 2
    vol = math.pi / 6 * D**3
    m, inertia = (RHO_P + C_M * RHO_F) * vol, 0.4 * RHO_P * vol * R**2
    state = sim.state
    vel = state.dem.particles.vel.at[0, 0].set(0.3)  # oblique: v = (0.3, 0, -0.3) m/s
    state = eqx.tree_at(lambda s: (s.dem.particles.vel, s.prev_vel), state, (vel, vel))
    step = jax.jit(sim.step)
    d_l, d_p = [], []
    for _ in range(30):
        q0, prev = state.dem.particles, state.prev_vel
        state = step(state, sim.params)
        q1 = state.dem.particles
        acc = float(q0.vel[0, 0] - prev[0, 0]) / sim.dt
        f_x = float(state.force[0, 0]) + C_M * RHO_F * vol * acc
        t_y = float(state.torque[0, 1])
        dvx = float(q1.vel[0, 0] - q0.vel[0, 0])
        dw = float(q1.omega[0, 1] - q0.omega[0, 1])
        d_p.append(m * R * dvx - R * f_x * sim.dt)
        d_l.append(m * R * dvx + inertia * dw - (R * f_x + t_y) * sim.dt)
    return np.array(d_l), np.array(d_p)


def test_oblique_impact_in_fluid_keeps_angular_momentum_about_contact_point():
    """The contact's share of the change of L_c vanishes at every step, to
    round-off of the tangential impulse's moment (a rotational added mass
    would leave 1/6 of it)."""
    d_l, d_p = _contact_moments(_sim())
    impulse = np.abs(d_p).max()
    hit = int(np.argmax(np.abs(d_p)))
    assert 0 < hit < len(d_p) - 1  # free flight, impact, rebound
    assert impulse > 1e3 * np.abs(d_p[: hit - 1]).max()  # no contact share in free flight
    np.testing.assert_allclose(d_l, 0.0, atol=1e-9 * impulse)

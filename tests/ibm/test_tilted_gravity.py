"""Gravity along a periodic axis drives the fluid as a body force (coupling/step.py).

A box periodic along x and y with no-slip walls at z = 0 and z = 8 D; a
sphere (rho_p/rho = 4, Re ~ 1) released at rest at the centre.

- A: gravity ``(0, 0, -g cos th)``, balanced hydrostatically;
- B: gravity tilted by th = 22 deg, ``g (sin th, 0, -cos th)``: its x part
  cannot be balanced by a periodic pressure, so the fluid receives it as a
  body force and the particle the force derived in ``coupling.step``.

In B the fluid core accelerates uniformly at ``g sin th`` along x (the wall
boundary layers, ``sqrt(nu t) = 1.3 D`` at the end, stay 3 D from the
sphere). In the frame falling with it, the effective gravity is A's, so the
sphere must move as in A plus ``g sin th t`` along x: the equivalence
principle, and the statement that the tilted sphere moves like the vertical
one rotated into the falling frame. A wrong along-slope particle force (e.g.
the full weight ``rho_p V g_x`` without the internal fluid's share) would
give the sphere an extra along-slope speed of order ``(rho/rho_p) g sin th t``,
25 % of the plug speed here. Tolerances:

- along x, the sphere lags the plug by at most one step of its acceleration,
  ``g sin th dt`` (the held force is the previous step's), and the lag is
  first order: halving dt halves it (measured 0.91, 0.89, 0.87 a dt at
  dt = 375, 188, 94 us);
- along z, within 2 % of the settling speed: the grid is not Galilean
  invariant (the sphere crosses cells along x in B, not in A; measured 1.2 %,
  independent of dt).
"""

import math

import numpy as np
import pytest

from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.coupling.models import MeasuredInternal
from ibmdem_jax.coupling.rollout import run_simulation
from ibmdem_jax.scene import (
    Contact,
    Domain,
    Effects,
    Fluid,
    Gravity,
    Numerics,
    Particles,
    Scene,
    TimeControl,
    Wall,
)

D, RES, TH = 2e-3, 8, math.radians(22.0)


def _scene(g, body_force, u_ref=0.2):
    h = D / RES
    cells = (4 * RES, 4 * RES, 8 * RES)
    lengths = tuple(n * h for n in cells)
    fx = {"fluid", "advection", "ibm", "gravity", "wall_contact"}
    if body_force:
        fx.add("body_force")
    ez = np.array([0.0, 0.0, 1.0])
    return Scene(
        name="tilted",
        effects=Effects(frozenset(fx)),
        time=TimeControl(t_end=0.03, cfl=0.3, u_ref=u_ref),
        domain=Domain(lengths, cells, (("periodic",) * 2, ("periodic",) * 2, ("no-slip",) * 2)),
        fluid=Fluid(rho=1000.0, mu=0.1),
        particles=Particles(
            position=np.array([[lengths[0] / 2, lengths[1] / 2, lengths[2] / 2]]),
            velocity=np.zeros((1, 3)),
            omega=np.zeros((1, 3)),
            radius=np.array([D / 2]),
            density=np.array([4000.0]),
            fixed=(False,),
        ),
        walls=(Wall(np.zeros(3), ez), Wall(lengths[2] * ez, -ez)),
        gravity=Gravity(np.asarray(g)),
        contact=Contact(),
        numerics=Numerics(inertia=MeasuredInternal(added_mass=0.5)),
    )


def _run(g, body_force, u_ref=0.2):
    sim = make_simulation(_scene(g, body_force, u_ref))
    _, ser = run_simulation(
        sim, lambda s: {"t": s.fluid.t, "v": s.particles.vel[0]}, progress=False
    )
    return np.asarray(ser["t"]), np.asarray(ser["v"]), sim.dt


@pytest.mark.slow
def test_tilted_sphere_moves_like_the_vertical_one_in_the_falling_frame():
    g = 9.81
    a = g * math.sin(TH)
    t, va, dt = _run([0.0, 0.0, -g * math.cos(TH)], False)
    tb, vb, _ = _run([a, 0.0, -g * math.cos(TH)], True)
    assert np.array_equal(t, tb)
    v_settle = np.max(np.abs(va[:, 2]))
    assert v_settle > 0.02  # it did settle (Stokes estimate 0.06 m/s)
    lag = np.max(np.abs(vb[:, 0] - a * t))
    assert lag <= a * dt
    assert np.max(np.abs(vb[:, 2] - va[:, 2])) < 0.02 * v_settle
    assert np.max(np.abs(vb[:, 1])) < 1e-9 * v_settle
    t2, vb2, dt2 = _run([a, 0.0, -g * math.cos(TH)], True, u_ref=0.4)
    assert abs(dt2 / dt - 0.5) < 1e-12
    lag2 = np.max(np.abs(vb2[:, 0] - a * t2))
    assert 0.4 < lag2 / lag < 0.6  # first order in dt

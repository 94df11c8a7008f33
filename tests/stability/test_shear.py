"""Simple shear between sliding walls (``fluid.boundaries.sliding_wall_term``).

- The discrete Couette profile is an exact steady state of the fluid step
  with the sliding-wall source (fluid only, float64: unchanged to round-off).
- A neutrally buoyant, torque-free sphere at the centre of simple shear
  rotates at half the shear rate in the Stokes limit (Faxen's second law,
  ``T = 8 pi mu a^3 (omega / 2 - Omega) = 0``), with ``Re = gamma a^2 / nu =
  1e-3``. Confinement corrections are small here: walls at 6 a from the
  centre, periodic images 12 a apart.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.coupling.models import MeasuredInternal
from ibmdem_jax.coupling.rollout import run_simulation
from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.fluid.boundaries import sliding_wall_term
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
)

D, MU, RHO, GAMMA = 2e-3, 1.0, 1000.0, 1.0


def _shear_run(effects, resolution, size, t_end, particles=None):
    """Run simple shear ``u_x = gamma (z - L/2)`` in a cube of side ``size`` D
    (periodic x, y; no-slip walls sliding at -+gamma L/2 in z)."""
    h = D / resolution
    n = int(round(size * D / h))
    L = n * h
    bc = (("periodic", "periodic"), ("periodic", "periodic"), ("no-slip", "no-slip"))
    domain = Domain((L, L, L), (n, n, n), bc, "cartesian")
    scene = Scene(
        name="shear",
        effects=Effects(frozenset(effects)),
        time=TimeControl(t_end=t_end, u_ref=GAMMA * L / 2, diffusion_number=1.0),
        domain=domain,
        fluid=Fluid(rho=RHO, mu=MU),
        particles=particles,
        walls=(),
        gravity=Gravity(np.zeros(3)) if particles is not None else None,
        contact=Contact() if particles is not None else None,
        numerics=Numerics(
            dtype="float64",
            inertia=MeasuredInternal(added_mass=0.5) if particles is not None else None,
        ),
    )
    grid = StaggeredGrid.from_domain(domain, "cartesian")
    term = sliding_wall_term(grid, 2, 0, -GAMMA * L / 2, GAMMA * L / 2)
    sim = make_simulation(scene, extra_terms=(term,))
    z = sim.grid.mesh(0, jnp.float64)[2]
    u0 = GAMMA * (z - L / 2)
    fluid = sim.state if particles is None else sim.state.fluid
    fluid = eqx.tree_at(lambda f: f.u, fluid, (u0,) + tuple(fluid.u[1:]))
    state = fluid if particles is None else eqx.tree_at(lambda s: s.fluid, sim.state, fluid)
    sim = eqx.tree_at(lambda s: s.state, sim, state)
    return sim, u0, L


def test_couette_profile_is_a_discrete_steady_state():
    sim, u0, L = _shear_run({"fluid", "advection"}, 8, 2, 2e-3)
    state, _ = run_simulation(sim, lambda s: {"t": s.t}, progress=False)
    err = float(jnp.max(jnp.abs(state.u[0] - u0)))
    assert sim.n_steps >= 20
    assert err < 1e-10 * GAMMA * L  # measured ~1e-15 (round-off)
    assert float(jnp.max(jnp.abs(state.u[2]))) < 1e-10 * GAMMA * L


def test_sliding_wall_term_refuses_bad_axes():
    grid = StaggeredGrid.from_domain(
        Domain((1.0, 1.0), (8, 8), (("periodic", "periodic"), ("no-slip", "no-slip")), "cartesian"),
        "cartesian",
    )
    with pytest.raises(ValueError, match="axis = 0"):
        sliding_wall_term(grid, 0, 1, 0.0, 1.0)
    with pytest.raises(ValueError, match="component = 1"):
        sliding_wall_term(grid, 1, 1, 0.0, 1.0)


@pytest.mark.slow
def test_neutrally_buoyant_sphere_rotates_at_half_the_shear_rate():
    """D/dx 8, cube of 6 D, 0.006 s = 6 a^2/nu (96 steps). Measured
    Omega_y / (gamma / 2) = 0.9992 at 3 a^2/nu and 0.998 at 20 a^2/nu; the
    acceptance is 3 %. By symmetry the sphere neither translates nor spins
    about the other axes."""
    L0 = 6 * D
    p = Particles(
        position=np.full((1, 3), L0 / 2),
        velocity=np.zeros((1, 3)),
        omega=np.zeros((1, 3)),
        radius=np.array([D / 2]),
        density=np.array([RHO]),
        fixed=(False,),
    )
    sim, _, _ = _shear_run({"fluid", "advection", "ibm", "rotation"}, 8, 6, 6e-3, p)
    obs = lambda s: {"omega": s.particles.omega[0], "vel": s.particles.vel[0]}  # noqa: E731
    _, ser = run_simulation(sim, obs, progress=False)
    om = np.asarray(ser["omega"]) / (GAMMA / 2)
    assert np.all(np.isfinite(om))
    assert abs(om[-1, 1] - 1) < 0.03
    assert abs(om[-1, 1] / om[len(om) // 2, 1] - 1) < 5e-3  # steady
    assert np.max(np.abs(om[:, [0, 2]])) < 1e-9
    assert np.max(np.abs(np.asarray(ser["vel"]))) < 1e-9 * GAMMA * D

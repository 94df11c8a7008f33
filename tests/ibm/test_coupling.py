"""Coupled IBM/DEM step: statics, input checks, differentiability."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.core.driver import rollout
from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.dem.contact import normal_coeffs
from ibmdem_jax.scenes import registry


def _sim(scene_name="settling", **kw):
    spec = registry.get(scene_name)
    p = spec.resolve(**kw)
    return p, make_simulation(spec.build(p))


@pytest.mark.parametrize("inertia,c_m", [("implicit", 0.0), ("explicit", 0.5)])
def test_resting_sphere_feels_buoyant_weight_and_stays_put(inertia, c_m):
    """A heavy sphere (rho_p/rho_f = 8) resting on the bottom wall in still fluid:
    with the fluid solved for the dynamic pressure, f = 0 and the wall carries
    exactly the buoyant weight (rho_p - rho_f) V g (coupling/step.py), with
    either inertia model (explicit: the default, with the wall's added mass).
    Over 1000 outer steps (with 2 x 10^5 DEM substeps) the drift is < 1e-3 D
    (acceptance) and there is no jitter (|v| < 1e-6 of the Stokes velocity)."""
    D = 2e-3
    kw = dict(
        diameter=D,
        rho_p=8000.0,
        rho_f=1000.0,
        mu=0.1,
        box=(6e-3, 6e-3, 6e-3),
        resolution=8,
        t_end=1.0,
        inertia=inertia,
        added_mass=c_m,
        wall_added_mass=inertia == "explicit",
    )
    # start at the static overlap: buoyant weight / k_n, k_n = khat m_DEM, where the
    # DEM carries rho_p - rho_f (implicit) or (rho_p + C rho_f) V, C = C_M plus the
    # walls' increments at the start position (explicit; read off the built state)
    khat, _ = normal_coeffs(jnp.asarray(0.97), jnp.asarray(1e-4))
    _, probe = _sim(release_height=D / 2, **kw)
    m_dem = float(probe.state.dem.particles.mass[0])
    z0 = D / 2 - 9.81 * 7000.0 * (math.pi / 6 * D**3) / m_dem / float(khat)
    p, sim = _sim(release_height=z0, **kw)
    params, state, free_step = sim.params, sim.state, sim.step
    z0 = float(state.particles.pos[0, -1])

    def obs(s):
        return {
            "z": s.particles.pos[0, -1],
            "v": jnp.max(jnp.abs(s.particles.vel[0])),
            "u": jnp.max(jnp.stack([jnp.max(jnp.abs(c)) for c in s.fluid.u])),
        }

    state, ser = rollout(lambda s: free_step(s, params), state, 1000, observe=obs, progress=False)
    w_b = (8000.0 - 1000.0) * math.pi / 6 * D**3 * 9.81
    u_stokes = 7000.0 * 9.81 * D * D / (18 * 0.1)
    assert np.max(np.abs(ser["z"] - z0)) < 1e-3 * D
    assert np.max(ser["v"][500:]) < 1e-6 * u_stokes
    assert np.max(ser["u"][500:]) < 1e-6 * u_stokes
    # contact (spring) force = buoyant weight (round-off level)
    assert abs(float(state.dem.force[0, -1]) / w_b - 1) < 1e-6
    assert abs(float(state.force[0, -1])) < 1e-6 * w_b  # no hydrodynamic force


@pytest.mark.parametrize(
    "kw,limit,accepting",
    [
        # eq. (3): |G| = rho/(rho_p - rho) < 1
        (
            dict(rho_p=1500.0, inertia="implicit", added_mass=0.0, wall_added_mass=False),
            "2",
            "added_mass=0.5 virtual_inertia=0",
        ),
        (
            dict(rho_p=2000.0, inertia="implicit", added_mass=0.0, wall_added_mass=False),
            "2",
            "added_mass=0.5 virtual_inertia=0",
        ),
        # measured internal fluid, 3D at D/dx 8: the lagged spin c_r = 7/8
        (dict(rho_p=800.0), "0.875", "added_mass=0.5 virtual_inertia=1"),
        # no added mass, axisymmetric D/dx 10: the lagged added mass c_t = 5/10
        (
            dict(rho_p=400.0, added_mass=0.0, geometry="axisymmetric", resolution=10),
            "0.5",
            "added_mass=0.5 virtual_inertia=0",
        ),
        # below every model's floor
        (dict(rho_p=10.0, added_mass=1.0, virtual_inertia=1.0), "0.02", "no inertia model"),
    ],
)
def test_density_ratio_below_stable_range_is_refused(kw, limit, accepting):
    spec = registry.get("settling")
    p = spec.resolve(rho_f=1000.0, **kw)
    with pytest.raises(
        ValueError, match=rf"rho_p/rho_f = .*allowed rho_p/rho_f > {limit} .*{accepting}"
    ):
        spec.build(p)


@pytest.mark.parametrize(
    "kw",
    [
        dict(rho_p=1000.0),  # neutrally buoyant, 3D D/dx 8 (limit 0.875)
        dict(rho_p=500.0, virtual_inertia=1.0),
        dict(rho_p=300.0, geometry="axisymmetric"),
        dict(rho_p=1e6),  # rho_p/rho_f = 1000
    ],
)
def test_density_ratio_inside_the_stable_range_builds(kw):
    spec = registry.get("settling")
    p = spec.resolve(rho_f=1000.0, **kw)
    assert spec.build(p).particles.density[0] == kw["rho_p"]


def test_too_coarse_resolution_is_refused():
    spec = registry.get("settling")
    with pytest.raises(ValueError, match="resolution"):
        spec.resolve(resolution=3)

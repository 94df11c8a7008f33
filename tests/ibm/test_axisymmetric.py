"""IBM/DEM on the axisymmetric (r, z) tier: volumes, drag, scene rules."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.coupling import CoupledParams, make_coupled_step
from ibmdem_jax.coupling.models import PrescribedMotion
from ibmdem_jax.dem import DEMParams, make_particles
from ibmdem_jax.fluid import FluidParams, StaggeredGrid
from ibmdem_jax.ibm.volume import volume_field, window_size
from ibmdem_jax.scene import Domain, Effects, Particles, Scene, TimeControl
from ibmdem_jax.scenes import registry


def _cylinder(res, r_out_over_d, length_over_d, D=2e-3):
    h = D / res
    nr, nz = int(round(r_out_over_d * D / h)), int(round(length_over_d * D / h))
    bc = (("axis", "no-slip"), ("no-slip", "no-slip"))
    return StaggeredGrid((nr, nz), (nr * h, nz * h), bc, "axisymmetric")


@pytest.mark.parametrize("res", [6, 8, 12, 20])
@pytest.mark.parametrize("phase", [0.0, 0.25, 0.5])
def test_ring_volumes_sum_to_the_sphere_volume(res, phase):
    """sum alpha 2 pi r dr dz = 4/3 pi R^3: R' absorbs the midpoint rule's axis
    term h^2/24 d(alpha r)/dr|_0 (ibm/volume.py; without it the error is
    +h^2/(8 R^2) ~ 0.6 % at D/h = 8). Bound: 2.5e-3 at D/h = 6 and 1.5e-3 at
    D/h >= 8 (measured <= 2.3e-3 and 1.4e-3), within the 1 % acceptance."""
    D = 2e-3
    grid = _cylinder(res, 2, 4, D)
    h = grid.spacing[0]
    W = window_size(grid, D / 2)
    a = volume_field(grid, None, jnp.array([[0.0, 2 * D + phase * h]]), jnp.array([D / 2]), W)
    r = (jnp.arange(grid.shape[0]) + 0.5) * h
    vol = float(jnp.sum(a * 2 * jnp.pi * r[:, None] * h * grid.spacing[1]))
    tol = 2.5e-3 if res < 8 else 1.5e-3
    assert abs(vol / (math.pi / 6 * D**3) - 1) < tol


def haberman_sayre(lam):
    """Drag factor of a sphere (diameter d) on the axis of a cylinder (diameter
    D_c), lam = d/D_c, Stokes flow (Haberman & Sayre 1958; Happel & Brenner,
    Low Reynolds Number Hydrodynamics, eq. 7-4.39)."""
    num = 1 - 0.75857 * lam**5
    den = 1 - 2.1050 * lam + 2.0865 * lam**3 - 1.7068 * lam**5 + 0.72603 * lam**6
    return num / den


@pytest.mark.parametrize("res,tol", [(8, 0.025), (12, 0.01)])
def test_sphere_on_axis_of_cylinder_matches_haberman_sayre(res, tol):
    """A sphere translated at constant speed along the axis of a closed no-slip
    cylinder (d/D_c = 1/4, end walls 6 d away), Re = 2e-3: the steady drag is
    K 6 pi mu a U with Haberman-Sayre's K = 1.979. Measured: -1.8 % at
    D/h = 8, -0.15 % at D/h = 12 (nu dt / h^2 = 1, the scenes' cap). The
    tolerance is the 3D periodic-array error at the same D/h (0.2-0.5 %)
    plus the first-order convergence of the diffuse interface seen here."""
    D, mu, rho, U = 2e-3, 1.0, 1000.0, 1e-3
    grid = _cylinder(res, 2, 12, D)
    h = grid.spacing[0]
    t_end = 0.05  # 3 viscous times R_c^2 / nu
    n = int(round(t_end * mu / rho / h**2))  # nu dt / h^2 = 1
    init, step = make_coupled_step(grid, t_end / n, radius_max=D / 2, motion=PrescribedMotion())
    parts = make_particles(
        np.array([[0.0, 6 * D]]), np.array([D / 2]), np.array([4000.0]), vel=np.array([[0.0, -U]])
    )
    params = CoupledParams(
        FluidParams(jnp.asarray(rho), jnp.asarray(mu), jnp.zeros(2)),
        DEMParams(e_max=0.9, t_c=1e-4, mu_c=0.0, mu=mu, eta_over_r=4e-4, lub_cutoff_ratio=0.5),
        jnp.array([4000.0]),
        jnp.array([0.0, -9.81]),
    )
    s = init(tuple(jnp.zeros(grid.shape) for _ in range(2)), parts, params)
    s = jax.jit(lambda s: jax.lax.fori_loop(0, n, lambda i, s: step(s, params), s))(s)
    k = float(s.drag[0, 1]) / (6 * math.pi * mu * D / 2 * U)
    assert float(s.drag[0, 0]) == 0.0  # the rings' radial forces cancel
    assert abs(k / haberman_sayre(0.25) - 1) < tol


def _axi_scene(**kw):
    spec = registry.get("settling")
    base = dict(geometry="axisymmetric", lateral="wall")
    base.update(kw)
    return spec.build(spec.resolve(**base))


def test_settling_scene_builds_an_axisymmetric_cylinder_of_equal_area():
    sc = _axi_scene(box=(8e-3, 8e-3, 16e-3), resolution=8)
    assert sc.domain.axisymmetric and sc.domain.bc[0] == ("axis", "no-slip")
    r_out = sc.domain.lengths[0]
    assert abs(r_out - math.sqrt(64e-6 / math.pi)) <= 0.5 * sc.domain.spacing[0]
    assert np.all(np.asarray(sc.particles.position)[:, 0] == 0.0)
    assert "friction" not in sc.effects and "rotation" not in sc.effects


def test_axisymmetric_refuses_lateral_periodicity():
    with pytest.raises(ValueError, match="lateral = 'periodic' is not axisymmetric"):
        _axi_scene(lateral="periodic")


def _parts(pos, vel=None, n=1):
    pos = np.asarray(pos, float).reshape(n, 2)
    vel = np.zeros((n, 2)) if vel is None else np.asarray(vel, float).reshape(n, 2)
    return Particles(pos, vel, np.zeros((n, 3)), np.full(n, 1e-3), np.full(n, 7800.0), (False,) * n)


@pytest.mark.parametrize(
    "particles,gravity,match",
    [
        (_parts([[0.0, 5e-3], [0.0, 9e-3]], n=2), (0.0, -9.81), "exactly 1 sphere"),
        (_parts([[1e-4, 5e-3]]), (0.0, -9.81), r"position\[0, 0\]"),
        (_parts([[0.0, 5e-3]], [[0.1, 0.0]]), (0.0, -9.81), r"velocity\[0, 0\]"),
        (_parts([[0.0, 5e-3]]), (1.0, -9.81), "gravity must point along the axis"),
    ],
)
def test_scene_refuses_what_is_not_axisymmetric(particles, gravity, match):
    from ibmdem_jax.scene import Fluid, Gravity

    dom = Domain(
        (4e-3, 16e-3), (16, 64), (("axis", "no-slip"), ("no-slip", "no-slip")), "axisymmetric"
    )
    with pytest.raises(ValueError, match=match):
        Scene(
            name="x",
            effects=Effects(frozenset({"fluid", "ibm", "gravity"})),
            time=TimeControl(t_end=0.1),
            domain=dom,
            fluid=Fluid(rho=1000.0, mu=0.1),
            particles=particles,
            gravity=Gravity(np.asarray(gravity)),
        )


def test_domain_refuses_a_periodic_or_missing_axis():
    with pytest.raises(ValueError, match="domain.bc"):
        Domain((4e-3, 16e-3), (16, 64), (("no-slip", "no-slip"),) * 2, "axisymmetric")
    with pytest.raises(ValueError, match="domain.geometry"):
        Domain((4e-3, 16e-3), (16, 64), (("no-slip", "no-slip"),) * 2, "spherical")

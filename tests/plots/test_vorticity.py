"""The vorticity slice against fields whose vorticity is known analytically.

Snapshots are namespaces with the attributes of ``io.snapshots.Snapshot``
(cell-centred velocity (*cells, d) in simulation index order, spacing,
origin, geometry, particles). Central differences are second order, so the
error must fall ~4x per halving of h (at least 3.3x allowed: the
one-sided second-order edges carry a larger constant) and stay below 1 % of
max |omega| at 64 cells across the field's half-wavelength scale.
"""

import types

import numpy as np
import pytest

from ibmdem_jax.plots import mirrored, plot_run, vorticity_slice
from ibmdem_jax.plots.vorticity import closest_snapshot

PNG = b"\x89PNG\r\n\x1a\n"


def snapshot(u, h, origin, geometry, particles=None, t=0.0, fields=None):
    return types.SimpleNamespace(
        t=t,
        step=3,
        spacing=tuple(h),
        origin=tuple(origin),
        geometry=geometry,
        fields={"velocity": u, **(fields or {})},
        particles=particles or {},
    )


def axisymmetric_case(n, L=0.01):
    """u_r = sin(a r) cos(b z), u_z = cos(a r) sin(b z): omega_theta =
    du_r/dz - du_z/dr = (a - b) sin(a r) sin(b z); u_r = 0 on the axis."""
    h = L / n
    r = (np.arange(n) + 0.5) * h
    z = (np.arange(2 * n) + 0.5) * h
    R, Z = np.meshgrid(r, z, indexing="ij")
    a, b = 1.3 * np.pi / L, 2 * np.pi / L
    u = np.stack([np.sin(a * R) * np.cos(b * Z), np.cos(a * R) * np.sin(b * Z)], -1)
    return snapshot(u, (h, h), (0.0, 0.0), "axisymmetric"), (a - b) * np.sin(a * R) * np.sin(b * Z)


def test_axisymmetric_vorticity_converges_at_second_order_to_the_analytic_field():
    errors = []
    for n in (16, 32, 64):
        snap, exact = axisymmetric_case(n)
        sl = vorticity_slice(snap)
        assert sl.omega.shape == exact.shape
        np.testing.assert_allclose(sl.x, (np.arange(n) + 0.5) * 0.01 / n)
        errors.append(np.abs(sl.omega - exact).max() / np.abs(exact).max())
    assert errors[0] / errors[1] > 3.3 and errors[1] / errors[2] > 3.3, errors
    assert errors[-1] < 0.01


def test_mirror_reflects_r_and_flips_the_sign_of_omega_theta():
    snap, _ = axisymmetric_case(16)
    sl = vorticity_slice(snap)
    m = mirrored(sl)
    np.testing.assert_allclose(m.x, np.concatenate([-sl.x[::-1], sl.x]))
    np.testing.assert_array_equal(m.omega[:16], -sl.omega[::-1])
    np.testing.assert_array_equal(m.omega[16:], sl.omega)


def test_3d_slice_is_the_plane_through_the_sphere_centre():
    """u = (cos x sin z, 0, -sin x cos z) (1 + y/L): omega_y = du_x/dz -
    du_z/dx = 2 cos x cos z (1 + y/L) on each plane y; the slice must be the
    plane of the sphere's centre."""
    n, L = 32, 2 * np.pi
    h = L / n
    c = (np.arange(n) + 0.5) * h
    X, Y, Z = np.meshgrid(c, c[:8], c, indexing="ij")
    f = 1 + Y / L
    u = np.stack([np.cos(X) * np.sin(Z) * f, 0 * X, -np.sin(X) * np.cos(Z) * f], -1)
    j = 5
    parts = {"position": np.array([[3.0, c[j] + 0.2 * h, 2.0]]), "radius": np.array([0.5])}
    sl = vorticity_slice(snapshot(u, (h, h, h), (0.0, 0.0, 0.0), "cartesian", parts))
    exact = 2 * np.cos(X[:, j]) * np.cos(Z[:, j]) * f[:, j]
    assert sl.omega.shape == (n, n)
    assert np.abs(sl.omega - exact).max() < 0.02 * np.abs(exact).max()
    assert sl.centre == (3.0, 2.0) and sl.radius == 0.5


def test_2d_solid_body_rotation_has_vorticity_twice_the_rotation_rate():
    """u = -W (y - y0), v = W (x - x0): omega = dv/dx - du/dy = 2 W exactly
    (a linear field: central differences are exact, to rounding)."""
    W, h = 3.0, 0.1
    c = np.arange(20) * h + 0.5 * h - 1.0
    X, Y = np.meshgrid(c, c + 1.0, indexing="ij")
    u = np.stack([-W * (Y - 1.2), W * (X + 0.3)], -1)
    sl = vorticity_slice(snapshot(u, (h, h), (-1.0, 0.0), "cartesian"))
    np.testing.assert_allclose(sl.omega, 2 * W, rtol=1e-12)
    np.testing.assert_allclose(sl.z, c + 1.0)


def test_bad_velocity_shape_is_refused_naming_the_field():
    u = np.zeros((4, 4, 3))
    with pytest.raises(ValueError, match=r"fields\['velocity'\] has shape"):
        vorticity_slice(snapshot(u, (1, 1), (0, 0), "cartesian"))


def test_vorticity_figure_from_the_snapshot_closest_to_contact(tmp_path):
    """Three snapshots of a vortex ring-like field around a sphere at rest on
    the axis: the one nearest t_contact is drawn; the PNG is valid."""
    D, n = 6e-3, 48
    h = 4 * D / n
    r = (np.arange(n) + 0.5) * h
    z = (np.arange(2 * n) + 0.5) * h
    R, Z = np.meshgrid(r, z, indexing="ij")
    zc = 1.5 * D
    psi = np.exp(-((R - 0.7 * D) ** 2 + (Z - zc) ** 2) / (0.3 * D) ** 2)
    u = np.stack([np.gradient(psi, h, axis=1), -np.gradient(psi, h, axis=0)], -1)
    solid = ((R**2 + (Z - zc) ** 2) < (D / 2) ** 2).astype(float)
    parts = {
        "position": np.array([[0.0, zc]]),
        "velocity": np.zeros((1, 2)),
        "radius": np.array([D / 2]),
    }
    snaps = [
        snapshot(u * k, (h, h), (0.0, 0.0), "axisymmetric", parts, t, {"solid_fraction": solid})
        for k, t in ((1, 0.01), (2, 0.02), (3, 0.03))
    ]
    assert closest_snapshot(snaps, 0.021).t == 0.02
    run = types.SimpleNamespace(
        scene="rebound",
        params={"diameter": D, "rho_p": 7800.0, "rho_f": 965.0, "mu": 0.1},
        metrics={"t_contact": 0.021},
        series={},
        snapshots=snaps,
    )
    (path,) = plot_run(run, tmp_path)
    assert path.name == "rebound_vorticity.png"
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > 10_000

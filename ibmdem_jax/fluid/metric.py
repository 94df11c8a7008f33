"""Axisymmetric (r, z) metric: the one place where ``1/r`` and ``-u_r/r^2`` live.

Axis 0 is the radius ``r`` in ``[0, R]`` (the axis at face 0), axis 1 is
``z``. Cell ``i`` has centre ``r_c = (i + 1/2) dr`` and upper face
``r_f = (i + 1) dr``; the finite-volume weights are the face areas
(``2 pi r_f dz`` for r-faces, ``2 pi r_c dr`` for z-faces) and the cell
volumes ``2 pi r_c dr dz``. Without swirl the equations are

    div u   = (1/r) d(r u_r)/dr + du_z/dz
    lap u_z = (1/r) d/dr(r du_z/dr) + d2u_z/dz2
    lap u_r = d/dr((1/r) d(r u_r)/dr) + d2u_r/dz2   (= (1/r)d/dr(r du_r/dr) - u_r/r^2 + ...)
    adv u_r = (1/r) d(r u_r u_r)/dr + d(u_z u_r)/dz
    adv u_z = (1/r) d(r u_r u_z)/dr + d(u_z u_z)/dz

discretised in conservative form so that the projection is exact and the
radial operators are symmetric in the volume-weighted inner product. The
factor ``r_f = 0`` on the axis face removes every flux through the axis, so
no special axis treatment is needed beyond ``u_r = 0`` there.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .boundaries import lower_face, neighbour


def radii(grid, dtype=jnp.float32):
    """``(r_c, r_f)``, each of shape ``(n_r, 1)`` [m]."""
    dr = grid.spacing[0]
    i = jnp.arange(grid.shape[0], dtype=dtype)[:, None]
    return (i + 0.5) * dr, (i + 1.0) * dr


def cell_volumes(grid, dtype=jnp.float32):
    """``2 pi r_c dr dz`` at cell centres, shape ``(n_r, 1)`` [m^3]."""
    r_c, _ = radii(grid, dtype)
    return 2 * np.pi * r_c * grid.spacing[0] * grid.spacing[1]


def _mask(x, grid, a):
    return x * grid.boundary_mask(a, x.dtype) if not grid.periodic(a) else x


def _div_r(ur, grid, r_c, r_f):
    flux = r_f * ur
    return (flux - lower_face(flux, grid, 0)) / (r_c * grid.spacing[0])


def divergence(u, grid):
    ur, uz = u
    r_c, r_f = radii(grid, ur.dtype)
    return _div_r(ur, grid, r_c, r_f) + (uz - lower_face(uz, grid, 1)) / grid.spacing[1]


def laplacian_component(ua, grid, a: int):
    dr, dz = grid.spacing
    r_c, r_f = radii(grid, ua.dtype)
    z_part = (neighbour(ua, grid, 1, a, 1) - 2 * ua + neighbour(ua, grid, 1, a, -1)) / dz**2
    if a == 1:  # u_z, cell-centred in r
        up = r_f * (neighbour(ua, grid, 0, 1, 1) - ua) / dr
        r_part = (up - lower_face(up, grid, 0)) / (r_c * dr)
    else:  # u_r on r-faces: d/dr of the radial divergence
        D = _div_r(ua, grid, r_c, r_f)
        r_part = (jnp.roll(D, -1, 0) - D) / dr
    return _mask(r_part + z_part, grid, a)


def advection(u, grid, scheme: str = "central"):
    """Advective rates ``-adv u_r``, ``-adv u_z`` in conservative (r-weighted) form.

    ``scheme='central'``: second-order central, each (r, z) edge flux shared by
    both components. ``scheme='van_leer'``: the transported velocity on every
    face is the upwind MUSCL value with the van Leer limiter
    (``operators._face_value``; the ghosts across the axis are odd for ``u_r``
    and even for ``u_z``), the advecting velocity stays the centred average,
    so the radial fluxes keep their ``r`` weights and vanish on the axis face.
    Shapes as ``u``: ``(n_r, n_z)`` each [m/s^2].
    """
    from .operators import _face_value

    if scheme not in ("central", "van_leer"):
        raise ValueError(
            f"advection = {scheme!r}; the axisymmetric solver supports ['central', 'van_leer']"
        )
    ur, uz = u
    dr, dz = grid.spacing
    r_c, r_f = radii(grid, ur.dtype)
    # r-momentum, centred on r-faces: radial flux at cell centres
    c = 0.5 * (lower_face(ur, grid, 0) + ur)
    f = r_c * c * (c if scheme == "central" else _face_value(ur, grid, 0, 0, c, -1, scheme))
    rate_r = (jnp.roll(f, -1, 0) - f) / (r_f * dr)
    # axial flux of u_r and radial flux of u_z on the (r, z) edges
    vz = 0.5 * (uz + neighbour(uz, grid, 0, 1, 1))
    vr = 0.5 * (ur + neighbour(ur, grid, 1, 0, 1))
    if scheme == "central":
        edge_r = edge_z = vr * vz
    else:
        edge_r = vz * _face_value(ur, grid, 1, 0, vz, 0, scheme)
        edge_z = vr * _face_value(uz, grid, 0, 1, vr, 0, scheme)
    rate_r = rate_r + (edge_r - lower_face(edge_r, grid, 1)) / dz
    # z-momentum, centred on z-faces
    re = r_f * edge_z
    rate_z = (re - lower_face(re, grid, 0)) / (r_c * dr)
    cz = 0.5 * (lower_face(uz, grid, 1) + uz)
    fz = cz * (cz if scheme == "central" else _face_value(uz, grid, 1, 1, cz, -1, scheme))
    rate_z = rate_z + (jnp.roll(fz, -1, 1) - fz) / dz
    return _mask(-rate_r, grid, 0), _mask(-rate_z, grid, 1)


def radial_operator(n: int, dr: float, role: int | None, outer: str):
    """The radial part of the Laplacian as an ``n x n`` matrix (float64, host).

    Returns ``(A, w)`` with ``diag(w) A`` symmetric: ``w = r_c`` for scalars
    and ``u_z``, ``w = r_f`` for ``u_r``. ``outer`` is the wall type at R.
    """
    r_c = (np.arange(n) + 0.5) * dr
    r_f = (np.arange(n) + 1.0) * dr
    A = np.zeros((n, n))
    if role == 0:
        # D_c = (r_f[c] x_c - r_f[c-1] x_{c-1}) / (r_c dr); (A x)_i = (D_{i+1} - D_i)/dr
        Dm = np.zeros((n, n))
        for c in range(n):
            Dm[c, c] = r_f[c] / (r_c[c] * dr)
            if c > 0:
                Dm[c, c - 1] = -r_f[c - 1] / (r_c[c] * dr)
        for i in range(n - 1):
            A[i] = (Dm[i + 1] - Dm[i]) / dr
        A[:, -1] = 0.0
        A[-1] = 0.0
        A[-1, -1] = -1.0 / dr**2  # the wall face, held at zero: decoupled
        w = r_f.copy()
        w[-1] = 1.0
        return A, w
    s = 1.0 if role is None else (-1.0 if outer == "no-slip" else 1.0)
    for i in range(n):
        up = r_f[i] / (r_c[i] * dr**2)
        down = (r_f[i - 1] if i > 0 else 0.0) / (r_c[i] * dr**2)
        A[i, i] -= up + down
        if i + 1 < n:
            A[i, i + 1] += up
        else:
            A[i, i] += s * up  # ghost x_n = s x_{n-1}
        if i > 0:
            A[i, i - 1] += down
    return A, r_c.copy()


def radial_basis(n: int, dr: float, role: int | None, outer: str):
    """Eigen-decomposition ``A = B diag(lam) F`` with ``F = B^{-1}`` (host).

    ``S = W^{1/2} A W^{-1/2}`` is symmetric, ``S = Q diag(lam) Q^T``, so
    ``F = Q^T W^{1/2}`` and ``B = W^{-1/2} Q``."""
    A, w = radial_operator(n, dr, role, outer)
    sw = np.sqrt(w)
    S = sw[:, None] * A / sw[None, :]
    assert np.allclose(S, S.T, atol=1e-9 * np.abs(S).max()), "radial operator not symmetric"
    lam, Q = np.linalg.eigh(0.5 * (S + S.T))
    return lam, Q.T * sw[None, :], Q / sw[:, None]

"""Order of accuracy of the advection operators against exact fluxes.

The discrete rate ``advection(u)`` on the staggered points is compared with
the exact conservative term ``div(u u_a)`` of a smooth field (derivatives by
``jax.grad``), Cartesian 2D and axisymmetric (r, z):

- central: second order (measured 1.98-1.99 in L2 at N = 32 -> 64);
- van Leer MUSCL: second order where smooth, first order at the extrema
  where the limiter returns the upwind value. Those occupy O(h) of the
  domain, so the L2 error is O(h^{3/2}) (measured 1.55-1.62) and the max error
  O(h) (measured 1.03-1.27; axisymmetric max over r >= 1/4).

A MUSCL reconstruction is exact on a linear profile of either slope (a
limiter that lost the slope's sign would give an O(h) face error on falling
profiles), and the axisymmetric fluxes conserve the axial momentum
``sum r_c u_z`` of a periodic cylinder to round-off.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.fluid.operators import _van_leer, advection

V = lambda f: jax.vmap(jax.vmap(f, (None, 0)), (0, None))  # noqa: E731


def _cartesian(n):
    L = 2 * np.pi

    def ux(x, y):
        return 1.0 + 0.5 * jnp.sin(x) * jnp.cos(y)

    def uy(x, y):
        return 0.3 + 0.5 * jnp.cos(x) * jnp.sin(2 * y)

    def ax(x, y):
        return jax.grad(lambda s: ux(s, y) ** 2)(x) + jax.grad(lambda s: ux(x, s) * uy(x, s))(y)

    def ay(x, y):
        return jax.grad(lambda s: ux(s, y) * uy(s, y))(x) + jax.grad(lambda s: uy(x, s) ** 2)(y)

    g = StaggeredGrid((n, n), (L, L), (("periodic", "periodic"),) * 2)
    h = L / n
    c, f = (np.arange(n) + 0.5) * h, (np.arange(n) + 1.0) * h
    u = (V(ux)(f, c), V(uy)(c, f))
    exact = (V(ax)(f, c), V(ay)(c, f))
    return g, u, exact, (np.ones((n, 1)), np.ones((n, 1)))


def _axisymmetric(n):
    k = np.pi  # periodic in z over L_z = 2

    def ur(r, z):  # odd in r, zero on the axis and the wall r = 1
        return r * (1 - r**2) * jnp.sin(k * z)

    def uz(r, z):  # even in r, zero shear at r = 1 (free slip)
        return 1.0 + 0.5 * jnp.cos(jnp.pi * r) * jnp.cos(k * z)

    def ar(r, z):
        radial = jax.grad(lambda s: s * ur(s, z) ** 2)(r) / r
        return radial + jax.grad(lambda s: ur(r, s) * uz(r, s))(z)

    def az(r, z):
        radial = jax.grad(lambda s: s * ur(s, z) * uz(s, z))(r) / r
        return radial + jax.grad(lambda s: uz(r, s) ** 2)(z)

    g = StaggeredGrid(
        (n, 2 * n), (1.0, 2.0), (("axis", "free-slip"), ("periodic", "periodic")), "axisymmetric"
    )
    h = 1.0 / n
    rc, rf = (np.arange(n) + 0.5) * h, (np.arange(n) + 1.0) * h
    zc, zf = (np.arange(2 * n) + 0.5) * h, (np.arange(2 * n) + 1.0) * h
    u = (V(ur)(rf, zc) * g.boundary_mask(0, jnp.float64), V(uz)(rc, zf))
    exact = (V(ar)(rf, zc) * g.boundary_mask(0, jnp.float64), V(az)(rc, zf))
    return g, u, exact, (rf[:, None], rc[:, None])


def _errors(case, n, scheme):
    """Volume-weighted L2 and max errors of ``advection + div(u u)``."""
    g, u, exact, w = case(n)
    rate = advection(u, g, scheme)
    e = [np.asarray(a + b) for a, b in zip(rate, exact)]
    far = e
    if g.axisymmetric:
        e[0] = e[0][:-1]  # the wall face carries no unknown
        w = (w[0][:-1], w[1])
        # next to the axis the radial flux differences are divided by r ~ h:
        # the truncation error there is O(h) on a few rows (measured L2 order
        # still 1.99); the max norm is taken over a fixed region r >= 1/4
        n = u[1].shape[0]
        far = (e[0][n // 4 :], e[1][n // 4 :])
    num = sum(float(np.sum(wi * ei**2)) for wi, ei in zip(w, e))
    den = sum(float(np.sum(wi * np.ones_like(ei))) for wi, ei in zip(w, e))
    return np.sqrt(num / den), max(float(np.abs(ei).max()) for ei in far)


@pytest.mark.parametrize("case", [_cartesian, _axisymmetric], ids=["cartesian", "axisymmetric"])
@pytest.mark.parametrize(
    "scheme, l2_order, max_order", [("central", 1.9, 1.9), ("van_leer", 1.4, 0.9)]
)
def test_advection_converges_at_its_order(case, scheme, l2_order, max_order):
    e32, m32 = _errors(case, 32, scheme)
    e64, m64 = _errors(case, 64, scheme)
    assert np.log2(e32 / e64) >= l2_order, (e32, e64)
    assert np.log2(m32 / m64) >= max_order, (m32, m64)


@pytest.mark.parametrize("slope", [1.0, -1.0])
def test_van_leer_reconstruction_is_exact_on_linear_profiles(slope):
    x = jnp.arange(8.0)
    q = slope * x
    face = _van_leer(q[1:-1], q[:-2], q[2:])  # upwind cell i, face i + 1/2
    np.testing.assert_allclose(face, slope * (x[1:-1] + 0.5), rtol=0, atol=1e-14)


@pytest.mark.parametrize("scheme", ["central", "van_leer"])
def test_axisymmetric_advection_conserves_axial_momentum(scheme):
    g, u, _, _ = _axisymmetric(16)
    rng = np.random.default_rng(1)
    u = tuple(
        c + 0.1 * rng.standard_normal(c.shape) * g.boundary_mask(a, c.dtype)
        for a, c in enumerate(u)
    )
    rate_z = advection(u, g, scheme)[1]
    r_c = (np.arange(16) + 0.5) / 16
    total = float(jnp.sum(r_c[:, None] * rate_z))
    assert abs(total) < 1e-13 * float(jnp.sum(jnp.abs(r_c[:, None] * rate_z)))

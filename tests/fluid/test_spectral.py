"""Fast transforms: DCT-II/DST-II through rfft, and the spectral solves."""

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.fft
from hypothesis import given, settings
from hypothesis import strategies as st

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.fluid.operators import laplacian_component, laplacian_scalar
from ibmdem_jax.fluid.spectral import SpectralSolver, dct2, dst2, idct2, idst2


@settings(max_examples=12, deadline=None)
@given(n=st.integers(2, 24), m=st.integers(1, 4), axis=st.integers(0, 1), seed=st.integers(0, 99))
def test_dct_dst_match_scipy_and_invert(n, m, axis, seed):
    x = np.random.default_rng(seed).standard_normal((n, m) if axis == 0 else (m, n))
    xj = jnp.asarray(x)
    # scipy's unnormalised DCT-II is twice ours (ours: sum x_n cos(...))
    np.testing.assert_allclose(dct2(xj, axis), scipy.fft.dct(x, 2, axis=axis) / 2, atol=1e-12)
    np.testing.assert_allclose(dst2(xj, axis), scipy.fft.dst(x, 2, axis=axis) / 2, atol=1e-12)
    np.testing.assert_allclose(idct2(dct2(xj, axis), axis), x, atol=1e-12)
    np.testing.assert_allclose(idst2(dst2(xj, axis), axis), x, atol=1e-12)


BCS = [
    ("periodic", "periodic"),
    ("no-slip", "no-slip"),
    ("free-slip", "free-slip"),
    ("no-slip", "free-slip"),
    ("free-slip", "no-slip"),
]


@pytest.mark.parametrize("bc0", BCS)
@pytest.mark.parametrize("bc1", BCS)
def test_helmholtz_solves_every_component(bc0, bc1):
    # (1 - kappa L) u = r solved spectrally must satisfy the operator exactly.
    grid = StaggeredGrid((10, 7), (1.0, 0.8), (bc0, bc1))
    rng = np.random.default_rng(0)
    for a in range(2):
        solver = SpectralSolver(grid, a)
        r = jnp.asarray(rng.standard_normal(grid.shape)) * grid.boundary_mask(a, jnp.float64)
        kappa = 0.013
        u = solver.solve(r, shift=1.0, scale=-kappa) * grid.boundary_mask(a, jnp.float64)
        back = u - kappa * laplacian_component(u, grid, a)
        np.testing.assert_allclose(back, r, atol=1e-11)


@pytest.mark.parametrize("bc0", BCS[:3])
@pytest.mark.parametrize("bc1", BCS[:3])
def test_poisson_solves_scalar(bc0, bc1):
    grid = StaggeredGrid((9, 8), (1.0, 1.3), (bc0, bc1))
    rhs = jnp.asarray(np.random.default_rng(1).standard_normal(grid.shape))
    rhs = rhs - rhs.mean()
    phi = SpectralSolver(grid, None).solve(rhs)
    np.testing.assert_allclose(laplacian_scalar(phi, grid), rhs, atol=1e-11)


@pytest.mark.parametrize(
    "shape, bc",
    [
        ((10, 7), (BCS[1], BCS[0])),
        ((10, 7), (BCS[0], BCS[2])),
        ((10, 7), (BCS[2], BCS[1])),
        ((6, 8, 5), (BCS[0], BCS[1], BCS[0])),
        ((6, 8, 5), (BCS[2], BCS[0], BCS[1])),
    ],
)
def test_matrix_layout_equals_fast_transforms(shape, bc):
    """The dense eigenvector matrices (spectrum held in the layout wall axes
    first) solve the same problems as the fast DCT/DST path.

    Both are exact diagonalisations of one operator, so in float64 they agree to
    rounding: 1e-12 relative to the solution's magnitude (solutions are O(1)
    for unit right-hand sides on these grids; the transforms add errors of
    order n * 1e-16)."""
    grid = StaggeredGrid(shape, tuple(0.5 + 0.1 * a for a in range(len(shape))), bc)
    rng = np.random.default_rng(3)
    for role in (None,) + tuple(range(len(shape))):
        dense, fast = SpectralSolver(grid, role), SpectralSolver(grid, role, force_kind="fast")
        assert dense.matrix_layout
        r = jnp.asarray(rng.standard_normal(shape))
        if role is None:
            x, y = dense.solve(r - r.mean()), fast.solve(r - r.mean())
        else:
            r = r * grid.boundary_mask(role, jnp.float64)
            x, y = (s.solve(r, shift=1.0, scale=-0.02) for s in (dense, fast))
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * float(jnp.max(jnp.abs(y))))
    # the tangential velocity and the pressure take the fast DCT/DST when forced
    assert {"dct", "dst"} & set(SpectralSolver(grid, None, force_kind="fast").kinds)


def test_force_kind_rejects_unknown():
    grid = StaggeredGrid((4, 4), (1.0, 1.0), (BCS[0], BCS[1]))
    with pytest.raises(ValueError, match="force_kind"):
        SpectralSolver(grid, None, force_kind="dst")

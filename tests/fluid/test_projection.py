"""Pressure projection: divergence-free to round-off for every boundary type."""

import itertools

import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.fluid.operators import divergence, gradient
from ibmdem_jax.fluid.poisson import PressureSolver, project

PAIRS = [
    ("periodic", "periodic"),
    ("no-slip", "no-slip"),
    ("free-slip", "free-slip"),
    ("no-slip", "free-slip"),
]
# every 2D combination; in 3D every pair type on every axis at least once,
# plus the mixed no-slip/free-slip channel on each axis
P, N, F, M = PAIRS
CASES = list(itertools.product(PAIRS, repeat=2)) + [
    (P, P, P),
    (N, N, N),
    (F, F, F),
    (M, M, M),
    (P, N, F),
    (N, F, P),
    (F, P, N),
    (P, M, P),
    (M, P, N),
    (P, P, M),
]
LIMIT = {"float64": 1e-10, "float32": 1e-5}


def random_velocity(grid, dtype, seed=0):
    rng = np.random.default_rng(seed)
    return tuple(
        jnp.asarray(rng.standard_normal(grid.shape), dtype) * grid.boundary_mask(a, dtype)
        for a in range(grid.ndim)
    )


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("solver", ["fft", "cg"])
@pytest.mark.parametrize("bc", CASES, ids=lambda c: "-".join(p[0][:2] + p[1][:2] for p in c))
def test_divergence_free(bc, solver, dtype):
    d = len(bc)
    shape = (12, 10, 8)[:d]
    grid = StaggeredGrid(shape, tuple(1.0 + 0.1 * a for a in range(d)), bc)
    u = random_velocity(grid, dtype)
    un, _ = project(u, grid, PressureSolver(grid, solver))
    assert all(c.dtype == jnp.dtype(dtype) for c in un)
    umax = max(float(jnp.abs(c).max()) for c in un)
    ratio = float(jnp.abs(divergence(un, grid)).max()) * min(grid.spacing) / umax
    assert ratio < LIMIT[dtype]
    # walls stay impermeable
    for a in range(d):
        if not grid.periodic(a):
            assert float(jnp.abs(jnp.take(un[a], -1, axis=a)).max()) == 0.0


@pytest.mark.parametrize("bc", CASES, ids=lambda c: "-".join(p[0][:2] + p[1][:2] for p in c))
def test_divergence_is_minus_gradient_adjoint(bc):
    # Discrete integration by parts: sum p div(u) = -sum u . grad p on the MAC
    # grid with impermeable walls (exact up to round-off).
    d = len(bc)
    grid = StaggeredGrid((8, 6, 5)[:d], (1.0, 0.7, 0.9)[:d], bc)
    u = random_velocity(grid, "float64", 1)
    p = jnp.asarray(np.random.default_rng(2).standard_normal(grid.shape))
    lhs = float(jnp.sum(p * divergence(u, grid)))
    rhs = -sum(float(jnp.sum(ua * ga)) for ua, ga in zip(u, gradient(p, grid)))
    assert lhs == pytest.approx(rhs, rel=1e-12, abs=1e-12)


def test_projection_idempotent_and_keeps_solenoidal_part():
    grid = StaggeredGrid((16, 16), (1.0, 1.0), (PAIRS[0], PAIRS[1]))
    u = random_velocity(grid, "float64", 3)
    solver = PressureSolver(grid, "fft")
    u1, _ = project(u, grid, solver)
    u2, _ = project(u1, grid, solver)
    assert max(float(jnp.abs(a - b).max()) for a, b in zip(u1, u2)) < 1e-13


@pytest.mark.parametrize("bc", [CASES[5], CASES[-1]], ids=str)
def test_jacobi_preconditioned_cg(bc):
    d = len(bc)
    grid = StaggeredGrid((12, 10, 8)[:d], (1.0, 0.5, 2.0)[:d], bc)
    u = random_velocity(grid, "float64", 7)
    plain = PressureSolver(grid, "cg")
    jac = PressureSolver(grid, "cg", preconditioner="jacobi")
    u1, _ = project(u, grid, plain)
    u2, _ = project(u, grid, jac)
    umax = max(float(jnp.abs(c).max()) for c in u2)
    assert float(jnp.abs(divergence(u2, grid)).max()) * min(grid.spacing) / umax < 1e-10
    # both converge to the same (unique zero-mean) pressure: same velocity
    assert max(float(jnp.abs(a - b).max()) for a, b in zip(u1, u2)) < 1e-9


@pytest.mark.parametrize("bc", [(P, N, P), (N, F, P), (F, P, N), (P, M), (N, P)])
def test_matrix_layout_projection_equals_fast_transforms(bc):
    """The projection through the wall-axes-first matrix layout (divergence
    written there from the transposed components) equals the one through the
    fast DCT path: both solve the same linear problem exactly, so in float64
    they agree to 1e-12 of the field's magnitude (O(1) random fields)."""
    from ibmdem_jax.fluid.spectral import SpectralSolver

    d = len(bc)
    grid = StaggeredGrid((6, 8, 5)[:d], (1.0, 1.2, 0.9)[:d], bc)
    rng = np.random.default_rng(7)
    u = tuple(
        jnp.asarray(rng.standard_normal(grid.shape)) * grid.boundary_mask(a, jnp.float64)
        for a in range(d)
    )
    dense = PressureSolver(grid, "fft")
    fast = PressureSolver(grid, "fft")
    fast.spectral = SpectralSolver(grid, None, force_kind="fast")
    assert dense.spectral.matrix_layout
    (ud, pd), (uf, pf) = project(u, grid, dense), project(u, grid, fast)
    for x, y in zip(ud + (pd,), uf + (pf,)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * float(jnp.max(jnp.abs(y))))

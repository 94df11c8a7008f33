"""Pressure projection and implicit viscous solves.

Projection (Chorin): given a predicted velocity ``u*``, solve
``L phi = div u*`` with Neumann conditions at walls (``L = div grad``), then
``u = u* - grad phi``; the kinematic pressure is ``phi / dt``.

Two interchangeable solvers, chosen per scene (static, changing recompiles):

- ``fft``: direct spectral solve (:class:`~.spectral.SpectralSolver`), exact to
  round-off for every boundary combination;
- ``cg``: matrix-free conjugate gradient on ``-L`` (symmetric positive
  semi-definite), the null mode removed, optionally Jacobi-preconditioned.
  It stops when ``max|L phi - div u*| * h_min / max|u*| <= tol``: the same
  quantity as the divergence criterion, so ``tol`` is the guaranteed
  ``max|div u| h / U`` after projection. Wrapped in ``lax.custom_linear_solve``
  so gradients flow through it (implicit differentiation).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .grid import StaggeredGrid
from .operators import divergence, gradient, laplacian_scalar
from .spectral import SpectralSolver

DEFAULT_CG_TOL = {"float32": 2e-6, "float64": 1e-12}


def _remove_mean(x, grid):
    # every pressure problem here is singular (Neumann or periodic): drop the mean
    return x - jnp.mean(x)


def cg_solve(apply_A, b, *, tol_abs, maxiter: int, precond=None):
    """Conjugate gradient for SPD ``apply_A`` (null mode projected out).

    Returns ``(x, residual_max, iterations)``; stops when ``max|r| <= tol_abs``.
    """
    M = precond if precond is not None else (lambda r: r)

    def cond(c):
        _, r, _, _, k = c
        return (jnp.max(jnp.abs(r)) > tol_abs) & (k < maxiter)

    def body(c):
        x, r, z_p, rz, k = c
        z, p = z_p
        Ap = apply_A(p)
        alpha = rz / jnp.vdot(p, Ap)
        x = x + alpha * p
        r = r - alpha * Ap
        z = M(r)
        rz_new = jnp.vdot(r, z)
        p = z + (rz_new / rz) * p
        return x, r, (z, p), rz_new, k + 1

    x0 = jnp.zeros_like(b)
    z0 = M(b)
    init = (x0, b, (z0, z0), jnp.vdot(b, z0), jnp.int32(0))
    x, r, _, _, k = jax.lax.while_loop(cond, body, init)
    return x, jnp.max(jnp.abs(r)), k


class PressureSolver:
    """``solve(rhs) -> phi`` with ``L phi = rhs`` (zero-mean ``phi``).

    Args:
        grid: the staggered grid.
        method: ``'fft'`` or ``'cg'``.
        tol: CG tolerance on ``max|residual| h_min / U`` (see module doc).
        maxiter: CG iteration cap.
        preconditioner: ``None`` or ``'jacobi'``.
    """

    def __init__(self, grid, method="fft", tol=None, maxiter=2000, preconditioner=None):
        if method not in ("fft", "cg"):
            raise ValueError(f"solver = {method!r}; choose one of ['fft', 'cg']")
        self.grid = grid
        self.method = method
        self.tol = tol
        self.maxiter = maxiter
        self.preconditioner = preconditioner
        if method == "fft":
            self.spectral = SpectralSolver(grid, None)

    def _jacobi(self, dtype):
        # diagonal of -L: sum_a 2/h^2, one less neighbour next to a wall
        diag = 0.0
        for a, (n, h) in enumerate(zip(self.grid.shape, self.grid.spacing)):
            d = jnp.full((n,), 2.0 / h**2, dtype)
            if not self.grid.periodic(a):
                d = d.at[0].add(-1.0 / h**2).at[-1].add(-1.0 / h**2)
            shape = [1] * self.grid.ndim
            shape[a] = n
            diag = diag + d.reshape(shape)
        return lambda r: r / diag

    def solve(self, rhs, u_scale):
        """Solve ``L phi = rhs``; ``u_scale`` sets the CG stopping scale [m/s]."""
        if self.method == "fft":
            return self.spectral.solve(rhs)
        grid = self.grid
        dtype = rhs.dtype
        tol = self.tol if self.tol is not None else DEFAULT_CG_TOL[jnp.dtype(dtype).name]
        h_min = min(grid.spacing)
        tol_abs = tol * jnp.maximum(u_scale, jnp.finfo(dtype).tiny) / h_min
        if self.preconditioner == "jacobi" and grid.axisymmetric:
            raise ValueError("cg_preconditioner = 'jacobi' is implemented for Cartesian grids only")
        precond = self._jacobi(dtype) if self.preconditioner == "jacobi" else None

        # volume weights make the operator symmetric (axisymmetric: 2 pi r dr dz)
        w = grid.cell_volumes(dtype) / grid.cell_volume if grid.axisymmetric else 1.0

        def neg_lap(x):
            return -_remove_mean(w * laplacian_scalar(x, grid), grid)

        def solve(matvec, b):
            x, _, _ = cg_solve(
                matvec, b, tol_abs=tol_abs * jnp.min(w), maxiter=self.maxiter, precond=precond
            )
            return _remove_mean(x, grid)

        b = -_remove_mean(w * rhs, grid)
        return jax.lax.custom_linear_solve(neg_lap, b, solve, symmetric=True)


def _permuted_divergence(u: tuple, grid, perm: tuple):
    """``transpose(div u, perm)``, computed from the transposed components."""
    pg = StaggeredGrid(
        tuple(grid.shape[a] for a in perm),
        tuple(grid.lengths[a] for a in perm),
        tuple(grid.bc[a] for a in perm),
    )
    return divergence(tuple(jnp.transpose(u[a], perm) for a in perm), pg)


def project(u: tuple, grid, solver: PressureSolver):
    """Return ``(u - grad phi, phi)`` with ``div(u - grad phi) = 0``."""
    spec = getattr(solver, "spectral", None)
    if spec is not None and spec.matrix_layout and not grid.axisymmetric:
        # the wall-axes-first spectral layout: the divergence is written there
        # directly (reading the components transposed is cheaper than
        # transposing the divergence)
        phi = spec.solve(_permuted_divergence(u, grid, spec.perm), permuted=True)
        g = gradient(phi, grid)
        return tuple(c - gc for c, gc in zip(u, g)), phi
    div = divergence(u, grid)
    u_scale = None
    if solver.method == "cg":  # the CG stopping scale; the direct solve needs none
        u_scale = jax.lax.stop_gradient(jnp.max(jnp.stack([jnp.max(jnp.abs(c)) for c in u])))
    phi = solver.solve(div, u_scale)
    g = gradient(phi, grid)
    return tuple(c - gc for c, gc in zip(u, g)), phi


class HelmholtzSolver:
    """Solve ``(1 - kappa L) u_a = r_a`` per velocity component (spectral).

    ``kappa = beta dt nu`` may be traced (differentiable in ``nu``)."""

    def __init__(self, grid):
        self.grid = grid
        self.solvers = tuple(SpectralSolver(grid, a) for a in range(grid.ndim))

    def solve(self, r: tuple, kappa):
        out = []
        for a, (ra, s) in enumerate(zip(r, self.solvers)):
            ua = s.solve(ra, shift=1.0, scale=-kappa)
            out.append(
                ua * self.grid.boundary_mask(a, ra.dtype) if not self.grid.periodic(a) else ua
            )
        return tuple(out)

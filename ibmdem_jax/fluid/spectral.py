"""Fast diagonalisation of the staggered second-difference operators.

Along each axis the 1D operator ``(x[i+1] - 2 x[i] + x[i-1]) / h^2`` with the
axis' ghost rule is diagonalised by one of:

- ``fft``: periodic axes (eigenvalues ``-4/h^2 sin^2(pi k / n)``);
- ``dct``: even ghosts on both ends (Neumann pressure, free-slip tangential
  velocity), DCT-II computed through one real FFT (Makhoul 1980), eigenvalues
  ``-4/h^2 sin^2(pi k / (2n))``;
- ``dst``: odd ghosts on both ends (no-slip tangential velocity), DST-II via
  the DCT-II of the sign-alternated input, eigenvalues
  ``-4/h^2 sin^2(pi (k+1) / (2n))``;
- ``dense``: anything else (mixed wall types, normal velocity at walls): the
  eigenvectors of the small ``n x n`` matrix, applied as a matmul.

A multi-axis transform applies the real transforms first, then one ``rfftn``
over the periodic axes. ``solve(rhs, shift, scale)`` returns the solution of
``(shift + scale * L) x = rhs``, with the null mode set to zero when singular.

Wall axes of at most ``DENSE_MAX`` cells are transformed by their ``n x n``
orthonormal eigenvector matrix (``2 n`` flops per cell, one matmul per axis)
rather than a fast transform, with the spectrum held in the layout ``perm =
(wall axes..., periodic axes...)``: one transpose in (or none, when the caller
writes the right-hand side in that layout: ``solve(..., permuted=True)``), the
matmuls on leading axes, the periodic ``rfftn`` over trailing axes, and one
transpose back at the end of the inverse. (XLA's FFT transforms trailing axes
only: a DCT along a middle axis through ``rfft`` costs two transposes per
direction plus the Makhoul reordering gathers.) Longer wall axes keep the fast
DCT/DST.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .metric import radial_basis


def _perm(n: int) -> np.ndarray:
    """Makhoul's reordering: even indices, then odd indices reversed."""
    return np.concatenate([np.arange(0, n, 2), np.arange(n - 1 - (n % 2), 0, -2)])


def _shape_for(x, axis, n):
    shape = [1] * x.ndim
    shape[axis] = n
    return shape


def dct2(x, axis: int):
    """Unnormalised DCT-II, ``X_k = sum_n x_n cos(pi k (2n+1) / (2N))``, via ``rfft``."""
    n = x.shape[axis]
    v = jnp.take(x, jnp.asarray(_perm(n)), axis=axis)
    V = jnp.fft.rfft(v, axis=axis)  # k = 0..n//2
    k = np.arange(n)
    w = np.exp(-1j * np.pi * k / (2 * n))
    m = n // 2 + 1
    # X_k = Re(w_k V_k) for k <= n/2, and Re(w_k conj(V_{n-k})) above
    lo = jnp.real(V * w[:m].reshape(_shape_for(x, axis, m)))
    hi_idx = n - np.arange(m, n)
    hi = jnp.real(
        jnp.conj(jnp.take(V, jnp.asarray(hi_idx), axis=axis))
        * w[m:].reshape(_shape_for(x, axis, n - m))
    )
    return jnp.concatenate([lo, hi], axis=axis).astype(x.dtype)


def idct2(X, axis: int):
    """Inverse of :func:`dct2` (a scaled DCT-III), via ``irfft``."""
    n = X.shape[axis]
    m = n // 2 + 1
    k = np.arange(m)
    # V_k = e^{i pi k/2N} (X_k - i X_{N-k}), X_N = 0
    Xk = jnp.take(X, jnp.asarray(k), axis=axis)
    rev = np.where(k == 0, 0, n - k)
    Xnk = jnp.take(X, jnp.asarray(rev), axis=axis)
    Xnk = Xnk * (k != 0).reshape(_shape_for(X, axis, m))
    w = np.exp(1j * np.pi * k / (2 * n)).reshape(_shape_for(X, axis, m))
    v = jnp.fft.irfft(w * (Xk - 1j * Xnk), n=n, axis=axis)
    inv = np.argsort(_perm(n))
    return jnp.take(v, jnp.asarray(inv), axis=axis).astype(X.dtype)


def _alternate(x, axis):
    n = x.shape[axis]
    sign = (-1.0) ** np.arange(n)
    return x * sign.reshape(_shape_for(x, axis, n)).astype(x.dtype)


def dst2(x, axis: int):
    """DST-II through the DCT-II: ``S_k = C((-1)^n x)_{N-1-k}``."""
    return jnp.flip(dct2(_alternate(x, axis), axis), axis)


def idst2(X, axis: int):
    return _alternate(idct2(jnp.flip(X, axis), axis), axis)


@functools.cache
def _dense_eig(n: int, bc: tuple, normal: bool):
    """Eigenpairs of the unit-spacing 1D operator (float64, host)."""
    eye = np.eye(n)
    p = _pad_numpy(eye, bc, normal)
    A = p[2:, :] - 2 * p[1:-1, :] + p[:-2, :]
    if normal:  # last entry is the wall face, held at zero: decouple it
        A[-1, :] = 0.0
        A[:, -1] = 0.0
        A[-1, -1] = -1.0
    lam, vec = np.linalg.eigh(A)
    return lam, vec


def _pad_numpy(eye, bc, normal):
    n = eye.shape[0]
    if normal:
        lo = np.zeros((1, n))
        hi = -eye[n - 2 : n - 1]
    else:
        s_lo = -1.0 if bc[0] == "no-slip" else 1.0
        s_hi = -1.0 if bc[1] == "no-slip" else 1.0
        lo = s_lo * eye[0:1]
        hi = s_hi * eye[n - 1 : n]
    return np.concatenate([lo, eye, hi], axis=0)


#: Wall axes up to this many cells are transformed by a dense eigenvector matrix.
#: The projection on the 2-core CPU, float32, dense against the fast DCT/DST
#: path: walls on all axes, 64x64xn: 12.8 / 21.6 ms (n = 140), 28.9 / 43.9
#: (192), 38.2 / 55.0 (256); walls on z only: 26.9 / 30.3, 36.0 / 37.9,
#: 42.2 / 44.0; the 3D rebound step at 80x80x140 1.28x faster. (XLA:CPU's
#: matmuls run multi-threaded, its FFTs on one thread.)
DENSE_MAX = 256


def _dense_basis(n: int, bc: tuple, role_is_normal: bool, scalar: bool):
    """Eigenpairs ``(lam, vec)`` of the unit-spacing operator along a wall axis.

    The pressure (``scalar``) has even ghosts on both ends (Neumann) whatever
    the wall type; velocity components follow :func:`_pad_numpy`."""
    return _dense_eig(n, ("free-slip", "free-slip") if scalar else bc, role_is_normal)


def axis_kind(bc: tuple, role_is_normal: bool, scalar: bool) -> str:
    """Which transform diagonalises the operator along one axis."""
    if bc[0] == "periodic":
        return "fft"
    if role_is_normal:
        return "dense"
    if scalar:
        return "dct"
    if bc == ("free-slip", "free-slip"):
        return "dct"
    if bc == ("no-slip", "no-slip"):
        return "dst"
    return "dense"


class SpectralSolver:
    """Diagonalised ``L = sum_a D_a^2`` for one staggering (static, host-built).

    Args:
        grid: the :class:`~.grid.StaggeredGrid`.
        role: ``None`` for the pressure (Neumann walls) or a velocity component.
        force_kind: transform of the DCT/DST wall axes: ``None`` (dense matrix
            up to ``DENSE_MAX`` cells, fast transform above), ``'dense'`` or
            ``'fast'`` (always). Static: changing it recompiles.
    """

    def __init__(self, grid, role: int | None, force_kind: str | None = None):
        if force_kind not in (None, "dense", "fast"):
            raise ValueError(f"force_kind = {force_kind!r}; choose one of [None, 'dense', 'fast']")
        self.grid = grid
        self.role = role
        kinds, eigs, fwd, inv = [], [], [], []
        periodic_axes = [a for a in range(grid.ndim) if grid.periodic(a)]
        last_periodic = periodic_axes[-1] if periodic_axes else None
        for a, (n, h) in enumerate(zip(grid.shape, grid.spacing)):
            kind = axis_kind(grid.bc[a], role == a, role is None)
            if kind in ("dct", "dst") and (
                force_kind == "dense" or (force_kind is None and n <= DENSE_MAX)
            ):
                kind = "dense"
            f = b = None
            if grid.axisymmetric and a == 0:
                kind = "dense"
                lam, f, b = radial_basis(n, h, role, grid.bc[0][1])
                lam = lam * h**2  # radial_basis includes 1/h^2
            elif kind == "fft":
                k = np.arange(n // 2 + 1) if a == last_periodic else np.arange(n)
                lam = -4.0 * np.sin(np.pi * k / n) ** 2
            elif kind == "dct":
                lam = -4.0 * np.sin(np.pi * np.arange(n) / (2 * n)) ** 2
            elif kind == "dst":
                lam = -4.0 * np.sin(np.pi * (np.arange(n) + 1) / (2 * n)) ** 2
            else:
                lam, vec = _dense_basis(n, tuple(grid.bc[a]), role == a, role is None)
                f, b = vec.T, vec
            kinds.append(kind)
            eigs.append(lam / h**2)
            fwd.append(f)
            inv.append(b)
        self.kinds = tuple(kinds)
        self.periodic_axes = tuple(periodic_axes)
        self._eigs = eigs
        self._fwd = fwd
        self._inv = inv
        shapes = []
        for a, lam in enumerate(eigs):
            shape = [1] * grid.ndim
            shape[a] = lam.shape[0]
            shapes.append(lam.reshape(shape))
        self.eigenvalues = functools.reduce(np.add, shapes)  # broadcast sum (host)
        # matrix layout: every wall axis dense -> spectrum in (dense axes, periodic axes)
        dense = [a for a, k in enumerate(kinds) if k == "dense"]
        self.matrix_layout = bool(dense) and len(dense) + len(periodic_axes) == grid.ndim
        self.perm = tuple(dense) + tuple(periodic_axes)
        self.spectral_eigenvalues = (
            np.transpose(self.eigenvalues, self.perm) if self.matrix_layout else self.eigenvalues
        )

    def _forward_matrix(self, x, permuted=False):
        # one transpose to (dense axes, periodic axes), a matmul per dense axis,
        # then rfftn over the trailing periodic axes
        k = len(self.periodic_axes)
        if not permuted:
            x = jnp.transpose(x, self.perm)
        for j, a in enumerate(self.perm[: x.ndim - k]):
            x = _apply_along(self._fwd[a].astype(x.dtype), x, j)
        if k:
            x = jnp.fft.rfftn(x, axes=tuple(range(x.ndim - k, x.ndim)))
        return x

    def _inverse_matrix(self, X, dtype):
        k = len(self.periodic_axes)
        if k:
            sizes = [self.grid.shape[a] for a in self.periodic_axes]
            X = jnp.fft.irfftn(X, s=sizes, axes=tuple(range(X.ndim - k, X.ndim)))
        X = X.astype(dtype)
        for j, a in enumerate(self.perm[: X.ndim - k]):
            X = _apply_along(self._inv[a].astype(dtype), X, j)
        return jnp.transpose(X, np.argsort(self.perm))

    def forward(self, x, permuted: bool = False):
        """Transform to the spectral layout (see ``spectral_eigenvalues``).

        ``permuted``: ``x`` is already transposed by ``perm`` (matrix layout only)."""
        if self.matrix_layout:
            return self._forward_matrix(x, permuted)
        for a, kind in enumerate(self.kinds):
            if kind == "dct":
                x = dct2(x, a)
            elif kind == "dst":
                x = dst2(x, a)
            elif kind == "dense":
                x = jnp.moveaxis(jnp.tensordot(self._fwd[a].astype(x.dtype), x, axes=(1, a)), 0, a)
        if self.periodic_axes:
            x = jnp.fft.rfftn(x, axes=self.periodic_axes)
        return x

    def inverse(self, X, dtype):
        if self.matrix_layout:
            return self._inverse_matrix(X, dtype)
        if self.periodic_axes:
            sizes = [self.grid.shape[a] for a in self.periodic_axes]
            X = jnp.fft.irfftn(X, s=sizes, axes=self.periodic_axes)
        X = X.astype(dtype)
        for a, kind in enumerate(self.kinds):
            if kind == "dct":
                X = idct2(X, a)
            elif kind == "dst":
                X = idst2(X, a)
            elif kind == "dense":
                X = jnp.moveaxis(jnp.tensordot(self._inv[a].astype(dtype), X, axes=(1, a)), 0, a)
        return X

    def solve(self, rhs, shift=None, scale=1.0, permuted: bool = False):
        """Solve ``(shift + scale * L) x = rhs``; ``shift``/``scale`` may be traced.

        ``shift=None`` is the Poisson problem ``L x = rhs``: its null (constant)
        mode is set to zero. ``permuted``: ``rhs`` is given transposed by
        ``perm`` (matrix layout); the solution is returned in the grid's layout."""
        X = self.forward(rhs, permuted)
        eig = self.spectral_eigenvalues
        singular = np.abs(eig) < 1e-9 * np.abs(eig).max()
        if shift is None and isinstance(scale, (int, float)):
            # static scale: one real multiplier (host-built, zero on the null
            # mode) instead of a complex division and a select
            dtype = np.dtype(jnp.dtype(rhs.dtype).name)
            lam = scale * eig.astype(dtype)
            inv = np.where(singular, 0, 1 / np.where(singular, 1, lam)).astype(dtype)
            return self.inverse(_scale_real(X, jnp.asarray(inv)), rhs.dtype)
        lam = jnp.asarray(eig, dtype=rhs.dtype)
        if shift is not None:
            return self.inverse(X / (shift + scale * lam), rhs.dtype)
        safe = jnp.where(jnp.asarray(singular), 1.0, scale * lam)
        X = jnp.where(jnp.asarray(singular), 0.0, X / safe)
        return self.inverse(X, rhs.dtype)


def _apply_along(m, x, axis: int):
    """``sum_k m[i, k] x[..., k, ...]`` along ``axis``, the layout kept.

    One matmul on the ``(before, n, after)`` view: plain when ``axis`` leads or
    trails, batched over the leading axes otherwise (no transpose)."""
    n = x.shape[axis]
    before = int(np.prod(x.shape[:axis]))
    after = int(np.prod(x.shape[axis + 1 :]))
    if after == 1:
        return (x.reshape(before, n) @ m.T).reshape(x.shape)
    if before == 1:
        return (m @ x.reshape(n, after)).reshape(x.shape)
    return jnp.matmul(m, x.reshape(before, n, after)).reshape(x.shape)


def _scale_real(X, w):
    """``X * w`` for a real ``w``: two real products when ``X`` is complex."""
    if jnp.iscomplexobj(X):
        return jax.lax.complex(jnp.real(X) * w, jnp.imag(X) * w)
    return X * w

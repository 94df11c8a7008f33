"""Ghost values for the three boundary types.

``pad(x, grid, axis, role, width)`` extends ``x`` by ``width`` ghost layers on
both sides of ``axis``. ``role`` says what ``x`` is:

- ``None``: a cell-centred scalar (pressure). Walls are Neumann: even ghosts.
- ``c`` (an int) for velocity component ``c``:
  - along its own axis (``c == axis``) at a wall the component is normal:
    zero on the wall face, odd reflection beyond it (both wall types);
  - along another axis it is tangential: no-slip gives odd ghosts
    (zero at the wall), free-slip even ghosts (zero shear).
Periodic axes wrap.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np
from jax import lax


def _take(x, axis, start, stop):
    idx = [slice(None)] * x.ndim
    idx[axis] = slice(start, stop)
    return x[tuple(idx)]


def _sign(bc: str) -> float:
    return -1.0 if bc == "no-slip" else 1.0


def pad(x, grid, axis: int, role: int | None, width: int = 1):
    """Return ``x`` with ``width`` ghost layers on both ends of ``axis``."""
    n = x.shape[axis]
    lo_bc, hi_bc = grid.bc[axis]
    w = width
    if lo_bc == "periodic":
        return jnp.concatenate([_take(x, axis, n - w, n), x, _take(x, axis, 0, w)], axis=axis)
    if role == axis:  # normal component; stored faces 1..n, face n on the wall
        zero = jnp.zeros_like(_take(x, axis, 0, 1))
        lo = jnp.concatenate([-jnp.flip(_take(x, axis, 0, w - 1), axis), zero], axis=axis)
        hi = -jnp.flip(_take(x, axis, n - 1 - w, n - 1), axis)
        return jnp.concatenate([lo, x, hi], axis=axis)
    s_lo = 1.0 if role is None else _sign(lo_bc)
    s_hi = 1.0 if role is None else _sign(hi_bc)
    lo = s_lo * jnp.flip(_take(x, axis, 0, w), axis)
    hi = s_hi * jnp.flip(_take(x, axis, n - w, n), axis)
    return jnp.concatenate([lo, x, hi], axis=axis)


def periodic_shift(x, axis: int, k: int):
    """``x[i + k]`` along a periodic ``axis``, ``k = +-1`` (``jnp.roll(x, -k, axis)``).

    Along the last (contiguous) axis the roll is a shifted ``lax.pad`` with the
    wrapped column selected in: XLA:CPU fuses that into the consumer, while a
    roll there becomes a separate slice + concatenate copy."""
    n = x.shape[axis]
    if axis != x.ndim - 1 or n < 2 or abs(k) != 1:
        return jnp.roll(x, -k, axis)
    cfg = [(0, 0, 0)] * x.ndim
    cfg[axis] = (-1, 1, 0) if k == 1 else (1, -1, 0)
    shifted = lax.pad(x, jnp.zeros((), x.dtype), cfg)
    wrap = _take(x, axis, 0, 1) if k == 1 else _take(x, axis, n - 1, n)
    pos = lax.broadcasted_iota(jnp.int32, x.shape, axis)
    return jnp.where(pos == (n - 1 if k == 1 else 0), jnp.broadcast_to(wrap, x.shape), shifted)


def neighbour(x, grid, axis: int, role: int | None, k: int):
    """``x[i + k]`` along ``axis`` with ghost values, ``|k| <= 2``."""
    if k == 0:
        return x
    if grid.periodic(axis):
        return jnp.roll(x, -k, axis)
    n = x.shape[axis]
    w = abs(k)
    p = pad(x, grid, axis, role, w)
    return _take(p, axis, w + k, w + k + n)


def lower_face(x, grid, axis: int):
    """For a normal component ``x`` along ``axis``: its value at face ``i``
    (the lower face of cell ``i``), i.e. ``x[i-1]`` with face 0 = wall (zero)
    or wrapped."""
    if grid.periodic(axis):
        return periodic_shift(x, axis, -1)
    zero = jnp.zeros_like(_take(x, axis, 0, 1))
    return jnp.concatenate([zero, _take(x, axis, 0, x.shape[axis] - 1)], axis=axis)


def pad_all(x, grid, role: int | None, width: int = 1):
    """Ghost layers on every axis, applied axis by axis (corners consistent)."""
    for axis in range(x.ndim):
        x = pad(x, grid, axis, role, width)
    return x


def ghost_map(n: int, bc: tuple, role_is_normal: bool, scalar: bool, width: int = 1):
    """Host-side form of :func:`pad` along one axis: ``padded[j] = sign[j] * x[index[j]]``.

    Returns ``(index, sign)``, int and float numpy arrays of length ``n + 2 width``,
    for the same ghost rules as :func:`pad` (a zero ghost has sign 0)."""
    w = width
    j = np.arange(-w, n + w)
    if bc[0] == "periodic":
        return j % n, np.ones(j.shape)
    index = np.clip(j, 0, n - 1)
    sign = np.ones(j.shape)
    lo, hi = j < 0, j >= n
    if role_is_normal:  # faces 1..n stored, face n on the wall: odd about the wall faces
        index[lo] = -j[lo] - 2
        sign[lo] = -1.0
        sign[j == -1] = 0.0
        index[j == -1] = 0
        index[hi] = 2 * n - 2 - j[hi]
        sign[hi] = -1.0
    else:  # cell-centred along this axis: mirror about the wall
        index[lo] = -j[lo] - 1
        index[hi] = 2 * n - 1 - j[hi]
        sign[lo] = 1.0 if scalar else _sign(bc[0])
        sign[hi] = 1.0 if scalar else _sign(bc[1])
    return index, sign


class Stencil:
    """Shifted views ``x[i + o]`` of one ghost-padded, flattened copy of ``x``.

    ``x`` is padded on every axis (the ghost rules of :func:`pad_all`) in one
    gather from host-built index (and, at walls, sign) tables, and flattened;
    a shift by ``o`` is then one contiguous slice at flat offset
    ``sum_a o_a stride_a``. Stencil expressions are built from these flat
    slices (XLA:CPU vectorises contiguous slices far better than 3D rolls, and
    one gather is cheaper than a chain of per-axis concatenations) and mapped
    back to the grid once with :meth:`grid_view`.

    Each flat view has ``n_0 * stride_0`` entries: entry ``p`` is cell
    ``(i_0, m_1, ..., m_{d-1})`` of the padded index space with
    ``p = i_0 stride_0 + sum m_a stride_a``; entries with some ``m_a >= n_a``
    are garbage and dropped by :meth:`grid_view`, a reshape and a slice. The
    flat copy carries a tail of ``2 w sum_{a>0} stride_a`` zeros so that every
    view stays in bounds.
    """

    def __init__(self, x, grid, role: int | None, width: int = 1):
        self.shape = x.shape
        self.width = width
        w = width
        self.padded_shape = tuple(n + 2 * w for n in x.shape)
        strides, acc = [], 1
        for m in reversed(self.padded_shape):
            strides.append(acc)
            acc *= m
        self.strides = tuple(reversed(strides))
        self.lo = w * sum(self.strides)  # flat index of interior cell 0
        self.size = x.shape[0] * self.strides[0]
        index, sign = _gather_tables(x.shape, grid.bc, role, w)
        flat = x.reshape(-1)[jnp.asarray(index)]
        if sign is not None:
            flat = flat * jnp.asarray(sign, x.dtype)
        self.flat = flat

    def at(self, offsets: dict | None = None) -> jnp.ndarray:
        """Flat ``x[i + o]``; ``offsets`` maps axis -> shift (``|o| <= width``)."""
        o = sum(self.strides[a] * k for a, k in (offsets or {}).items())
        start = self.lo + o
        return self.flat[start : start + self.size]

    def grid_view(self, flat) -> jnp.ndarray:
        """Map a flat stencil result back to an array of the grid's shape."""
        full = flat.reshape((self.shape[0],) + self.padded_shape[1:])
        return full[(slice(None),) + tuple(slice(0, n) for n in self.shape[1:])]


@functools.cache
def _gather_tables(shape: tuple, bc: tuple, role: int | None, width: int):
    """Flat gather index (int32) and sign (``None`` when all ones) of a padded copy."""
    d = len(shape)
    idx = np.zeros((), np.int64)
    sign = np.ones(())
    stride = 1
    for a in reversed(range(d)):
        index, sg = ghost_map(shape[a], tuple(bc[a]), role == a, role is None, width)
        idx = np.add.outer(index * stride, idx)
        sign = np.multiply.outer(sg, sign)
        stride *= shape[a]
    idx, sign = idx.reshape(-1), sign.reshape(-1)
    padded = [n + 2 * width for n in shape]
    tail = 2 * width * sum(int(np.prod(padded[b + 1 :])) for b in range(1, d))
    idx = np.concatenate([idx, np.zeros(tail, np.int64)]).astype(np.int32)
    sign = np.concatenate([sign, np.zeros(tail)])
    if np.all(sign[: sign.size - tail] == 1.0):
        return idx, None
    return idx, sign


def sliding_wall_term(grid, axis: int, component: int, lo: float = 0.0, hi: float = 0.0):
    """Rate term of the two no-slip walls normal to ``axis`` sliding along
    ``component`` at ``lo`` and ``hi`` [m/s] (static: changing them recompiles).

    The stencils' ghosts are those of walls at rest (``u_g = -u_0``); a wall
    moving at ``U_w`` has ``u_g = 2 U_w - u_0``, which adds ``2 U_w / h^2`` to
    the Laplacian of the first cell. The term returns ``nu`` times that
    source, ``(d,)`` tuple of rates [m/s^2] zero elsewhere. The source is
    constant, so it is exact under Crank-Nicolson and Adams-Bashforth too;
    advection next to the wall still sees a wall at rest, which is exact
    where the wall-normal velocity vanishes at the wall (the advective flux
    through a wall face is zero) and the tangential ghosts only enter
    upwinded face values (``'central'`` is exact; ``'van_leer'`` is not).
    With ``lo = -hi`` and the linear profile ``u = (hi - lo) (x_axis / L) + lo``
    as the initial field this is simple shear (Couette flow), an exact
    discrete steady state.
    """
    if grid.bc[axis] != ("no-slip", "no-slip"):
        raise ValueError(f"axis = {axis}: bc {grid.bc[axis]!r}; sliding walls need no-slip walls")
    if component == axis or not 0 <= component < grid.ndim:
        raise ValueError(
            f"component = {component}: allowed a tangential axis in [0, {grid.ndim}), "
            f"not the wall-normal axis {axis}"
        )
    h = grid.spacing[axis]
    n = grid.shape[axis]
    profile = np.zeros(n)
    profile[0], profile[-1] = 2.0 * lo / h**2, 2.0 * hi / h**2
    shape = [1] * grid.ndim
    shape[axis] = n
    profile = profile.reshape(shape)

    def term(u, params):
        src = jnp.asarray(profile, u[component].dtype) * params.nu
        return tuple(
            jnp.broadcast_to(src, c.shape) if a == component else jnp.zeros_like(c)
            for a, c in enumerate(u)
        )

    return term

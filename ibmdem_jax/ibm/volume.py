"""Smoothed solid volume fraction of spheres on the staggered grid, in local windows.

Indicator (after Yuki, Takeuchi & Kajishima 2006 and Bigot, Bonometti, Lacaze
& Thual 2013, who smooth a step of the signed distance over about one cell):
a compact C^2 step of the signed distance to a slightly shifted radius R',

    t = clip(1/2 + (r - R') / (2 w), 0, 1),   alpha = 1 - S(t),
    S(t) = 10 t^3 - 15 t^4 + 6 t^5,

with ``r = |x - X|`` and half-width ``w = width * h``. ``S(1 - t) = 1 - S(t)``
makes ``alpha - H(R' - r)`` odd in ``r - R'``, so the continuous integral of
alpha is exactly ``4/3 pi (R'^3 + (3/7) w^2 R')`` in 3D (the 3/7 is
12 int_0^1 u (1 - S((1+u)/2)) du) and ``pi (R'^2 + w^2/7)`` in 2D; R' solves
that equal to the sphere volume (disk area), by Newton iterations in 3D.
The discrete sum is then a midpoint rule of a C^2 function: measured error
< 1e-3 at D/h >= 6 (``width = 1.25``), wherever the centre sits in a cell
(tests/ibm/test_volume.py). alpha is smooth in the particle position and
radius, so gradients exist. alpha = 0 for ``r >= R' + w``, 1 for ``r <= R' - w``.

Axisymmetric ``(r, z)`` grids: the sphere is on the axis, ``alpha`` is that
of the 3D sphere at the node's ``(r, z)``, and each node stands for the ring
volume ``2 pi r dr dz`` (:func:`node_volumes`); R' also absorbs the
midpoint rule's axis term (:func:`shifted_radius`), so the sum of
``alpha 2 pi r dr dz`` is within 1.5e-3 of the sphere volume at D/h >= 8.

Locality: each particle only touches a fixed-size window of ``W`` nodes per
axis around its centre (``W`` static, from the largest radius); window
indices wrap on periodic axes and are masked outside walls. Nothing here
makes a full-grid pass per particle.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

#: Default indicator half-width in cells (see ``ibm.forcing`` for the calibration).
DEFAULT_WIDTH = 1.25


def window_size(grid, radius_max: float, width: float = DEFAULT_WIDTH) -> int:
    """Static window length ``W`` (nodes per axis) covering ``r < R + w``.

    Changing it recompiles. ``radius_max`` [m] is the largest particle radius.
    """
    h = min(grid.spacing)
    return int(math.ceil(2 * (radius_max + width * h) / h)) + 3


def shifted_radius(radius, w, dim: int = 3, h_axis: float = 0.0):
    """R' such that the integral of alpha equals the sphere volume (disk area).

    ``h_axis`` > 0 (axisymmetric grids, the radial spacing): the midpoint sum
    of ``alpha 2 pi r dr`` overshoots its integral by ``2 pi h^2/24`` times
    ``int alpha(0, z) dz = 2 R'`` (Euler-Maclaurin: ``d(alpha r)/dr = 1`` at
    the axis, 0 outside), so R' solves
    ``R'^3 + (3/7 w^2 + h^2/8) R' = R^3`` (measured discrete volume error
    < 2.5e-3 at D/h = 6, < 1.5e-3 at D/h >= 8, tests/ibm/test_axisymmetric.py).
    """
    if dim == 2:
        return jnp.sqrt(radius**2 - w * w / 7.0)
    a = (3.0 / 7.0) * w * w + 0.125 * h_axis * h_axis
    rp = radius
    for _ in range(4):  # f(x) = x^3 + a x - R^3, convex and increasing: Newton from R
        rp = rp - (rp**3 + a * rp - radius**3) / (3 * rp * rp + a)
    return rp


def smoothed_fraction(r2, radius, w, dim: int = 3, h_axis: float = 0.0):
    """alpha from the squared distance ``r2`` [m^2], radius [m], half-width ``w`` [m]."""
    r = jnp.sqrt(r2 + jnp.finfo(jnp.result_type(r2)).tiny)
    t = jnp.clip(0.5 + 0.5 * (r - shifted_radius(radius, w, dim, h_axis)) / w, 0.0, 1.0)
    return 1.0 - t**3 * (10.0 - 15.0 * t + 6.0 * t * t)


def window(grid, component, centre, W: int):
    """Indices, coordinates and validity of the ``W^d`` window around ``centre``.

    Args:
        grid: :class:`~ibmdem_jax.fluid.grid.StaggeredGrid`.
        component: velocity component (``None`` = cell centres).
        centre: ``(d,)`` particle centre [m].
        W: static window length.

    Returns:
        ``(idx, rel, valid)``: ``idx`` a tuple of ``d`` int arrays of shape
        ``(W,)`` (grid indices, wrapped on periodic axes), ``rel`` a tuple of
        ``d`` arrays ``(W,)`` with the node coordinate minus the centre [m]
        (minimum image on periodic axes), and ``valid`` a tuple of ``(W,)``
        floats (1 inside the domain on a free node, 0 beyond a wall or on a
        wall face where the normal velocity is held at zero).
    """
    off = grid.offset(component)
    idx, rel, valid = [], [], []
    for a, (n, h, o) in enumerate(zip(grid.shape, grid.spacing, off)):
        c = jax.lax.stop_gradient(centre[a])
        i0 = jnp.floor(c / h - o - 0.5 * (W - 1)).astype(jnp.int32)
        i = i0 + jnp.arange(W, dtype=jnp.int32)
        x = (i.astype(centre.dtype) + o) * h - centre[a]  # unwrapped: already minimum image
        if grid.periodic(a):
            idx.append(jnp.mod(i, n))
            valid.append(jnp.ones((W,), centre.dtype))
        else:
            top = n - 1 if component == a else n  # face n-1 lies on the upper wall
            ok = (i >= 0) & (i < top)
            idx.append(jnp.clip(i, 0, n - 1))
            valid.append(ok.astype(centre.dtype))
        rel.append(x)
    return tuple(idx), tuple(rel), tuple(valid)


def _outer(vectors, op):
    d = len(vectors)
    out = None
    for a, v in enumerate(vectors):
        shape = [1] * d
        shape[a] = v.shape[0]
        vv = v.reshape(shape)
        out = vv if out is None else op(out, vv)
    return out


def local_fraction(grid, component, centre, radius, W: int, width: float = DEFAULT_WIDTH):
    """Volume fraction of one sphere on its window.

    Returns ``(idx, rel, alpha)`` with ``alpha`` of shape ``(W,)*d`` (zero on
    invalid nodes) and ``rel`` the per-axis relative coordinates (see
    :func:`window`).
    """
    idx, rel, valid = window(grid, component, centre, W)
    w = width * min(grid.spacing)
    r2 = _outer([x * x for x in rel], jnp.add)
    axi = grid.axisymmetric  # (r, z): alpha of the 3D sphere
    dim, h_axis = (3, grid.spacing[0]) if axi else (grid.ndim, 0.0)
    alpha = smoothed_fraction(r2, radius, w, dim, h_axis) * _outer(list(valid), jnp.multiply)
    return idx, rel, alpha


def node_volumes(grid, rel, centre, radius):
    """Volume [m^3] each window node stands for, broadcastable to ``(W,)*d``.

    Cartesian 3D: the cell volume; 2D: the cell area times the depth ``4R/3``
    (a disk stands for a sphere, so ``int alpha dV`` is the sphere volume);
    axisymmetric ``(r, z)``: the ring ``2 pi r dr dz`` at the node's radius
    ``r = rel[0] + centre[0]`` (the sphere sits on the axis, ``centre[0] = 0``).
    """
    if grid.axisymmetric:
        r = rel[0] + centre[0]
        return (2.0 * jnp.pi * grid.cell_volume * r)[:, None]
    if grid.ndim == 2:
        return grid.cell_volume * (4.0 / 3.0) * radius
    return grid.cell_volume


def volume_field(grid, component, pos, radius, W: int, width: float = DEFAULT_WIDTH, dtype=None):
    """Full-grid sum of the particles' alpha (for output and tests), ``grid.shape``.

    ``pos`` (N, d) [m], ``radius`` (N,) [m]. Built by one scatter-add of the
    vmapped windows.
    """
    dtype = dtype or pos.dtype
    idx, _, alpha = jax.vmap(lambda c, r: local_fraction(grid, component, c, r, W, width))(
        pos, radius
    )
    return scatter_windows(jnp.zeros(grid.shape, dtype), idx, alpha)


def scatter_windows(field, idx, values):
    """``field.at[window nodes].add(values)`` for ``N`` stacked windows.

    ``idx``: tuple of ``d`` arrays ``(N, W)``; ``values`` ``(N, W, ..., W)``.
    """
    d = len(idx)
    grids = []
    for a, ia in enumerate(idx):
        shape = [ia.shape[0]] + [1] * d
        shape[1 + a] = ia.shape[1]
        grids.append(ia.reshape(shape))
    return field.at[tuple(grids)].add(values)


def gather_window(field, idx):
    """``field`` on one window: ``idx`` tuple of ``(W,)`` arrays -> ``(W,)*d``."""
    d = len(idx)
    grids = []
    for a, ia in enumerate(idx):
        shape = [1] * d
        shape[a] = ia.shape[0]
        grids.append(ia.reshape(shape))
    return field[tuple(grids)]


def block_window(grid, component, centre, W: int):
    """The window of :func:`window` as one ``W^d`` block of a padded field.

    Returns ``(start, rel, valid)``: ``start`` a ``(d,)`` int32 array, the
    block's first node in the coordinates of :func:`pad_field` (the same nodes
    as :func:`window`, wrapped on periodic axes); ``rel``, ``valid`` as in
    :func:`window`. On a wall-bounded axis the start is clipped to
    ``[-W, n]`` so the block stays inside the padding (a centre more than
    ``W/2`` cells beyond a wall; its nodes are all invalid).
    """
    off = grid.offset(component)
    start, rel, valid = [], [], []
    for a, (n, h, o) in enumerate(zip(grid.shape, grid.spacing, off)):
        c = jax.lax.stop_gradient(centre[a])
        i0 = jnp.floor(c / h - o - 0.5 * (W - 1)).astype(jnp.int32)
        if grid.periodic(a):
            start.append(jnp.mod(i0, n))
        else:
            i0 = jnp.clip(i0, -W, n)
            start.append(i0 + W)
        i = i0 + jnp.arange(W, dtype=jnp.int32)
        rel.append((i.astype(centre.dtype) + o) * h - centre[a])
        if grid.periodic(a):
            valid.append(jnp.ones((W,), centre.dtype))
        else:
            top = n - 1 if component == a else n  # face n-1 lies on the upper wall
            valid.append(((i >= 0) & (i < top)).astype(centre.dtype))
    return jnp.stack(start), tuple(rel), tuple(valid)


def pad_field(field, grid, W: int):
    """``field`` padded for :func:`gather_blocks`: ``W`` wrapped nodes after the
    end of a periodic axis (``n + W``), ``W`` zeros on both sides of a
    wall-bounded one (``n + 2 W``)."""
    for a, n in enumerate(grid.shape):
        if grid.periodic(a):
            wrap = jnp.take(field, jnp.arange(W) % n, axis=a)
            field = jnp.concatenate([field, wrap], axis=a)
        else:
            pad = [(0, 0)] * field.ndim
            pad[a] = (W, W)
            field = jnp.pad(field, pad)
    return field


def fold_padded(padded, grid, W: int):
    """Inverse of :func:`pad_field` for sums: the padded field's nodes added back
    onto ``grid.shape`` (wrapped nodes onto their periodic images; the padding
    of a wall-bounded axis, where every contribution is zero, dropped)."""
    for a, n in enumerate(grid.shape):
        if grid.periodic(a):
            length = padded.shape[a]
            out = jax.lax.slice_in_dim(padded, 0, n, axis=a)
            for s in range(n, length, n):
                piece = jax.lax.slice_in_dim(padded, s, min(s + n, length), axis=a)
                pad = [(0, 0)] * padded.ndim
                pad[a] = (0, n - piece.shape[a])
                out = out + jnp.pad(piece, pad)
            padded = out
        else:
            padded = jax.lax.slice_in_dim(padded, W, W + n, axis=a)
    return padded


def gather_blocks(padded, start, W: int):
    """``(N, W, ..., W)`` blocks of a :func:`pad_field` field at ``start`` (N, d)."""
    d = padded.ndim
    return jax.vmap(lambda s: jax.lax.dynamic_slice(padded, tuple(s), (W,) * d))(start)


def scatter_blocks(field, grid, start, values, W: int):
    """``field`` plus the ``(N, W, ..., W)`` blocks ``values`` at ``start`` (N, d):
    one scatter-add of whole blocks into a padded zero field, folded back
    (:func:`fold_padded`). Same sum as :func:`scatter_windows`."""
    d = grid.ndim
    shape = tuple(n + (W if grid.periodic(a) else 2 * W) for a, n in enumerate(grid.shape))
    dnums = jax.lax.ScatterDimensionNumbers(
        update_window_dims=tuple(range(1, d + 1)),
        inserted_window_dims=(),
        scatter_dims_to_operand_dims=tuple(range(d)),
    )
    acc = jax.lax.scatter_add(jnp.zeros(shape, values.dtype), start, values, dnums)
    return field + fold_padded(acc, grid, W).astype(field.dtype)


def block_fraction(grid, component, centre, radius, W: int, width: float = DEFAULT_WIDTH):
    """:func:`local_fraction` on a block window: ``(start, rel, alpha)``."""
    start, rel, valid = block_window(grid, component, centre, W)
    w = width * min(grid.spacing)
    r2 = _outer([x * x for x in rel], jnp.add)
    axi = grid.axisymmetric
    dim, h_axis = (3, grid.spacing[0]) if axi else (grid.ndim, 0.0)
    alpha = smoothed_fraction(r2, radius, w, dim, h_axis) * _outer(list(valid), jnp.multiply)
    return start, rel, alpha


def flat_indices(grid, start, W: int):
    """``(W, ..., W)`` int32 flat indices into ``grid.shape`` of the nodes of a
    block window at ``start`` (one particle's, :func:`block_window`): the
    node-by-node form of the block (wrapped on periodic axes, clipped at
    walls, where the fraction is zero)."""
    flat = None
    for a, n in enumerate(grid.shape):
        j = jnp.arange(W, dtype=jnp.int32)
        i = jnp.mod(start[a] + j, n) if grid.periodic(a) else jnp.clip(start[a] - W + j, 0, n - 1)
        shape = [1] * grid.ndim
        shape[a] = W
        i = i.reshape(shape)
        flat = i if flat is None else flat * n + i
    return flat


def use_blocks(grid, n_particles: int, W: int) -> bool:
    """Static choice of the window access: whole blocks of a padded copy of the
    field (a few full-grid passes per access, fast per node) when the windows
    hold at least as many nodes as the grid, node by node otherwise."""
    return n_particles * W**grid.ndim >= math.prod(grid.shape)

"""Stencil operators per slab, with one halo exchange per call.

Under a slab decomposition (``core.grid_sharding``) XLA cannot partition the
fluid stencils' ghost-padded copy (one gather from a flat index table): it
all-gathers the whole component first, then exchanges a halo for every
shifted read. :func:`halo_map` runs an operator ``op(u, grid) -> rate`` on
each device's own slab instead (``jax.shard_map``):

1. each device receives ``width`` planes from each neighbour along the
   slab axis (two ``jax.lax.ppermute``, ``2 width n_1 n_2`` values a
   component: the halo exchange);
2. it applies ``op`` to its slab extended by the halos, on a local grid of
   ``n_axis / P + 2 width`` planes with the same spacing;
3. it drops the ``width`` outer planes of the result.

An interior plane of the result reads its neighbours within the operator's
reach only, so it equals the global result wherever ``width`` is at least
that reach (central advection and the Laplacian: 1; van Leer: 2); the dropped
planes are the only ones that read the local grid's wrapped ends. The slab
axis must be periodic (the halos of the end slabs come round from the other
end); the other axes keep their boundary types.

Static: the grid, the mesh, the axis and the width; changing any recompiles.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.sharding import PartitionSpec

from ..fluid.grid import StaggeredGrid


def _take(x, axis, start, stop):
    idx = [slice(None)] * x.ndim
    idx[axis] = slice(start, stop)
    return x[tuple(idx)]


def halo_map(op, grid, mesh, *, axis: int = 0, width: int = 1):
    """``op(u, grid)`` (``u`` a tuple of grid-shaped arrays, returning a tuple
    of grid-shaped arrays) computed per slab with halos (module doc).

    Args:
        op: the operator, e.g. ``fluid.operators.laplacian`` or
            ``lambda u, g: advection(u, g, 'central')``.
        grid: the global :class:`~ibmdem_jax.fluid.StaggeredGrid`.
        mesh: a one-axis mesh (``grid_sharding.grid_mesh``).
        axis: the slab axis (periodic).
        width: ghost planes from each neighbour, at least the operator's reach.

    Returns:
        ``f(u) -> rate``, the same values as ``op(u, grid)`` in slabs along ``axis``.
    """
    if len(mesh.axis_names) != 1:
        raise ValueError(f"mesh.axis_names = {mesh.axis_names}; allowed: a one-axis mesh")
    name = mesh.axis_names[0]
    p = int(mesh.shape[name])
    if not 0 <= axis < grid.ndim or not grid.periodic(axis):
        raise ValueError(f"axis = {axis}; allowed: a periodic axis of grid.bc = {grid.bc}")
    n_local = grid.shape[axis] // p
    if grid.shape[axis] % p or not 1 <= width <= n_local:
        raise ValueError(
            f"width = {width} with grid.shape[{axis}] = {grid.shape[axis]} on {p} devices; "
            f"allowed: a multiple of {p} cells with width in [1, {n_local or 1}]"
        )
    shape = list(grid.shape)
    shape[axis] = n_local + 2 * width
    lengths = list(grid.lengths)
    lengths[axis] = grid.spacing[axis] * shape[axis]
    local = StaggeredGrid(tuple(shape), tuple(lengths), grid.bc, grid.geometry)
    up = [(i, (i + 1) % p) for i in range(p)]
    down = [(i, (i - 1) % p) for i in range(p)]

    def extend(x):
        lo = jax.lax.ppermute(_take(x, axis, n_local - width, n_local), name, up)
        hi = jax.lax.ppermute(_take(x, axis, 0, width), name, down)
        return jnp.concatenate([lo, x, hi], axis=axis)

    def per_slab(u):
        out = op(tuple(extend(c) for c in u), local)
        return tuple(_take(r, axis, width, width + n_local) for r in out)

    spec = [None] * grid.ndim
    spec[axis] = name
    spec = PartitionSpec(*spec)

    def apply(u):
        specs = tuple(spec for _ in u)
        f = jax.shard_map(per_slab, mesh=mesh, in_specs=(specs,), out_specs=specs, check_vma=False)
        return f(tuple(u))

    return apply

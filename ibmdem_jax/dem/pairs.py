"""Pair lists: all pairs (small N) and a cell-list Verlet list (large N).

Both use one layout, a *flat half list*: ``idx`` (2, P) int32, column p
holding the pair (i, j) = (idx[0, p], idx[1, p]) once, both entries the
sentinel N in unused slots; columns are grouped by the owner i in ascending
order (the owner is the lower index for all pairs and for a full-stencil
cell list, and the particle whose half stencil holds the other for a
half-stencil cell list, so a rebuild may flip a pair: its history, odd
under i <-> j, then changes sign). The tangential history
(d, P) lives in the same slots. Forces are accumulated onto both particles
with one scatter-add per term.

The cell list scans, for each particle, the cells at offsets in {-1, 0, 1}^d
from its own. With >= 3 cells on every periodic axis these are distinct
cells and a half stencil finds each pair once; a periodic axis with 1 or 2
cells holds only the distinct offsets {0} or {0, 1} (the others are the
same cells again), and then the full stencil of distinct offsets is scanned
with the filter j > i. Either way every pair within reach is a candidate
exactly once. The minimum image (one image per pair) needs every periodic
box length >= 2 (2 R_max + lubrication cut-off).

The cell list has a fixed pair capacity P and cell capacity C (changing them
recompiles); P is about ``margin`` x the real pairs (no per-particle padding).
A rebuild inside ``jit`` happens when a particle moved more than skin/2 since
the last build (``lax.cond``); it *never drops* a pair silently: if the pairs
or a cell overflow, the sticky ``overflow`` flag is set and ``needed`` records
the sizes required, so the host (``simulate.rollout_dem``) reallocates and
replays the chunk. Histories are carried across rebuilds by matching (i, j).
"""

from __future__ import annotations

import itertools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..core.validate import check_choice, check_range
from .space import Space, displacement, min_image


class PairList(eqx.Module):
    """Flat half pair list. Leaves: ``idx`` (2, P) int32 (owner i, partner j;
    sentinel N), ``ref_pos`` (N, d) positions at the last build, ``overflow``
    () bool, ``needed`` (2,) int32 = [max pair count, max cell count] seen.
    Static: ``strategy`` ("all" | "cell"), ``grid`` cells per axis,
    ``cell_capacity`` C, ``pad`` [m] (skin + the largest lubrication cut-off)
    and ``skin`` [m]."""

    idx: jax.Array
    ref_pos: jax.Array
    overflow: jax.Array
    needed: jax.Array
    strategy: str = eqx.field(static=True)
    grid: tuple[int, ...] = eqx.field(static=True, default=())
    cell_capacity: int = eqx.field(static=True, default=0)
    pad: float = eqx.field(static=True, default=0.0)
    skin: float = eqx.field(static=True, default=0.0)

    @property
    def capacity(self) -> int:
        """P, the number of pair slots."""
        return self.idx.shape[1]


def all_pairs_list(pos) -> PairList:
    """Every pair once, i < j (host-built, static pattern); P = N (N - 1) / 2."""
    n, _ = np.shape(pos)
    a, b = np.triu_indices(n, 1)
    if len(a) == 0:  # a single particle: one empty slot
        a = b = np.array([n])
    idx = np.stack([a, b]).astype(np.int32)
    return PairList(
        jnp.asarray(idx), jnp.asarray(pos), jnp.array(False), jnp.zeros(2, jnp.int32), "all"
    )


def _stencil(grid, periodic):
    """Neighbour-cell offsets (S, d) int32 and whether they form a half stencil.

    Half stencil (every periodic axis has >= 3 cells): the 0 offset first,
    then the (3^d - 1)/2 offsets lexicographically > 0; partners in the own
    cell need j > i. Otherwise the full stencil of distinct offsets: per axis
    {-1, 0, 1}, or on a periodic axis of g < 3 cells {0} (g = 1) or {0, 1}
    (g = 2), whose other offsets wrap onto the same cells; every partner
    needs j > i.
    """
    d = len(grid)
    if all(g >= 3 for g, p in zip(grid, periodic) if p):
        offs = [o for o in itertools.product((-1, 0, 1), repeat=d) if o > (0,) * d]
        return np.array([(0,) * d] + offs, np.int32).reshape(-1, d), True
    axes = [tuple(range(g)) if p and g < 3 else (-1, 0, 1) for g, p in zip(grid, periodic)]
    return np.array(list(itertools.product(*axes)), np.int32).reshape(-1, d), False


def build_cell_list(pos, radius, space: Space, plist: PairList) -> PairList:
    """Rebuild ``plist`` (same capacities) at ``pos``; jit-compatible.

    Each particle i scans the S cells of its stencil (``_stencil``): its own
    cell (partners j > i) and the half stencil of (3^d - 1)/2 neighbour
    cells, or, with a periodic axis of fewer than 3 cells, the full stencil
    of distinct cells (partners j > i); every pair is a candidate exactly
    once, N S C candidates in all. Kept pairs (|r| < R_i + R_j + pad, r the
    minimum image) are compacted into the P slots in order, so columns are
    grouped by ascending owner i.
    """
    n, d = pos.shape
    grid = np.array(plist.grid, np.int32)
    cap, pcap = plist.cell_capacity, plist.capacity
    per = np.array(space.periodic)
    cell = space.box / jnp.asarray(grid, pos.dtype)
    c = jnp.floor((pos - space.origin) / cell).astype(jnp.int32)
    c = jnp.where(per, jnp.mod(c, grid), jnp.clip(c, 0, grid - 1))
    strides = np.cumprod(np.r_[1, grid[::-1][:-1]])[::-1].astype(np.int32)
    cid = jnp.sum(c * strides, -1)
    order = jnp.argsort(cid).astype(jnp.int32)
    scid = cid[order]
    n_cells = int(np.prod(grid))
    ar = jnp.arange(n_cells, dtype=jnp.int32)
    start = jnp.searchsorted(scid, ar, side="left").astype(jnp.int32)
    count = jnp.searchsorted(scid, ar, side="right").astype(jnp.int32) - start
    slot = jnp.arange(cap, dtype=jnp.int32)
    members = jnp.where(slot < count[:, None], order[jnp.clip(start[:, None] + slot, 0, n - 1)], n)
    offsets, half = _stencil(plist.grid, space.periodic)
    nc = c[:, None, :] + offsets[None]
    ok = jnp.all(per | ((nc >= 0) & (nc < grid)), -1)
    ncid = jnp.sum(jnp.mod(nc, grid) * strides, -1)
    cand = jnp.where(ok[..., None], members[ncid], n).reshape(n, -1)  # (N, S C)
    i = jnp.arange(n, dtype=jnp.int32)[:, None]
    own_cell = jnp.arange(cand.shape[1]) < (cap if half else cand.shape[1])
    js = jnp.minimum(cand, n - 1)
    r2 = jnp.zeros(cand.shape, pos.dtype)
    for a in range(d):  # component-wise: much faster on CPU than a trailing axis
        da = pos[:, a][:, None] - pos[:, a][js]
        if space.periodic[a]:
            da = min_image(da, space.box[a])
        r2 = r2 + da * da
    reach = radius[:, None] + radius[js] + plist.pad
    keep = (cand < n) & (~own_cell | (cand > i)) & (r2 < reach * reach)
    # compaction: slot p takes the (p+1)-th kept candidate (binary search on the count)
    csum = jnp.cumsum(keep.reshape(-1), dtype=jnp.int32)
    total = csum[-1]
    at = jnp.searchsorted(csum, jnp.arange(1, pcap + 1, dtype=jnp.int32))
    used = jnp.arange(pcap) < total
    at = jnp.minimum(at, csum.shape[0] - 1)
    fi = jnp.where(used, at // cand.shape[1], n).astype(jnp.int32)
    fj = jnp.where(used, cand.reshape(-1)[at], n).astype(jnp.int32)
    idx = jnp.stack([fi, fj])
    needed = jnp.stack([total, jnp.max(count)]).astype(jnp.int32)
    over = (needed[0] > pcap) | (needed[1] > cap)
    return PairList(
        idx,
        pos,
        plist.overflow | over,
        jnp.maximum(plist.needed, needed),
        plist.strategy,
        plist.grid,
        cap,
        plist.pad,
        plist.skin,
    )


def carry_history(old_idx, new_idx, hist):
    """Move per-pair history (d, P_old) to the slots of ``new_idx`` (2, P_new).

    A pair keeps its history where {i, j} matches an old pair (sign flipped
    if its orientation flipped: the history is odd under i <-> j); new pairs
    and empty slots get 0. ``old_idx`` must be grouped by owner in ascending
    order (every list built here is): each new pair's ends are located by
    binary search, then their few old partners are scanned.
    """
    oa, ob = old_idx[0], old_idx[1]
    na, nb = new_idx[0], new_idx[1]
    real = na != nb  # the sentinel slot is (N, N)
    s_a = jnp.searchsorted(oa, na, side="left").astype(jnp.int32)
    c_a = jnp.searchsorted(oa, na, side="right").astype(jnp.int32) - s_a
    s_b = jnp.searchsorted(oa, nb, side="left").astype(jnp.int32)
    c_b = jnp.searchsorted(oa, nb, side="right").astype(jnp.int32) - s_b
    last = oa.shape[0] - 1
    width = jnp.max(jnp.where(real, jnp.maximum(c_a, c_b), 0))

    def body(k, found):
        at, sign = found
        pa, pb = jnp.minimum(s_a + k, last), jnp.minimum(s_b + k, last)
        hit_a = real & (k < c_a) & (ob[pa] == nb)
        hit_b = real & (k < c_b) & (ob[pb] == na)
        at = jnp.where(hit_a, pa, jnp.where(hit_b, pb, at))
        return at, jnp.where(hit_a, 1, jnp.where(hit_b, -1, sign))

    zero = jnp.zeros(na.shape, jnp.int32)
    at, sign = jax.lax.fori_loop(0, width, body, (zero, zero))
    return jnp.where(sign != 0, sign.astype(hist.dtype), 0.0)[None] * hist[:, at]


def update_pairs(plist: PairList, pos, radius, space: Space, lookahead, hist=None):
    """Rebuild when max(|x - ref|, |x + lookahead - ref|) > skin/2; carry ``hist``.

    ``lookahead`` (N, d) [m] is the expected displacement of the coming step,
    so the list also covers the end of that step. Returns (plist, hist).
    """
    if plist.strategy == "all":
        return plist, hist
    d0 = jnp.sum(displacement(space, pos, plist.ref_pos) ** 2, -1)
    d1 = jnp.sum(displacement(space, pos + lookahead, plist.ref_pos) ** 2, -1)
    need = jnp.max(jnp.maximum(d0, d1)) > (0.5 * plist.skin) ** 2

    def rebuild(args):
        pl, h = args
        new = build_cell_list(pos, radius, space, pl)
        return new, (None if h is None else carry_history(pl.idx, new.idx, h))

    return jax.lax.cond(need, rebuild, lambda a: a, (plist, hist))


def neighbor_list_spec(
    pos,
    radius,
    space: Space,
    *,
    strategy: str = "cell",
    lub_cut: float = 0.0,
    skin: float | None = None,
    capacity: int | None = None,
    cell_capacity: int | None = None,
    margin: float = 1.3,
) -> PairList:
    """Allocate a pair list on the host (concrete ``pos``, ``radius``).

    ``strategy``: "all" (every pair) or "cell" (cell list). ``lub_cut`` [m] is
    the largest lubrication cut-off gap (0 without lubrication); ``skin`` [m]
    defaults to 0.3 R_max. Capacities default to ``margin`` x the counts needed:
    cell slots C at ``pos``, pair slots P at ``pos`` or in a uniform random
    packing of the same density, whichever is larger (pass ``capacity`` for
    a tighter list; an overflow is flagged, never silent).

    Every periodic box length L_a must be >= 2 (2 R_max + ``lub_cut``), twice
    the largest interaction reach, so that a pair interacts through one image
    only (the minimum image); a smaller box is refused. The cell grid has
    floor(L_a / (2 R_max + pad)) >= 1 cells per axis, pad = skin + ``lub_cut``.
    """
    check_choice("pairs.strategy", strategy, ("all", "cell"))
    rmax = float(np.max(np.asarray(radius)))
    box = np.asarray(space.box, float)
    reach = 2.0 * rmax + float(lub_cut)
    for ax, p in enumerate(space.periodic):
        if p and box[ax] < 2.0 * reach:
            raise ValueError(
                f"space.box[{ax}] = {box[ax]:g} m on a periodic axis is below twice the "
                f"interaction reach 2 R_max + lub_cut = {reach:g} m; allowed >= {2.0 * reach:g} m "
                "(minimum image)"
            )
    if strategy == "all":
        return all_pairs_list(pos)
    skin = 0.3 * rmax if skin is None else float(skin)
    check_range("pairs.skin", skin, 0.0, None, lo_open=True)
    pad = skin + float(lub_cut)
    grid = tuple(int(g) for g in np.maximum(np.floor(box / (2 * rmax + pad)), 1))
    n = np.shape(pos)[0]
    # host-side cell occupancy, then a probe build (its count does not depend on P)
    cellsz = box / np.array(grid)
    c = np.floor((np.asarray(pos, float) - np.asarray(space.origin, float)) / cellsz).astype(int)
    c = np.where(np.array(space.periodic), np.mod(c, grid), np.clip(c, 0, np.array(grid) - 1))
    need_c = int(np.bincount(np.ravel_multi_index(c.T, grid)).max())
    empty = PairList(
        jnp.full((2, 1), n, jnp.int32),
        jnp.asarray(pos),
        jnp.array(False),
        jnp.zeros(2, jnp.int32),
        "cell",
        grid,
        0,
        pad,
        skin,
    )
    probe, _ = reallocate(empty, pos, radius, space, 1, need_c)
    need_p = int(np.asarray(probe.needed)[0])
    # a rearranging packing (a lattice melting into a gas) may need the pairs of
    # a uniform random one: N/2 (N/V) (4/3) pi (2 R_mean + pad)^3
    reach = 2.0 * float(np.mean(np.asarray(radius))) + pad
    ball = math.pi * reach**2 if len(grid) == 2 else 4.0 / 3.0 * math.pi * reach**3
    est = 0.5 * n * n / float(np.prod(box)) * ball
    pcap = capacity if capacity is not None else max(4, math.ceil(margin * max(need_p, est)) + 2)
    ccap = cell_capacity if cell_capacity is not None else max(2, math.ceil(margin * need_c) + 1)
    return reallocate(empty, pos, radius, space, pcap, ccap)[0]


def reallocate(plist: PairList, pos, radius, space: Space, capacity, cell_capacity, hist=None):
    """Host: rebuild with P = ``capacity`` pair slots and C = ``cell_capacity``
    at ``pos`` (clears overflow); carries ``hist`` (d, P_old) -> (d, P)."""
    n = np.shape(pos)[0]
    fresh = PairList(
        jnp.full((2, int(capacity)), n, jnp.int32),
        jnp.asarray(pos),
        jnp.array(False),
        jnp.zeros(2, jnp.int32),
        "cell",
        plist.grid,
        int(cell_capacity),
        plist.pad,
        plist.skin,
    )
    # compiled once per shape: op-by-op dispatch would compile each primitive
    new = eqx.filter_jit(build_cell_list)(jnp.asarray(pos), jnp.asarray(radius), space, fresh)
    if hist is not None:
        hist = eqx.filter_jit(carry_history)(plist.idx, new.idx, hist)
    return new, hist

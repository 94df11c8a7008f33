"""Simulation space: box lengths, periodic axes, minimum-image displacement.

Positions have shape (N, d), d in {2, 3}; torques and angular velocities are
always 3-vectors (a 2D run keeps only their z component meaningful).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..core.validate import check_range


class Space(eqx.Module):
    """Axis-aligned box ``[origin, origin + box]`` with some periodic axes.

    - ``box`` (d,) [m]: box lengths (used for the minimum image on periodic
      axes and for the cell grid of neighbour lists).
    - ``origin`` (d,) [m]: lower corner.
    - ``periodic``: static tuple of d booleans (changing this recompiles).
    """

    box: jnp.ndarray
    origin: jnp.ndarray
    periodic: tuple[bool, ...] = eqx.field(static=True)

    def __check_init__(self):
        check_range("space.box", self.box, 0.0, None, lo_open=True)
        d = np.shape(self.box)[0]
        if len(self.periodic) != d:
            raise ValueError(f"space.periodic has {len(self.periodic)} entries; expected d = {d}")

    @property
    def dim(self) -> int:
        return len(self.periodic)


def make_space(box, periodic=None, origin=None, dtype=jnp.float64) -> Space:
    """Build a :class:`Space`; default: no periodic axis, origin 0."""
    box = jnp.asarray(box, dtype)
    d = box.shape[0]
    if d not in (2, 3):
        raise ValueError(f"space.box has {d} entries; allowed 2 or 3 (the dimension)")
    periodic = tuple(bool(p) for p in (periodic if periodic is not None else (False,) * d))
    origin = jnp.zeros(d, dtype) if origin is None else jnp.asarray(origin, dtype)
    return Space(box=box, origin=origin, periodic=periodic)


def min_image(da, length):
    """Minimum image da - L round(da / L) of a separation component ``da`` [m]
    along a periodic axis of length ``length`` = L [m] (arrays broadcast);
    the result lies in [-L/2, L/2]."""
    return da - length * jnp.round(da / length)


def displacement(space: Space, xi, xj):
    """``xi - xj`` with the minimum image on periodic axes; shapes broadcast, last axis d."""
    dr = xi - xj
    if not any(space.periodic):
        return dr
    return jnp.where(jnp.asarray(space.periodic), min_image(dr, space.box), dr)


def safe_norm(v, axis=-1, keepdims=False):
    """Euclidean norm whose gradient is finite (zero) at v = 0 (jax-md ``safe_mask`` trick)."""
    s = jnp.sum(v * v, axis=axis, keepdims=True)
    pos = s > 0
    n = jnp.where(pos, jnp.sqrt(jnp.where(pos, s, 1.0)), 0.0)
    return n if keepdims else jnp.squeeze(n, axis)


def cross(a, b):
    """3-vector cross product of d-vectors (d = 2 is embedded in the xy plane)."""
    if a.shape[-1] == 2:
        a = jnp.concatenate([a, jnp.zeros_like(a[..., :1])], -1)
    if b.shape[-1] == 2:
        b = jnp.concatenate([b, jnp.zeros_like(b[..., :1])], -1)
    return jnp.cross(a, b)

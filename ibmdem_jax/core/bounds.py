"""Physical bounds of a running state: speeds past the CFL speed, deep overlaps.

A run that stays finite can still have left the regime its scheme resolves.
:class:`Bounds` classifies a state (evaluated inside the jitted chunk of
:func:`~ibmdem_jax.core.driver.rollout`, as its ``status``) and, on the
host, names the offending quantity and place:

- speed: a particle speed ``|v_i|`` or a fluid velocity component ``|u_a|``
  above ``speed_factor * h / dt`` (the CFL speed: one cell ``h`` per step
  ``dt``; ``speed_factor`` C = 2 by default, i.e. a grain or the flow
  crossing two cells in one step, twice the largest Courant number any
  explicit advection scheme here tolerates) -> ``RESULTS.velocity_bound``;
- overlap: a pair overlap ``delta_ij = R_i + R_j - |x_i - x_j|`` above
  ``overlap_fraction * min(R_i, R_j)``, or a wall overlap ``delta_iw =
  R_i - n_w . (x_i - p_w)`` above ``overlap_fraction * R_i`` (default 50%;
  a resolved soft contact stays at a few percent of R, Izard et al. 2013
  sec. 2.2) -> ``RESULTS.overlap_bound``.

A speed bound takes precedence over an overlap bound in the same state. The
place of a fluid velocity is the index ``(i, j[, k])`` of the staggered
component's array: the cell whose face (``grid.offset``) carries it.
Everything but the wall planes is static (changing it recompiles).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .results import RESULTS

AXES = "xyz"


@dataclasses.dataclass(frozen=True)
class Violation:
    """A bound a state passed: ``quantity``, ``place`` (index tuple), ``value``
    and ``limit`` (SI units), the :class:`RESULTS` ``code`` name."""

    code: str
    quantity: str
    place: tuple
    value: float
    limit: float

    def describe(self) -> str:
        unit = " m/s" if self.code == "velocity_bound" else " R"
        return (
            f"{self.quantity} at {_place_text(self.quantity, self.place)} = {self.value:.4g}{unit} "
            f"above its bound {self.limit:.4g}{unit}"
        )


def _place_text(quantity: str, place: tuple) -> str:
    if quantity.startswith("fluid"):
        return f"cell {place}"
    if quantity == "pair overlap":
        return f"pair {place}"
    if quantity == "wall overlap":
        return f"particle {place[0]} / wall {place[1]}"
    return f"particle {place[0]}"


class Bounds(eqx.Module):
    """The bounds of one run (module doc).

    Attributes:
        h: the length of the CFL speed [m] (smallest grid spacing; for a
            DEM-only run the smallest radius).
        dt: the time of the CFL speed [s] (the outer step; for a DEM-only run
            the DEM substep).
        speed_factor: C in ``|v| <= C h / dt``.
        overlap_fraction: the overlap bound as a fraction of R.
        fluid: check the fluid velocity (runs with advection).
        pairs, walls: check pair / wall overlaps (runs with those contacts).
        space: the DEM :class:`~ibmdem_jax.dem.Space` (periodic minimum
            image of pair separations) or None.
        wall_point, wall_normal: (W, d) wall planes [m] and unit inward
            normals (None without walls).
    """

    h: float = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    speed_factor: float = eqx.field(static=True, default=2.0)
    overlap_fraction: float = eqx.field(static=True, default=0.5)
    fluid: bool = eqx.field(static=True, default=True)
    pairs: bool = eqx.field(static=True, default=True)
    space: object = None
    wall_point: jax.Array | None = None
    wall_normal: jax.Array | None = None

    def __check_init__(self):
        for name in ("h", "dt", "speed_factor", "overlap_fraction"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"bounds.{name} = {v!r}; allowed: finite and > 0")

    @property
    def speed_limit(self) -> float:
        """``speed_factor * h / dt`` [m/s]."""
        return self.speed_factor * self.h / self.dt

    def measures(self, state) -> dict:
        """Each bounded quantity of ``state`` as an array of ratios to its bound
        (> 1: out of bounds), name -> (array, index array or None)."""
        out = {}
        lim = self.speed_limit
        u = fluid_velocity(state)
        if self.fluid and u is not None:
            for a, c in enumerate(u):
                out[f"fluid velocity u_{AXES[a]}"] = (jnp.abs(c) / lim, None)
        p = particles_of(state)
        if p is None:
            return out
        out["particle velocity"] = (jnp.linalg.norm(p.vel, axis=-1) / lim, None)
        n = p.pos.shape[0]
        frac = self.overlap_fraction
        if self.pairs and n > 1:
            idx = _pair_index(state, n)
            ok = (idx[0] < n) & (idx[1] < n)
            i, j = jnp.where(ok, idx[0], 0), jnp.where(ok, idx[1], 0)
            dr = p.pos[i] - p.pos[j]
            if self.space is not None:
                from ..dem.space import displacement

                dr = displacement(self.space, p.pos[i], p.pos[j])
            delta = p.radius[i] + p.radius[j] - jnp.sqrt(jnp.sum(dr * dr, axis=-1))
            ratio = delta / (frac * jnp.minimum(p.radius[i], p.radius[j]))
            out["pair overlap"] = (jnp.where(ok, ratio, -jnp.inf), idx)
        if self.wall_point is not None:
            rel = p.pos[:, None, :] - self.wall_point[None]
            d = jnp.einsum("nwd,wd->nw", rel, self.wall_normal)
            out["wall overlap"] = ((p.radius[:, None] - d) / (frac * p.radius[:, None]), None)
        return out

    def __call__(self, state):
        """The :class:`RESULTS` code of ``state`` (``successful`` within bounds)."""
        code = RESULTS.successful
        m = self.measures(state)
        over = [jnp.max(r) > 1 for k, (r, _) in m.items() if k.endswith("overlap")]
        fast = [jnp.max(r) > 1 for k, (r, _) in m.items() if "velocity" in k]
        if over:
            code = RESULTS.where(jnp.any(jnp.stack(over)), RESULTS.overlap_bound, code)
        if fast:
            code = RESULTS.where(jnp.any(jnp.stack(fast)), RESULTS.velocity_bound, code)
        return code

    def locate(self, state) -> Violation | None:
        """Host: the worst offender of the first bound ``state`` passes (speeds
        first), or None within bounds."""
        m = {k: (np.asarray(r), i) for k, (r, i) in jax.device_get(self.measures(state)).items()}
        for kind in ("velocity", "overlap"):
            worst = None
            for k, (r, idx) in m.items():
                top = float(np.max(r)) if r.size else -np.inf
                if kind in k and top > 1 and (worst is None or top > worst[1]):
                    worst = (k, top, r, idx)
            if worst is None:
                continue
            k, top, r, idx = worst
            flat = int(np.argmax(r))
            if idx is not None:
                place = tuple(sorted(int(v) for v in np.asarray(idx)[:, flat]))
            else:
                place = tuple(int(v) for v in np.unravel_index(flat, r.shape))
            if kind == "velocity":
                lim = self.speed_limit
                return Violation("velocity_bound", k, place, top * lim, lim)
            frac = self.overlap_fraction
            return Violation("overlap_bound", k, place, top * frac, frac)
        return None


#: Up to this many particles every pair i < j is checked; above, the state's
#: pair list (its candidates lie within the list's padding of the positions at
#: its last build, so an overlap a step makes before the list's next rebuild
#: can be seen a step late).
ALL_PAIRS_MAX = 64


def _pair_index(state, n: int):
    """(2, P) pair indices: every pair i < j, or the state's pair list
    (sentinel ``n``) for more than :data:`ALL_PAIRS_MAX` particles."""
    pl = getattr(getattr(state, "dem", state), "pairs", None)
    if n > ALL_PAIRS_MAX and pl is not None and hasattr(pl, "idx"):
        return pl.idx
    a, b = np.triu_indices(n, 1)
    return jnp.asarray(np.stack([a, b]).astype(np.int32))


def fluid_velocity(state):
    """The fluid velocity components of a coupled or fluid state, or None."""
    fl = getattr(state, "fluid", state)
    u = getattr(fl, "u", None)
    return tuple(u) if isinstance(u, (tuple, list)) else None


def particles_of(state):
    """The DEM particles of a coupled, DEM or prescribed state, or None."""
    if hasattr(state, "fluid") and hasattr(state, "dem"):
        dem = state.dem
        return getattr(dem, "particles", dem)
    p = getattr(state, "particles", None)
    return p if p is not None and hasattr(p, "vel") else None


def state_time(state) -> float | None:
    """Host: the simulated time of a state [s] (``fluid.t``, ``t`` or ``time``,
    attributes or dict keys), or None."""
    for holder in (getattr(state, "fluid", None), state, getattr(state, "dem", None)):
        for name in ("t", "time"):
            if isinstance(holder, dict):
                v = holder.get(name)
            else:
                v = getattr(holder, name, None) if holder is not None else None
            if v is not None and np.ndim(v) == 0:
                return float(np.asarray(v))
    return None

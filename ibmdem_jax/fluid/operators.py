"""Finite-volume operators on the staggered grid (jax-cfd style).

Velocity ``u`` is a tuple of ``d`` arrays, component ``a`` at offset 1.0 on
axis ``a`` and 0.5 elsewhere; scalars sit at cell centres. All operators are
second-order accurate on a uniform grid and respect the per-face boundary
types through :mod:`.boundaries`. The normal velocity on a wall face is held
at zero by ``grid.boundary_mask``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from . import metric
from .boundaries import Stencil, lower_face, neighbour, periodic_shift


def divergence(u: tuple, grid) -> jax.Array:
    """Cell-centred ``div u = sum_a (u_a[i] - u_a[i-1]) / h_a`` [1/s].

    ``u_a[-1]`` is the lower wall face (zero) or the periodic image."""
    if grid.axisymmetric:
        return metric.divergence(u, grid)
    out = 0.0
    for a, (ua, h) in enumerate(zip(u, grid.spacing)):
        out = out + (ua - lower_face(ua, grid, a)) / h
    return out


def gradient(p: jax.Array, grid) -> tuple:
    """Face-centred ``grad p``: component ``a`` is ``(p[i+1] - p[i]) / h_a``.

    Zero on wall faces (no flux through walls)."""
    out = []
    for a, h in enumerate(grid.spacing):
        if grid.periodic(a):
            out.append((periodic_shift(p, a, 1) - p) / h)
        else:
            g = (jnp.roll(p, -1, a) - p) / h
            out.append(g * grid.boundary_mask(a, p.dtype))
    return tuple(out)


def laplacian_component(ua: jax.Array, grid, a: int, stencil: Stencil | None = None):
    """Laplacian of velocity component ``a`` with its boundary ghosts [1/(m s)]."""
    if grid.axisymmetric:
        return metric.laplacian_component(ua, grid, a)
    s = stencil if stencil is not None else Stencil(ua, grid, a)
    centre = s.at()
    out = 0.0
    for b, h in enumerate(grid.spacing):
        out = out + (s.at({b: 1}) - 2 * centre + s.at({b: -1})) / h**2
    out = s.grid_view(out)
    return out * grid.boundary_mask(a, ua.dtype) if not grid.periodic(a) else out


def laplacian(u: tuple, grid) -> tuple:
    """Vector Laplacian ``(lap u_0, ..., lap u_{d-1})``."""
    return tuple(laplacian_component(ua, grid, a) for a, ua in enumerate(u))


def laplacian_scalar(p: jax.Array, grid) -> jax.Array:
    """``div grad p`` at cell centres; Neumann at walls (the projection operator)."""
    return divergence(gradient(p, grid), grid)


def _van_leer(q_up, q_upup, q_down):
    """MUSCL face value with the van Leer limiter (van Leer 1974; TVD, 2nd
    order where smooth): ``q_up + phi(r) (q_down - q_up) / 2`` with
    ``phi(r) = (r + |r|)/(1 + |r|)``, ``r = d1/d2``, i.e. half the harmonic
    mean ``2 d1 d2 / (d1 + d2)`` of the two one-sided differences where they
    agree in sign, and the upwind value where they do not (an extremum)."""
    d1 = q_up - q_upup
    d2 = q_down - q_up
    same = d1 * d2 > 0
    safe = jnp.where(same, d1 + d2, 1.0)
    limited = jnp.where(same, 2 * d1 * d2 / safe, 0.0)
    return q_up + 0.5 * limited


def _face_value(q, grid, axis, role, v, k_left, scheme):
    """Value of ``q`` on the face between ``q[i+k_left]`` and ``q[i+k_left+1]``."""
    left = neighbour(q, grid, axis, role, k_left)
    right = neighbour(q, grid, axis, role, k_left + 1)
    if scheme == "central":
        return 0.5 * (left + right)
    pos = _van_leer(left, neighbour(q, grid, axis, role, k_left - 1), right)
    neg = _van_leer(right, neighbour(q, grid, axis, role, k_left + 2), left)
    return jnp.where(v >= 0, pos, neg)


def _advection_central(u: tuple, grid) -> tuple:
    """Central flux form, each edge flux computed once and shared.

    The flux of ``u_a`` through the ``b``-face of its control volume,
    ``(u_a interpolated along b) (u_b interpolated along a)``, sits on the
    ``(a, b)`` cell edge and equals the flux of ``u_b`` through its ``a``-face.
    All shifted reads are slices of one ghost-padded copy per component.
    """
    d = grid.ndim
    h = grid.spacing
    s = [Stencil(c, grid, a) for a, c in enumerate(u)]
    rates = [0.0] * d

    def edge(a, b, da, db):
        # flux on the (a, b) edge above stored index i + da e_a + db e_b
        ua = s[a].at({a: da, b: db})
        ua_b = s[a].at({a: da, b: db + 1})
        ub = s[b].at({a: da, b: db})
        ub_a = s[b].at({a: da + 1, b: db})
        return 0.25 * (ua + ua_b) * (ub + ub_a)

    for a in range(d):
        centre = s[a].at()
        up = 0.5 * (centre + s[a].at({a: 1}))
        down = 0.5 * (s[a].at({a: -1}) + centre)
        rates[a] = rates[a] + (up * up - down * down) / h[a]
        for b in range(a + 1, d):
            rates[a] = rates[a] + (edge(a, b, 0, 0) - edge(a, b, 0, -1)) / h[b]
            rates[b] = rates[b] + (edge(a, b, 0, 0) - edge(a, b, -1, 0)) / h[a]
    out = []
    for a, r in enumerate(rates):
        r = -s[a].grid_view(r)
        out.append(r * grid.boundary_mask(a, u[a].dtype) if not grid.periodic(a) else r)
    return tuple(out)


def advection(u: tuple, grid, scheme: str = "central") -> tuple:
    """Advective rate ``-div(u u_a)`` for each component, conservative form.

    ``scheme``: ``'central'`` (second-order central; energy-conserving on a
    periodic grid) or ``'van_leer'`` (upwind-biased MUSCL with the van Leer
    limiter, for cell Reynolds numbers above 2). Static: changing it recompiles.
    """
    if scheme not in ("central", "van_leer"):
        raise ValueError(f"advection = {scheme!r}; choose one of ['central', 'van_leer']")
    if grid.axisymmetric:
        return metric.advection(u, grid, scheme)
    if scheme == "central":
        return _advection_central(u, grid)
    out = []
    for a, ua in enumerate(u):
        rate = 0.0
        for b, (ub, h) in enumerate(zip(u, grid.spacing)):
            if b == a:
                # flux through cell centres between faces i (k=-1) and i+1 (k=0)
                vel = 0.5 * (lower_face(ua, grid, a) + ua)
                flux = vel * _face_value(ua, grid, a, a, vel, -1, scheme)
                rate = rate + (jnp.roll(flux, -1, a) - flux) / h
            else:
                # flux through the upper b-face of u_a's control volume
                vel = 0.5 * (ub + neighbour(ub, grid, a, b, 1))
                flux = vel * _face_value(ua, grid, b, a, vel, 0, scheme)
                rate = rate + (flux - lower_face(flux, grid, b)) / h
        rate = -rate
        out.append(rate * grid.boundary_mask(a, ua.dtype) if not grid.periodic(a) else rate)
    return tuple(out)

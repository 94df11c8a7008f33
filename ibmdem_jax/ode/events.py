"""Branch surfaces of the ODE tier and the event that ends a phase (:mod:`.solve`).

The surfaces of :mod:`.model`'s branch flags, as signed distances negative on
the phase's side: ``overlap`` z = 0, ``pushing`` k_n delta + gamma_n
d(delta)/dt = 0 (in overlap), ``film`` gap = cut-off (free flight) and
``opening`` w = 0 (in the film; everywhere after the first contact when the
run stops at the first apex). A phase ends where the largest tracked
distance turns positive, i.e. at the first crossing of any of them.
"""

from __future__ import annotations

import diffrax
import jax.numpy as jnp
import optimistix as optx

from .model import Branch, branch_of, raw_contact
from .params import OdeParams

#: Branch flags, in the order of :func:`surfaces`.
FLAGS = ("overlap", "pushing", "film", "opening")


def surfaces(prm: OdeParams, y, br: Branch, apex, touched):
    """(4,) signed distances to the branch surfaces (overlap, pushing, film,
    opening), negative on the phase's side, -inf where not tracked; made
    dimensionless by a, a/t_c and a/t_c^2 (the root find's tolerance on the
    function value is absolute)."""
    z, w = y
    a, tc = prm.radius, prm.t_c
    f_raw = raw_contact(prm, z, w) * tc * tc / a
    zs, ws = z / a, w * tc / a
    cut = prm.lub_cutoff_ratio
    free = ~br.overlap
    vals = (
        # while the dashpot pushes the gap cannot open (at delta = 0, w > 0 the
        # raw force is -gamma_n w < 0): the clip comes first, lift-off is off
        (~(br.overlap & br.pushing), jnp.where(br.overlap, zs, -zs)),
        (br.overlap, jnp.where(br.pushing, -f_raw, f_raw)),
        (free, jnp.where(br.film, zs - cut, cut - zs)),
        # w = 0: a kink in the film; everywhere after the first contact when
        # the run stops at the first apex
        ((br.film & free) | (apex & touched), jnp.where(br.opening, -ws, ws)),
    )
    return jnp.stack([jnp.where(on, v, -jnp.inf) for on, v in vals])


def _event_cond(t, y, args, **kwargs):
    """The largest surface distance: its first upcrossing of 0 ends the phase.
    Non-positive at the phase's start (the surface just crossed, at ~0 of either
    sign, reads as not crossed); -1 in the tail phase (no events)."""
    prm, br, auto, t_start, apex, touched = args
    g = jnp.max(surfaces(prm, y, br, apex, touched))
    g = jnp.where(jnp.isfinite(g), g, -1.0)
    return jnp.where(auto, -1.0, jnp.where(t <= t_start, -jnp.abs(g), g))


#: Bisection keeps the sign bracket, so it cannot settle on the start (where the
#: surface just crossed reads ~0): it finds an upcrossing.
EVENT = diffrax.Event(
    _event_cond, optx.Bisection(rtol=1e-12, atol=1e-12, flip=False), direction=True
)


def next_branch(prm: OdeParams, br: Branch, y_fin, crossed, apex, touched):
    """Branch of the next phase: the crossed surface's flag flipped (if ``crossed``),
    the others from the state; and whether the run stops there (an apex)."""
    k = jnp.argmax(surfaces(prm, y_fin, br, apex, touched))
    now = branch_of(prm, *y_fin)
    flags = {}
    for i, f in enumerate(FLAGS):
        flags[f] = jnp.where(crossed & (k == i), ~getattr(br, f), getattr(now, f))
    stop = crossed & (k == 3) & br.opening & apex & touched
    return Branch(**flags), stop

"""The common interface of the DEM physics terms.

Every term has one signature ``term(state, params, ctx) -> TermOut``: ``state``
an ``integrate.DEMState``, ``params`` a :class:`~.particles.DEMParams` and
``ctx`` the :class:`StepContext` of the step. The step factory
(``integrate.make_dem_step``) composes the terms the effects call for and
sums their forces and torques.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp


class TermOut(eqx.Module):
    """Output of a physics term: ``force`` (N, d) [N], ``torque`` (N, 3) [N m] or
    None, ``history`` (term-owned per-contact spring history) or None, and
    ``aux``: per-contact (..., 2) (k delta_n / 2 + J_d / dt, J_d / dt) [N] of
    the drift (implicit terms, J_d the dashpot impulse); the contact term of
    the same kind uses it for the Coulomb cap (``contact.coulomb_normal``)."""

    force: jax.Array
    torque: jax.Array | None
    history: jax.Array | None
    aux: jax.Array | None = None


class StepContext(eqx.Module):
    """What a term may need besides state and params: ``dt`` [s], the external
    force (N, d) [N] / torque (N, 3) [N m], mass-specific normal coefficients
    ``khat`` [1/s^2] and ``ghat`` [1/s], the lubrication load (N,) [1/s] or
    None, and the ``aux`` of the implicit pair / wall terms of this step
    (``pair_dashpot`` (P, 2), ``wall_dashpot`` (N, W, 2) [N]) or None, and
    ``pair_geom``, the pair geometry at the step's start positions (a dict of
    (P,) arrays, ``pair_terms.pair_geometry``) when the step computed it
    already, else None (the dissipation term then computes it)."""

    dt: jax.Array
    ext_force: jax.Array
    ext_torque: jax.Array
    khat: jax.Array
    ghat: jax.Array
    lub_load: jax.Array | None = None
    pair_dashpot: jax.Array | None = None
    wall_dashpot: jax.Array | None = None
    pair_geom: dict | None = None


def external_term(state, params, ctx) -> TermOut:
    """External (hydrodynamic, gravity, buoyancy) force and torque, held in ``ctx``."""
    return TermOut(ctx.ext_force, ctx.ext_torque, None)


def sum_terms(arrays, shape, dtype):
    """Sum of the term outputs ``arrays`` (each of ``shape``); zeros when there are none."""
    tot = jnp.zeros(shape, dtype)
    for a in arrays:
        tot = tot + a
    return tot

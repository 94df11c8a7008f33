"""A whole run as one differentiable function: ``trajectory(params, state)``.

:func:`make_trajectory` turns a :class:`~.assemble.Simulation` into a pure
function of its leaves, for ``jax.grad``, ``jax.jvp``, ``jax.vmap`` and the
fitting module: the prescribed approach (``sim.n_pre`` steps of
``sim.pre_step``), the hand-over to free motion, and the free steps, each
phase a scan under the caller's :class:`~ibmdem_jax.core.adjoint.Adjoint`
(``RecursiveCheckpointAdjoint()`` by default: memory ~ sqrt(steps)).
Every leaf of ``sim.params`` (:class:`~.step.CoupledParams`: mu, rho_f,
rho_p, e_max, t_c, eta/R, lub_cutoff, lub_separation, ...) and of the
initial state may be differentiated; the grid, dt, the substep count (set
from the starting t_c) and the step counts are static.

:func:`~.assemble.run_simulation` runs the same phases through the guarded
driver (chunks, progress, recovery), for running rather than
differentiating.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..core.adjoint import Adjoint, RecursiveCheckpointAdjoint


def prescribed_state(state):
    """The state of the prescribed phase: the DEM state replaced by its particles."""
    return eqx.tree_at(lambda s: s.dem, state, state.dem.particles)


def release(state, ps):
    """Hand the prescribed phase's end ``ps`` over to the free state ``state``:
    the fluid and the particles' positions and velocities carry over."""
    dem = eqx.tree_at(
        lambda q: (q.particles.pos, q.particles.vel), state.dem, (ps.dem.pos, ps.dem.vel)
    )
    return eqx.tree_at(lambda s: (s.fluid, s.dem), state, (ps.fluid, dem))


def make_trajectory(sim, observe, adjoint: Adjoint | None = None):
    """``trajectory(params, state=None) -> (final_state, series)``.

    Args:
        sim: a :class:`~.assemble.Simulation`.
        observe: ``observe(state) -> dict`` of arrays, recorded after every
            step (e.g. :func:`ibmdem_jax.scenes.settling.observe`).
        adjoint: the reverse-mode strategy (module doc).

    Returns:
        a pure function; ``series`` holds each observation stacked over the
        ``sim.n_steps`` steps (prescribed ones first).
    """
    adjoint = RecursiveCheckpointAdjoint() if adjoint is None else adjoint
    n_free = sim.n_steps - sim.n_pre

    def trajectory(params, state=None):
        state = sim.state if state is None else state
        parts = []
        if sim.n_pre > 0:
            ps, obs = adjoint.scan(
                lambda s: sim.pre_step(s, params), prescribed_state(state), sim.n_pre, observe
            )
            parts.append(obs)
            state = release(state, ps)
        state, obs = adjoint.scan(lambda s: sim.step(s, params), state, n_free, observe)
        parts.append(obs)
        series = jax.tree_util.tree_map(lambda *xs: jnp.concatenate(xs, 0), *parts)
        return state, series

    return trajectory

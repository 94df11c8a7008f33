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

:func:`run_simulation` runs the same phases through the guarded driver
(chunks, progress, recovery), for running rather than differentiating, with
the physical bounds of :func:`simulation_bounds` (speeds past twice the CFL
speed, overlaps past R/2) checked on every step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..core.adjoint import Adjoint, RecursiveCheckpointAdjoint

if TYPE_CHECKING:
    from .assemble import Simulation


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


def simulation_bounds(sim, walls=(), **options):
    """The :class:`~ibmdem_jax.core.bounds.Bounds` of ``sim``.

    Coupled and fluid runs: the CFL speed ``h / dt`` of the smallest grid
    spacing and the outer step (the fluid velocity checked when the run
    advects; Crank-Nicolson diffusion has no speed limit); DEM-only runs: the
    smallest radius per DEM substep ``dt / n_sub``. Pair overlaps are checked
    when the run has ``pair_contact``, wall overlaps against ``walls`` (the
    scene's :class:`~ibmdem_jax.scene.Wall` tuple) when it has
    ``wall_contact``. ``options``: ``speed_factor``, ``overlap_fraction``.
    """
    from ..core.bounds import Bounds, particles_of

    p = particles_of(sim.state)
    fx = set(sim.effects)
    if sim.kind == "dem":
        h, dt, fluid = float(np.min(np.asarray(p.radius))), sim.dt / sim.n_sub, False
    else:
        h, dt, fluid = float(min(sim.grid.spacing)), sim.dt, "advection" in fx
    point = normal = None
    if walls and "wall_contact" in fx and p is not None:
        dtype = p.pos.dtype
        point = jnp.asarray(np.stack([np.asarray(w.point, float) for w in walls]), dtype)
        nn = np.stack([np.asarray(w.normal, float) for w in walls])
        normal = jnp.asarray(nn / np.linalg.norm(nn, axis=1, keepdims=True), dtype)
    return Bounds(
        h=h,
        dt=float(dt),
        fluid=fluid,
        pairs="pair_contact" in fx,
        space=sim.space,
        wall_point=point,
        wall_normal=normal,
        **options,
    )


def run_simulation(
    sim: Simulation,
    observe=None,
    *,
    progress: bool = True,
    desc: str = "run",
    params=None,
    state=None,
    batched: bool | Callable = False,
    every: int = 1,
    events: list | None = None,
    walls=(),
    bounds=True,
    failures: list | None = None,
):
    """Run ``sim`` (its ``n_pre`` prescribed steps, then the free steps) with the
    guarded driver (:func:`~ibmdem_jax.core.driver.rollout`): non-finite states
    stop the run, a pair-list overflow grows the list and re-runs the step.

    ``params``/``state`` override the record's (a batch passes stacked ones,
    ``batched=True`` vmaps the steps over their leading axis; a callable
    ``batched(step) -> step`` builds the batched steps instead, e.g.
    :func:`~ibmdem_jax.core.sharding.batch_map`, a vmap run per device). ``every``:
    observe after every ``every`` steps (the free phase's step count must be
    a multiple; a guarded unit is then ``every`` steps). ``events`` collects
    the driver's recoveries (step, message). ``bounds``: True (default) checks
    :func:`simulation_bounds` ``(sim, walls)``, None or False none, or a
    :class:`~ibmdem_jax.core.bounds.Bounds`. ``failures``: in a batched run,
    collects each failed member's :class:`~ibmdem_jax.core.results.SimulationError`
    (the member freezes, the others go on); without it the first failure
    raises. Returns ``(state, series)`` with the two phases' series
    concatenated; steps are reported counted over both phases.
    """
    from ..core.driver import rollout

    params = sim.params if params is None else params
    state = sim.state if state is None else state
    step, pre = sim.step, sim.pre_step
    if batched:
        vec = jax.vmap if batched is True else batched
        step, pre = vec(step), (vec(pre) if pre is not None else None)
    n_free = sim.n_steps - sim.n_pre
    every = int(every)
    if every < 1 or n_free % every:
        raise ValueError(f"every = {every} must be >= 1 and divide the {n_free} free steps")
    if every > 1:
        one = step

        def step(s, prm):
            return jax.lax.fori_loop(0, every, lambda i, q: one(q, prm), s)

    if bounds is True:
        bounds = simulation_bounds(sim, walls)
    if bounds is False:
        bounds = None
    guard = dict(bounds=bounds, batched=bool(batched), failures=failures)
    rec = None
    if not batched:
        from ..io.recording import current

        rec = current()
    if rec is not None:
        return _recorded(
            rec,
            sim,
            observe,
            params,
            state,
            step,
            pre,
            n_free // every,
            every,
            progress=progress,
            desc=desc,
            events=events,
            bounds=bounds,
        )
    series = []
    if sim.n_pre > 0:
        ps, s1 = rollout(
            lambda s: pre(s, params),
            prescribed_state(state),
            sim.n_pre,
            observe=observe,
            progress=progress,
            desc=desc + " (approach)",
            **guard,
        )
        series.append(s1)
        state = release(state, ps)
    state, s2 = rollout(
        lambda s: step(s, params),
        state,
        n_free // every,
        observe=observe,
        progress=progress,
        desc=desc,
        status=None if batched else sim.status,
        recover=None if batched else sim.recover,
        events=events,
        step0=sim.n_pre,
        unit=every,
        **guard,
    )
    series.append(s2)
    out = {k: np.concatenate([np.asarray(s[k]) for s in series if s], 0) for k in s2}
    return state, out


def _recorded(
    rec, sim, observe, params, state, step, pre, n_free, every, *, progress, desc, events, bounds
):
    """:func:`run_simulation` under an :class:`~ibmdem_jax.io.recording.Recorder`:
    the same rollouts, phase by phase, with its snapshot/checkpoint hook (and
    resumed from its checkpoint when it holds one)."""
    from ..core.driver import rollout

    grid = sim.grid if sim.kind != "dem" else None
    r_max = None
    if sim.kind == "coupled":
        r_max = float(np.max(np.asarray(sim.state.dem.particles.radius)))
    kw = dict(grid=grid, radius_max=r_max)
    parts = []
    if sim.n_pre > 0:
        ph = rec.begin("approach", sim.n_pre, prescribed_state(state), **kw)
        s1 = {}
        if not ph.skip:
            ps, s1 = rollout(
                lambda s: pre(s, params),
                ph.state,
                sim.n_pre,
                observe=observe,
                progress=progress,
                desc=desc + " (approach)",
                hook=ph.hook,
                start=ph.start,
                bounds=bounds,
            )
            state = release(state, ps)
        parts.append(rec.finish(ph, s1))
    ev = [] if events is None else events
    ph = rec.begin("free", n_free, state, steps_per_unit=every, events=ev, **kw)
    s2 = {}
    if not ph.skip:
        state, s2 = rollout(
            lambda s: step(s, params),
            ph.state,
            n_free,
            observe=observe,
            progress=progress,
            desc=desc,
            status=sim.status,
            recover=sim.recover,
            events=ph.events,
            hook=ph.hook,
            start=ph.start,
            bounds=bounds,
            step0=sim.n_pre,
            unit=every,
        )
    else:
        state = None
    parts.append(rec.finish(ph, s2, state))
    out = {k: np.concatenate([np.asarray(s[k]) for s in parts if s], 0) for k in parts[-1]}
    return state, out

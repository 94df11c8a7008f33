"""Batched runs: one compiled ``jax.vmap`` over parameter sets of a scene.

A sweep over Stokes numbers (viscosity, density, e_max, eta, ...) at a fixed
grid is one vmapped rollout: every member shares the static choices (grid,
dt, DEM substeps, prescribed-approach length, effects) and differs only in
pytree leaves (:class:`~ibmdem_jax.coupling.CoupledParams` and the initial
state). The common ``dt`` is the smallest of the members' own choices
(``coupling.assemble.natural_dt``), so each member runs at least as finely
as it would alone. A scene takes part if its :class:`~.registry.SceneSpec`
declares ``static_keys``, ``observe`` and ``metrics``; members that differ in
a static key, or would need other static choices (another grid, another
substep count), are refused with a ``ValueError`` naming the parameter.

``simulate_batch(scene_name, param_sets)`` returns per-member series and
metrics computed by the scene's own metric function, so a batched member
reports exactly what ``ibmdem run`` would report for it at that ``dt``.

Divergence: every member carries its own result code through the rollout
(:func:`~ibmdem_jax.core.driver.rollout`, ``batched``): a member whose state
goes non-finite or past a physical bound (:func:`~ibmdem_jax.coupling.rollout.
simulation_bounds`) freezes at its last good state, and the others run to
their end. Its :class:`~ibmdem_jax.core.results.SimulationError` (member
index, parameter set, step, time, quantity, place, last good state) is in
``info["failures"]``, its series stop at its last good step and its metrics
are empty (``{}``). The bounds are shared: members whose walls differ are
checked for speeds and pair overlaps only.

Devices: the stacked parameters and initial state are split along the batch
axis across ``devices`` (default: all visible devices) with
:mod:`ibmdem_jax.core.sharding`, so each jitted chunk of the rollout runs
SPMD, every device advancing its share of the members; a batch is padded to
a multiple of the device count by repeating its last member, and the padded
members are dropped from the series and metrics. The per-step observations are
gathered (replicated) inside the chunk, so each host reads the whole series
back, on one host or several (``docs/multi_device.md``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..core.sharding import batch_map, batch_mesh, replicated, shard_batch, unpad
from ..coupling.assemble import make_simulation, natural_dt
from ..coupling.rollout import run_simulation
from . import registry


def _stack(trees):
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *trees)


def simulate_batch(
    scene_name: str,
    param_sets: list[dict],
    progress: bool = True,
    devices=None,
    observe=None,
):
    """Run ``len(param_sets)`` members of ``scene_name`` at once.

    Args:
        scene_name: a registered scene whose spec is ``batchable``.
        param_sets: resolved parameter dicts (``SceneSpec.resolve``); the keys
            in the spec's ``static_keys`` must agree.
        progress: tqdm progress bar.
        devices: the devices the batch is split across (default: all,
            ``jax.devices()``), see :mod:`ibmdem_jax.core.sharding`.
        observe: ``observe(sim) -> (state -> dict)``, the per-member series
            (default: the spec's ``observe``; the scene's metrics need its keys).

    Returns:
        ``(series, metrics, info)``: per-member series dicts and metric dicts
        (the scene's own definitions) and the shared ``dt``, ``n_sub``,
        ``n_steps``, ``n_pre``, ``grid``, ``layout`` (the
        :class:`~ibmdem_jax.core.sharding.BatchLayout`: mesh, size, padded
        size) and ``state``: the final batched state as the devices hold it,
        sharded, with leading axis ``layout.padded`` (the one output that
        keeps the padded members: cutting them would gather the state onto
        every device; ``sharding.unpad(state, layout)`` does that; a failed
        member's entry is its last good state), and ``failures``: the failed
        members' :class:`~ibmdem_jax.core.results.SimulationError` (module
        doc), by member index; empty when every member finished.
    """
    if not param_sets:
        raise ValueError("param_sets is empty; allowed: one or more parameter sets")
    spec = registry.get(scene_name)
    if not spec.batchable:
        raise ValueError(f"scene {scene_name!r} declares no static keys, observe and metrics")
    ref = param_sets[0]
    for i, p in enumerate(param_sets[1:], 1):
        for k in spec.static_keys:
            if p[k] != ref[k]:
                raise ValueError(
                    f"param_sets[{i}][{k!r}] = {p[k]!r} differs from param_sets[0] "
                    f"({ref[k]!r}); a batch shares {k!r} (it sets shapes or statics)"
                )
    if ref.get("tier", "resolved") != "resolved":
        raise ValueError(
            f"param_sets[0]['tier'] = {ref['tier']!r}; a batch runs the resolved tier "
            "(the ODE tier batches with ibmdem_jax.ode.restitution_curve)"
        )
    scenes = [spec.build(p) for p in param_sets]
    dt = min(natural_dt(s) for s in scenes)
    sims = [make_simulation(s, dt=dt) for s in scenes]
    sim = sims[0]
    for i, other in enumerate(sims):
        if (other.n_sub, other.n_steps, other.n_pre) != (sim.n_sub, sim.n_steps, sim.n_pre):
            raise ValueError(f"param_sets[{i}] needs other substeps/steps than param_sets[0]")
    n = len(param_sets)
    mesh = batch_mesh(devices)
    # the state is split across the devices; the parameters (a few numbers a
    # member), which the jitted chunks close over, are padded and replicated
    state, layout = shard_batch(_stack([s.state for s in sims]), mesh=mesh, size=n)
    params, _ = shard_batch(_stack([s.params for s in sims]), mesh=mesh, size=n, replicate=True)
    vobserve = jax.vmap(spec.observe if observe is None else observe(sim))
    walls = scenes[0].walls if all(_same_walls(s, scenes[0]) for s in scenes) else ()
    failures: list = []
    state, joined = run_simulation(
        sim,
        lambda s: replicated(vobserve(s), layout),
        progress=progress,
        desc=f"{scene_name} x{n}",
        params=params,
        state=state,
        batched=lambda f: batch_map(f, layout),
        walls=walls,
        failures=failures,
    )
    # (steps, padded, ...) -> per member (steps, ...), padded members dropped
    joined = unpad(joined, layout, axis=1)
    members = [{k: v[:, i] for k, v in joined.items()} for i in range(n)]
    failed = {}
    for err in failures:
        if err.member < n:  # padded members repeat the last one
            _name_member(err, param_sets)
            failed[err.member] = err
            members[err.member] = {k: v[: err.step - 1] for k, v in members[err.member].items()}
    metrics = [
        {} if i in failed else spec.metrics(ser, p, sim)
        for i, (ser, p) in enumerate(zip(members, param_sets))
    ]
    info = {"dt": sim.dt, "n_sub": sim.n_sub, "n_steps": sim.n_steps, "n_pre": sim.n_pre}
    info.update(
        grid=sim.grid,
        layout=layout,
        state=state,
        failures=sorted(failed.values(), key=lambda e: e.member),
    )
    return members, metrics, info


def _same_walls(a, b) -> bool:
    """Whether scenes ``a`` and ``b`` have the same wall planes."""
    if len(a.walls) != len(b.walls):
        return False
    return all(
        np.array_equal(np.asarray(u.point), np.asarray(v.point))
        and np.array_equal(np.asarray(u.normal), np.asarray(v.normal))
        for u, v in zip(a.walls, b.walls)
    )


def _name_member(err, param_sets: list[dict]) -> None:
    """Add the member's parameter set to ``err`` (and to its message the
    values of the keys in which the members differ)."""
    p = param_sets[err.member]
    err.params = dict(p)
    varied = [k for k in p if any(q.get(k) != p[k] for q in param_sets)]
    shown = ", ".join(f"{k}={p[k]!r}" for k in varied)
    msg = str(err).replace(f"in member {err.member}", f"in member {err.member} ({shown})")
    err.args = (msg,)

"""Snapshots and checkpoints of a running scene, switched on by a context manager.

    with recording(snapshot_every=50, checkpoint_path="x.h5", checkpoint_every=200,
                   scene="rebound", params=params) as rec:
        result = spec.run(scene, params)
    rec.snapshots, rec.state, rec.events

Inside the block, the scenes' rollouts (:func:`ibmdem_jax.coupling.rollout.run_simulation`,
:func:`ibmdem_jax.scenes.fluid_common.run_fluid`) find the :class:`Recorder`
(a context variable: no scene signature changes) and run each of their phases
(``"approach"``: the prescribed motion, ``"free"``; ``"run"`` for fluid scenes)
through :meth:`Recorder.begin`, which hands the driver a :class:`PhaseHook`.
Chunks then end on multiples of the step counts and the hook

- appends a :class:`~.snapshots.Snapshot` every ``snapshot_every`` steps of the
  run (counted over all phases, from step 0, and at the end of each phase);
- rewrites the run file ``checkpoint_path`` atomically every
  ``checkpoint_every`` steps (and at the end of each phase) with the scene JSON,
  the phase, the steps done in it, the state's leaves, the series and the
  snapshots so far (:func:`~.hdf5.write_run` with ``checkpoint=...``).

A run that stops (:class:`~ibmdem_jax.core.results.SimulationError`: a
non-finite or out-of-bounds state) is written by :meth:`Recorder.write_stopped`:
the last good state as the checkpoint of its phase, the series of the
accepted steps, and the diagnostics record of why it stopped (step, time,
quantity, place).

Resuming (``resume=`` the :func:`~.hdf5.read_run` of a checkpoint; ``ibmdem
resume``): phases before the checkpointed one are skipped (their series come
from the file), the checkpointed phase restarts from the stored leaves in the
tree of a freshly assembled state (:func:`~.state.restore_state`) after its
``phase_done`` steps, with the same chunk length; the result is bit-identical
to the uninterrupted run. Step counts are those of the driver (scenes that
observe every ``k`` steps advance ``k`` steps per driver step).
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import math
import pathlib

import numpy as np

from ..core.validate import check_range

_CURRENT: contextvars.ContextVar = contextvars.ContextVar("ibmdem_recorder", default=None)


def current():
    """The active :class:`Recorder`, or None outside :func:`recording`."""
    return _CURRENT.get()


def _concat(parts: list[dict]) -> dict:
    parts = [p for p in parts if p]
    if not parts:
        return {}
    return {k: np.concatenate([np.asarray(p[k]) for p in parts], 0) for k in parts[0]}


@dataclasses.dataclass
class PhaseRun:
    """One phase as :meth:`Recorder.begin` sets it up: start from ``state`` after
    ``start`` steps (``skip``: the checkpoint had finished it), with ``hook``."""

    name: str
    index: int
    n_steps: int
    offset: int
    state: object
    start: int
    prefix: dict
    skip: bool
    hook: PhaseHook
    events: list


class PhaseHook:
    """The driver hook of one phase (``every``, ``offset``, ``__call__``)."""

    def __init__(self, rec: Recorder, phase: PhaseRun, snap, grid, steps_per_unit: int):
        self.rec, self.phase, self.snap, self.grid = rec, phase, snap, grid
        self.spu = int(steps_per_unit)
        periods = [n for n in (rec.snapshot_every if snap else 0, rec.checkpoint_every) if n > 0]
        self.every = math.gcd(*periods) if periods else 0
        self.offset = phase.offset
        self.last = phase.start
        self.done, self.pieces = phase.start, []

    def snapshot(self, state, units: int):
        from .snapshots import snapshot_of

        t = float(np.asarray(getattr(state, "fluid", state).t))
        s = snapshot_of(self.snap, state, self.grid, units * self.spu, t, self.phase.name)
        self.rec.snapshots.append(s)

    def __call__(self, done: int, state, pieces: list[dict]):
        self.done, self.pieces = done, pieces
        if done == self.last:
            return
        self.last = done
        rec, g = self.rec, self.offset + done
        end = done == self.phase.n_steps
        if self.snap is not None and rec.snapshot_every and (g % rec.snapshot_every == 0 or end):
            self.snapshot(state, g)
        if rec.checkpoint_every and (g % rec.checkpoint_every == 0 or end):
            series = _concat([self.phase.prefix] + list(pieces))
            rec.write_checkpoint(self.phase, done, state, series)


@dataclasses.dataclass
class Recorder:
    """What :func:`recording` collects; see the module doc."""

    snapshot_every: int = 0
    checkpoint_every: int = 0
    checkpoint_path: pathlib.Path | None = None
    scene: str | None = None
    params: dict | None = None
    versions: dict | None = None
    effects: tuple = ()
    resume: dict | None = None
    snapshots: list = dataclasses.field(default_factory=list)
    state: object = None
    done_phases: list = dataclasses.field(default_factory=list)  # (name, series, events, units)
    n_begun: int = 0
    current: PhaseRun | None = None

    @property
    def settings(self) -> dict:
        return {"snapshot_every": self.snapshot_every, "checkpoint_every": self.checkpoint_every}

    @property
    def events(self) -> list:
        """``(phase, step, message)`` of the finished phases."""
        return [(n, *e) for n, _, evs, _ in self.done_phases for e in evs]

    @property
    def phases(self) -> list:
        return [(n, len(next(iter(s.values()))) if s else 0) for n, s, _, _ in self.done_phases]

    def _stored(self, index: int):
        """The checkpoint's series and events of phase ``index`` (resume)."""
        r = self.resume
        cum = 0
        for i, (name, n) in enumerate(r["phases"] or []):
            if i == index:
                series = {k: v[cum : cum + n] for k, v in r["series"].items()}
                events = [tuple(e[1:]) for e in r["events"] if e[0] == name]
                return name, series, events
            cum += n
        raise ValueError(f"the checkpoint holds no phase {index}")

    def begin(
        self,
        name: str,
        n_steps: int,
        state,
        *,
        grid=None,
        radius_max=None,
        steps_per_unit=1,
        events: list | None = None,
    ) -> PhaseRun:
        """Set up the next phase (``n_steps`` driver steps from ``state``)."""
        from .snapshots import make_snapshot_fn

        index, self.n_begun = self.n_begun, self.n_begun + 1
        offset = sum(u for *_, u in self.done_phases)
        events = [] if events is None else events
        start, prefix, skip = 0, {}, False
        ck = self.resume["checkpoint"] if self.resume is not None else None
        if ck is not None and index <= ck["phase_index"]:
            stored, prefix, evs = self._stored(index)
            if stored != name or (index == ck["phase_index"] and ck["phase_steps"] != n_steps):
                raise ValueError(
                    f"the checkpoint's phase {index} is {stored!r} "
                    f"({ck['phase_steps']} steps); the rebuilt run's is {name!r} ({n_steps} steps)"
                )
            events.extend(evs)
            if index < ck["phase_index"]:
                skip, start = True, n_steps
            else:
                from .state import restore_state

                state, start = restore_state(state, self.resume["state"]), int(ck["phase_done"])
        snap = None
        if grid is not None and self.snapshot_every:
            snap = make_snapshot_fn(grid, radius_max)
        ph = PhaseRun(name, index, int(n_steps), offset, state, start, prefix, skip, None, events)
        ph.hook = PhaseHook(self, ph, snap, grid, steps_per_unit)
        if snap is not None and offset == 0 and start == 0 and ck is None:
            ph.hook.snapshot(state, 0)
        self.current = ph
        return ph

    def finish(self, ph: PhaseRun, series: dict, state=None) -> dict:
        """Close ``ph`` with the series of its new steps; returns its whole series."""
        full = _concat([ph.prefix, series])
        self.current = None
        self.done_phases.append((ph.name, full, list(ph.events), ph.n_steps))
        if state is not None:
            self.state = state
        return full

    def write_checkpoint(self, ph: PhaseRun, done: int, state, series: dict):
        from ..scenes.registry import RunResult
        from .hdf5 import write_run

        all_series = _concat([s for _, s, _, _ in self.done_phases] + [series])
        n_now = len(next(iter(series.values()))) if series else 0
        steps = (ph.offset + done) * ph.hook.spu
        write_run(
            self.checkpoint_path,
            self.scene,
            self.params,
            RunResult(metrics={}, steps=steps, series=all_series),
            self.versions,
            effects=self.effects,
            snapshots=self.snapshots,
            state=state,
            events=self.events + [(ph.name, *e) for e in ph.events],
            phases=self.phases + [(ph.name, n_now)],
            checkpoint={
                "phase": ph.name,
                "phase_index": ph.index,
                "phase_done": int(done),
                "phase_steps": ph.n_steps,
            },
            recording=self.settings,
        )

    def write_stopped(self, path, err) -> pathlib.Path:
        """Write the run stopped by ``err`` (a
        :class:`~ibmdem_jax.core.results.SimulationError`) to ``path``: its last
        good state as the checkpoint of the running phase, the accepted steps'
        series and snapshots, and ``err.record()`` as the stop diagnostics."""
        from ..scenes.registry import RunResult
        from .hdf5 import write_run

        ph = self.current
        done_series = [s for _, s, _, _ in self.done_phases]
        if ph is None:
            series = dict(err.series or {})
            all_series, phases, events = _concat(done_series + [series]), None, self.events
            steps = int(err.step) - 1
            ck = {"phase": None, "phase_index": -1, "phase_done": 0, "phase_steps": 0}
        else:
            series = _concat([ph.prefix] + list(ph.hook.pieces))
            all_series = _concat(done_series + [series])
            n_now = len(next(iter(series.values()))) if series else 0
            phases = self.phases + [(ph.name, n_now)]
            events = self.events + [(ph.name, *e) for e in ph.events]
            steps = (ph.offset + ph.hook.done) * ph.hook.spu
            ck = {
                "phase": ph.name,
                "phase_index": ph.index,
                "phase_done": int(ph.hook.done),
                "phase_steps": ph.n_steps,
            }
        return write_run(
            path,
            self.scene,
            self.params or {},
            RunResult(metrics={}, steps=steps, series=all_series),
            self.versions,
            effects=self.effects,
            snapshots=self.snapshots,
            state=err.last_good_state,
            events=events,
            phases=phases,
            checkpoint=ck,
            recording=self.settings,
            stopped=err.record(),
        )


@contextlib.contextmanager
def recording(
    snapshot_every: int = 0,
    checkpoint_path=None,
    checkpoint_every: int = 0,
    *,
    scene: str | None = None,
    params: dict | None = None,
    versions: dict | None = None,
    effects=(),
    resume: dict | None = None,
):
    """Record snapshots and write checkpoints of the runs inside the block (module doc).

    ``checkpoint_every > 0`` needs ``checkpoint_path``, ``scene`` and ``params``;
    a run file marked "no checkpoint yet" is written there at once (unless
    resuming), so a run killed before its first checkpoint says so on resume.
    """
    for field, n in (("snapshot_every", snapshot_every), ("checkpoint_every", checkpoint_every)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ValueError(f"{field} = {n!r} must be an integer number of steps >= 0")
        check_range(field, int(n), 0, None)
    if checkpoint_every and (checkpoint_path is None or scene is None or params is None):
        raise ValueError(
            f"checkpoint_every = {checkpoint_every} needs checkpoint_path, scene and params"
        )
    rec = Recorder(
        int(snapshot_every),
        int(checkpoint_every),
        None if checkpoint_path is None else pathlib.Path(checkpoint_path),
        scene,
        params,
        versions,
        tuple(effects),
        resume,
    )
    if resume is not None:
        rec.snapshots = list(resume["snapshots"])
    elif checkpoint_every:
        from ..scenes.registry import RunResult
        from .hdf5 import write_run

        write_run(
            rec.checkpoint_path,
            scene,
            params,
            RunResult(metrics={}, steps=0),
            versions,
            effects=rec.effects,
            checkpoint={"phase": None, "phase_index": -1, "phase_done": 0, "phase_steps": 0},
            recording=rec.settings,
        )
    token = _CURRENT.set(rec)
    try:
        yield rec
    finally:
        _CURRENT.reset(token)

"""Single runs: :func:`run` returns a :class:`Result`; :func:`load` reads one back.

``ib.run(scene, **overrides)`` and ``ibmdem run SCENE --set KEY=VALUE`` are one
code path (:func:`run_overrides`): the scene is looked up
(:func:`~ibmdem_jax.scenes.registry.get`), the overrides resolved against its
defaults (a string is parsed as ``--set`` text, any other value type-checked,
both range-checked by :class:`~ibmdem_jax.scenes.registry.Param`), the scene
built and run, the run timed. Files are written by
:func:`ibmdem_jax.io.hdf5.write_run` and read by
:func:`ibmdem_jax.io.hdf5.read_run`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import pathlib
import platform
import time
from importlib import metadata
from typing import Any

import numpy as np

from .files import decode_params, decode_value, read_extras, sweep_kind

#: Packages whose versions a run records.
PACKAGES = ("ibmdem_jax", "jax", "jaxlib", "equinox", "diffrax", "optax", "numpy", "h5py")


def versions() -> dict:
    """Python and package versions (None for a package that is not installed)."""
    out = {"python": platform.python_version()}
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def device() -> str:
    """The first JAX device, ``platform:kind`` (e.g. ``cpu:cpu``)."""
    import jax

    d = jax.devices()[0]
    return f"{d.platform}:{getattr(d, 'device_kind', '')}"


def get_spec(name: str):
    """The registered :class:`~ibmdem_jax.scenes.registry.SceneSpec` called ``name``."""
    from ..scenes import registry

    try:
        return registry.get(name)
    except (KeyError, TypeError):
        names = [s.name for s in registry.all_specs()]
        raise ValueError(f"unknown scene {name!r}; choose one of {names}") from None


def resolve(spec, overrides: dict) -> dict:
    """``spec``'s defaults updated by ``overrides`` (strings parsed, other values
    type-checked, all validated); ``ValueError`` names an unknown key and the
    valid ones."""
    from ..scenes import registry

    try:
        return spec.resolve(overrides)
    except registry.UnknownParameter as err:
        valid = ", ".join(p.name for p in spec.params)
        raise ValueError(
            f"unknown parameter {err.args[0]!r} for scene {spec.name!r}; valid keys: {valid}"
        ) from None


@dataclasses.dataclass(repr=False)
class Result:
    """One scene run.

    Attributes:
        scene: the scene name.
        params: the resolved parameters (SI units).
        metrics: scalar summary metrics (the scene's module docs define them).
        series: name -> array ``(n_records, ...)``; ``"t"`` is time [s].
        fields: final fields on the grid, name -> array (may be empty).
        state: the final state pytree (None where the scene keeps none; after
            :func:`load` a dict key-path -> array, or None).
        effects: the sorted effect names the run composed.
        snapshots: :class:`~ibmdem_jax.io.snapshots.Snapshot` list (empty
            unless snapshots were recorded).
        steps: outer time steps taken.
        wall_s: wall time of the rollout [s] (None after :func:`load`).
        attrs: grid attributes (spacing [m], bc, dt [s], substeps, ...).
        versions: Python and package versions of the run.
        device: the JAX device it ran on (None when unknown).
        figures: the scene's own figures, name -> ``draw(path)``.
        events: the driver's recoveries, ``(step, message)`` (e.g. a
            neighbour-list reallocation).
        phases: per phase of the rollout (prescribed approach, free motion)
            its name and record count, as the run file stores them.
        recording: the snapshot and checkpoint settings of the run.
        stopped: for a run that stopped on a non-finite or out-of-bounds
            state (its file holds the last good state), why: ``{message,
            code, step, time, quantity, place, value, limit, member}``;
            None for a run that finished.
    """

    scene: str
    params: dict
    metrics: dict
    series: dict = dataclasses.field(default_factory=dict)
    fields: dict = dataclasses.field(default_factory=dict)
    state: Any = None
    effects: tuple = ()
    snapshots: list = dataclasses.field(default_factory=list)
    steps: int = 0
    wall_s: float | None = None
    attrs: dict = dataclasses.field(default_factory=dict)
    versions: dict = dataclasses.field(default_factory=dict)
    device: str | None = None
    figures: dict = dataclasses.field(default_factory=dict)
    events: list = dataclasses.field(default_factory=list)
    phases: Any = None
    recording: dict = dataclasses.field(default_factory=dict)
    stopped: dict | None = None

    @classmethod
    def from_run(cls, scene: str, params: dict, rr, wall_s, effects, rec=None, **kw) -> Result:
        """From a scene's :class:`~ibmdem_jax.scenes.registry.RunResult` (and the
        :class:`~ibmdem_jax.io.recording.Recorder` it ran under: its
        snapshots, final state, events and phases)."""
        if rec is not None:
            kw.update(
                snapshots=list(rec.snapshots),
                events=list(rec.events),
                phases=rec.phases,
                recording=dict(rec.settings),
            )
            if rec.state is not None:
                kw["state"] = rec.state
        kw.setdefault("state", getattr(rr, "state", None))
        kw.setdefault("snapshots", list(getattr(rr, "snapshots", None) or ()))
        return cls(
            scene=scene,
            params=dict(params),
            metrics=dict(rr.metrics),
            series={k: np.asarray(v) for k, v in rr.series.items()},
            fields={k: np.asarray(v) for k, v in rr.fields.items()},
            effects=tuple(effects),
            steps=int(rr.steps),
            wall_s=wall_s,
            attrs=dict(rr.attrs),
            figures=dict(rr.figures),
            **kw,
        )

    @classmethod
    def from_file(cls, data: dict, extras: dict | None = None) -> Result:
        """From :func:`~ibmdem_jax.io.hdf5.read_run`'s dict (``extras``: what
        :func:`.files.read_extras` found in the file that the dict lacks)."""
        extras = extras or {}
        scene = str(decode_value(data["scene"]))
        return cls(
            scene=scene,
            params=decode_params(scene, data["params"]),
            metrics={k: decode_value(v) for k, v in data["metrics"].items()},
            series={k: np.asarray(v) for k, v in data.get("series", {}).items()},
            fields={k: np.asarray(v) for k, v in data.get("fields", {}).items()},
            state=data.get("state"),
            effects=tuple(data.get("effects") or extras.get("effects", ())),
            snapshots=list(data.get("snapshots") or ()),
            steps=int(data["steps"]),
            attrs=dict(data.get("attrs") or extras.get("attrs", {})),
            versions=dict(data.get("versions") or extras.get("versions", {})),
            events=list(data.get("events") or ()),
            phases=data.get("phases"),
            recording=dict(data.get("recording") or {}),
            stopped=data.get("stopped"),
        )

    def summary(self) -> dict:
        """The JSON summary (:func:`ibmdem_jax.io.summary.summary_dict`), as
        ``ibmdem run --summary`` writes it."""
        from ..io.summary import summary_dict

        return summary_dict(
            self.scene,
            self.params,
            self,
            self.wall_s,
            effects=self.effects,
            device=self.device,
            versions=self.versions,
        )

    def save(self, path) -> pathlib.Path:
        """Write the run file (:func:`ibmdem_jax.io.hdf5.write_run`, atomically)
        to ``path``, with the XDMF sidecar ``path.xmf`` when it holds snapshots."""
        from ..io.hdf5 import write_run

        return pathlib.Path(
            write_run(
                pathlib.Path(path),
                self.scene,
                self.params,
                self,
                self.versions,
                effects=self.effects,
                snapshots=self.snapshots,
                state=self.state,
                events=self.events,
                phases=self.phases,
                recording=self.recording or None,
                stopped=self.stopped,
            )
        )

    def plot(self, out=None) -> list[pathlib.Path]:
        """The figures that suit the scene (:func:`ibmdem_jax.plots.plot_run`),
        written to the folder ``out`` (default: the working directory);
        returns their paths."""
        from ..plots import plot_run

        return [pathlib.Path(p) for p in plot_run(self, "." if out is None else out)]

    def __repr__(self) -> str:
        wall = "?" if self.wall_s is None else f"{self.wall_s:.3g} s"
        lines = [f"Result({self.scene!r}, steps={self.steps}, wall={wall})"]
        shown = [(k, v) for k, v in self.metrics.items() if _is_scalar(v)]
        for k, v in shown[:10]:
            lines.append(f"  {k:>24s} = {_fmt(v)}")
        if len(shown) > 10:
            lines.append(f"  ... {len(shown) - 10} more metrics")
        if self.series:
            lines.append(f"  series: {', '.join(self.series)}")
        if self.fields:
            lines.append(f"  fields: {', '.join(self.fields)}")
        return "\n".join(lines)


def _is_scalar(v) -> bool:
    return v is None or isinstance(v, (bool, int, float, str, np.generic))


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)) and not isinstance(v, bool):
        return f"{float(v):.6g}"
    return str(v)


@contextlib.contextmanager
def stop_written(path):
    """Around a :func:`~ibmdem_jax.io.recording.recording` block (whose
    recorder the block appends to the yielded list): a
    :class:`~ibmdem_jax.core.results.SimulationError` inside writes the
    stopped run (last good state, why it stopped) to the run file ``path``
    (when not None) and is raised again, its message naming the file."""
    from ..core.results import SimulationError

    recs: list = []
    try:
        yield recs
    except SimulationError as err:
        if path is not None and recs:
            recs[-1].write_stopped(path, err)
            err.path = str(path)
            err.args = (f"{err}; the last good state and the stop diagnostics are in {path}",)
        raise


def run_resolved(
    spec,
    params: dict,
    *,
    progress: bool = False,
    snapshot_every: int = 0,
    checkpoint=None,
    checkpoint_every: int = 0,
) -> Result:
    """Build and run ``spec`` with resolved ``params`` under a
    :func:`~ibmdem_jax.io.recording.recording` (snapshots every
    ``snapshot_every`` steps; the run file ``checkpoint`` rewritten atomically
    every ``checkpoint_every`` steps); the rollout is timed."""
    from ..io.recording import recording

    if checkpoint_every and checkpoint is None:
        raise ValueError(
            f"checkpoint_every = {checkpoint_every} needs checkpoint = the run file's path"
        )
    scene = spec.build(params)
    if spec.effects is None and hasattr(scene, "effects"):
        effects = tuple(sorted(scene.effects.names))
    else:
        effects = spec.effect_names(params)
    vers = versions()
    t0 = time.perf_counter()
    with (
        stop_written(checkpoint) as rec_of,
        recording(
            snapshot_every=snapshot_every,
            checkpoint_path=checkpoint if checkpoint_every else None,
            checkpoint_every=checkpoint_every,
            scene=spec.name,
            params=params,
            versions=vers,
            effects=effects,
        ) as rec,
    ):
        rec_of.append(rec)
        rr = spec.run(scene, params, progress=progress)
    wall = time.perf_counter() - t0
    return Result.from_run(
        spec.name, params, rr, wall, effects, rec=rec, versions=vers, device=device()
    )


def run_overrides(scene: str, overrides: dict, *, progress: bool = False, **record) -> Result:
    """:func:`run` with the overrides as a dict (the CLI passes ``--set`` strings);
    ``record``: :func:`run_resolved`'s snapshot and checkpoint settings."""
    spec = get_spec(scene)
    return run_resolved(spec, resolve(spec, overrides), progress=progress, **record)


def run(
    scene: str,
    *,
    progress: bool = False,
    snapshot_every: int = 0,
    checkpoint=None,
    checkpoint_every: int = 0,
    **overrides,
) -> Result:
    """Run the registered ``scene`` with keyword ``overrides`` of its parameters.

    Args:
        scene: a scene name (:func:`ibmdem_jax.scenes` lists them).
        progress: show a progress bar.
        snapshot_every: store field snapshots (cell-centred velocity,
            pressure, solid fraction, particles) every N steps (0: none);
            ``Result.save`` writes them with an XDMF sidecar for ParaView.
        checkpoint, checkpoint_every: rewrite the run file ``checkpoint``
            atomically every N steps, so that :func:`resume` continues the
            run from its last checkpoint after a crash or a kill.
        **overrides: parameter values (SI units); a string is parsed as
            ``--set KEY=VALUE`` text would be.

    Returns:
        a :class:`Result`.

    Raises:
        ValueError: an unknown scene or parameter, a value of the wrong type
            or out of range (naming it and what is allowed).
        ibmdem_jax.core.results.SimulationError: the run stopped on a
            non-finite or out-of-bounds state (it names the step, time,
            quantity and place; with ``checkpoint`` the run file then holds
            the last good state and the stop diagnostics, ``load`` reads them).
    """
    return run_overrides(
        scene,
        overrides,
        progress=progress,
        snapshot_every=snapshot_every,
        checkpoint=checkpoint,
        checkpoint_every=checkpoint_every,
    )


def resume(path, *, progress: bool = False) -> Result:
    """Continue the checkpointed run file ``path`` (:mod:`ibmdem_jax.io.resume`)
    from its last complete checkpoint; the finished run is bit-identical to an
    uninterrupted one on the same machine and dtype. ``Result.save(path)``
    then writes the finished run over the checkpoint."""
    from ..io.resume import resume_run

    vers = versions()
    spec, params, rr, wall, rec = resume_run(path, progress=progress, versions=vers)
    effects = spec.effect_names(params)
    return Result.from_run(
        spec.name, params, rr, wall, effects, rec=rec, versions=vers, device=device()
    )


def load(path):
    """A :class:`Result` from a run file, or a
    :class:`~ibmdem_jax.api.sweep.SweepResult` from a sweep file."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no run file at {str(path)!r}")
    if sweep_kind(path):
        from .sweep import SweepResult

        return SweepResult.load(path)
    from ..io.hdf5 import read_run

    return Result.from_file(read_run(path), read_extras(path))

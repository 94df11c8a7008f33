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

import dataclasses
import inspect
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

    @classmethod
    def from_run(cls, scene: str, params: dict, rr, wall_s, effects, **kw) -> Result:
        """From a scene's :class:`~ibmdem_jax.scenes.registry.RunResult`."""
        return cls(
            scene=scene,
            params=dict(params),
            metrics=dict(rr.metrics),
            series={k: np.asarray(v) for k, v in rr.series.items()},
            fields={k: np.asarray(v) for k, v in rr.fields.items()},
            state=getattr(rr, "state", None),
            effects=tuple(effects),
            snapshots=list(getattr(rr, "snapshots", None) or ()),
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
        """Write the run file (:func:`ibmdem_jax.io.hdf5.write_run`) to ``path``."""
        from ..io.hdf5 import write_run

        path = pathlib.Path(path)
        accepted = inspect.signature(write_run).parameters
        extra = {"effects": self.effects, "snapshots": self.snapshots, "state": self.state}
        extra = {k: v for k, v in extra.items() if k in accepted}
        out = write_run(path, self.scene, self.params, self, self.versions, **extra)
        return pathlib.Path(out) if out is not None else path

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


def run_resolved(spec, params: dict, *, progress: bool = False) -> Result:
    """Build and run ``spec`` with resolved ``params``; the rollout is timed."""
    scene = spec.build(params)
    if spec.effects is None and hasattr(scene, "effects"):
        effects = tuple(sorted(scene.effects.names))
    else:
        effects = spec.effect_names(params)
    t0 = time.perf_counter()
    rr = spec.run(scene, params, progress=progress)
    wall = time.perf_counter() - t0
    return Result.from_run(
        spec.name, params, rr, wall, effects, versions=versions(), device=device()
    )


def run_overrides(scene: str, overrides: dict, *, progress: bool = False) -> Result:
    """:func:`run` with the overrides as a dict (the CLI passes ``--set`` strings)."""
    spec = get_spec(scene)
    return run_resolved(spec, resolve(spec, overrides), progress=progress)


def run(scene: str, *, progress: bool = False, **overrides) -> Result:
    """Run the registered ``scene`` with keyword ``overrides`` of its parameters.

    Args:
        scene: a scene name (:func:`ibmdem_jax.scenes` lists them).
        progress: show a progress bar.
        **overrides: parameter values (SI units); a string is parsed as
            ``--set KEY=VALUE`` text would be.

    Returns:
        a :class:`Result`.

    Raises:
        ValueError: an unknown scene or parameter, a value of the wrong type
            or out of range (naming it and what is allowed).
        ibmdem_jax.core.results.SimulationError: the run stopped on a
            non-finite state.
    """
    return run_overrides(scene, overrides, progress=progress)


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

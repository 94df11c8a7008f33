"""HDF5 run files (h5py), format version 2.

Layout::

    /                attrs: format="ibmdem_jax-run", format_version=2, kind="run",
                            scene, scene_json ({"scene": name, "params": resolved
                            params}, JSON), steps, complete (False in a checkpoint),
                            created, effects_json, versions_json, recording_json
                            ({"snapshot_every", "checkpoint_every"}), version_<pkg>
    /params          attrs: every resolved scene parameter (SI units)
    /metrics         attrs: summary metrics (also as root attr metrics_json, typed)
    /series/<name>   datasets (n_records, ...); "t" is time [s]; attr phases_json:
                     [[phase, n_records], ...] in run order
    /fields/<name>   final fields on the grid, attrs: offset (staggering)
    /grid            attrs: spacing, bc, dt, ...
    /diagnostics     attrs: events_json ([[phase, step, message], ...]: the
                     driver's recoveries, e.g. neighbour-list reallocations);
                     stopped_json (a run stopped on a non-finite or
                     out-of-bounds state: {message, code, step, time [s],
                     quantity, place, value, limit, member}; the file then
                     holds the last good state as a checkpoint)
    /snapshots/NNNNNN  field snapshots (:mod:`.snapshots`; XDMF sidecar :mod:`.xdmf`)
    /state/<path>    the state's leaves, named by ``jax.tree_util.keystr`` path
                     (:mod:`.state`): the final state of a complete run, the
                     checkpointed state of an unfinished one (attrs phase,
                     phase_index, phase_done, phase_steps)

Every write is atomic: ``x.h5.tmp`` in the same folder, flushed and fsynced,
then ``os.replace`` (a run killed while writing keeps its previous file). Files
are read as data only (JSON and datasets; nothing is unpickled or evaluated).
Version 1 files (no ``scene_json``, no snapshots or state) are read too.
"""

from __future__ import annotations

import datetime
import json
import os
import pathlib

import h5py
import numpy as np

from .snapshots import read_snapshots, write_snapshots
from .state import read_state, write_state

FORMAT = "ibmdem_jax-run"
FORMAT_VERSION = 2


def _attr(value):
    if isinstance(value, (str, int, float, bool, np.integer, np.floating, np.bool_)):
        return value
    if isinstance(value, (tuple, list)) and all(isinstance(v, (int, float)) for v in value):
        return np.asarray(value)
    return json.dumps(value, default=_json_default)


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    try:
        return x.item()
    except AttributeError:
        return str(x)


def _dumps(value) -> str:
    return json.dumps(value, default=_json_default)


def attr_value(value):
    """An HDF5 attribute as a plain Python value."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return tuple(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def scene_json(scene_name: str, params: dict) -> str:
    return _dumps({"scene": scene_name, "params": params})


def _write_body(f, scene_name, params, result, versions, effects, snapshots, state, events):
    f.attrs["scene"] = scene_name
    f.attrs["scene_json"] = scene_json(scene_name, params)
    f.attrs["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat()
    f.attrs["steps"] = int(result.steps)
    f.attrs["effects_json"] = _dumps(list(effects))
    f.attrs["versions_json"] = _dumps(dict(versions or {}))
    f.attrs["metrics_json"] = _dumps(result.metrics)
    for k, v in (versions or {}).items():
        f.attrs[f"version_{k}"] = str(v)
    g = f.create_group("params")
    for k, v in params.items():
        g.attrs[k] = _attr(v)
    g = f.create_group("metrics")
    for k, v in result.metrics.items():
        g.attrs[k] = _attr(v)
    g = f.create_group("series")
    for k, v in result.series.items():
        g.create_dataset(k, data=np.asarray(v), compression="gzip", compression_opts=4)
    g = f.create_group("fields")
    for k, v in result.fields.items():
        ds = g.create_dataset(k, data=np.asarray(v), compression="gzip", compression_opts=4)
        off = result.attrs.get(f"offset_{k}")
        if off is not None:
            ds.attrs["offset"] = np.asarray(off, float)
    g = f.create_group("grid")
    for k, v in result.attrs.items():
        if not k.startswith("offset_"):
            g.attrs[k] = _attr(v)
    f.create_group("diagnostics").attrs["events_json"] = _dumps([list(e) for e in events])
    write_snapshots(f, snapshots)
    if state is not None:
        write_state(f.create_group("state"), state)


def atomic_h5(path, fill) -> pathlib.Path:
    """Write ``fill(h5py.File)`` to ``path`` atomically (module doc)."""
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        fill(f)
        f.flush()
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    return path


def write_run(
    path,
    scene_name: str,
    params: dict,
    result,
    versions: dict | None = None,
    *,
    effects=(),
    snapshots=(),
    state=None,
    events=(),
    phases=None,
    checkpoint: dict | None = None,
    recording: dict | None = None,
    xdmf: bool = True,
    stopped: dict | None = None,
) -> pathlib.Path:
    """Write one run (a :class:`~ibmdem_jax.scenes.registry.RunResult`) to ``path``.

    Args:
        effects: the effect names the run composed.
        snapshots: :class:`~.snapshots.Snapshot` list (also described by the
            XDMF sidecar ``x.xmf`` when non-empty and ``xdmf``).
        state: the final state (a pytree, or a dict path -> array).
        events: ``(phase, step, message)`` diagnostics.
        phases: ``[(phase, n_records), ...]`` splitting the series by phase.
        checkpoint: for an unfinished run, ``{"phase", "phase_index",
            "phase_done", "phase_steps"}`` of ``state``; the file is then marked
            ``complete = False`` and ``ibmdem resume`` continues it.
        recording: the recording settings (``snapshot_every``, ``checkpoint_every``).
        stopped: why the run stopped early
            (:meth:`~ibmdem_jax.core.results.SimulationError.record`), or None.

    Returns the path. The write is atomic.
    """

    def fill(f):
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["kind"] = "run"
        f.attrs["complete"] = checkpoint is None
        f.attrs["recording_json"] = _dumps(dict(recording or {}))
        _write_body(f, scene_name, params, result, versions, effects, snapshots, state, events)
        if stopped is not None:
            f["diagnostics"].attrs["stopped_json"] = _dumps(stopped)
        if phases is not None:
            f["series"].attrs["phases_json"] = _dumps([list(p) for p in phases])
        if checkpoint is not None:
            f.attrs["checkpoint_json"] = _dumps(checkpoint)
            if "state" in f:
                f["state"].attrs.update({k: _attr(v) for k, v in checkpoint.items()})

    out = atomic_h5(path, fill)
    if xdmf and len(snapshots):
        from .xdmf import write_xdmf

        write_xdmf(out)
    return out


def _tuples(params: dict) -> dict:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}


def _loads(f, key, default):
    raw = f.attrs.get(key)
    return default if raw is None else json.loads(attr_value(raw))


def read_run(path) -> dict:
    """Read a run file (version 1 or 2) back into plain dicts and arrays.

    Keys: ``format_version, scene, steps, params, metrics, series, fields,
    attrs, effects, versions, snapshots, state, kind, complete, checkpoint,
    events, phases, recording, stopped``. Raises ValueError for a file that is not a run file.
    """
    path = pathlib.Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise ValueError(f"{path} is not a readable HDF5 run file ({err})") from None
    with f:
        if attr_value(f.attrs.get("format")) != FORMAT:
            raise ValueError(f"{path} is not an ibmdem_jax run file (format attr missing)")
        version = int(f.attrs.get("format_version", 1))
        out = {"format_version": version, "kind": attr_value(f.attrs.get("kind", "run"))}
        out["scene"] = attr_value(f.attrs["scene"])
        out["steps"] = int(f.attrs["steps"])
        if version >= 2:
            out["params"] = _tuples(json.loads(attr_value(f.attrs["scene_json"]))["params"])
            out["metrics"] = _loads(f, "metrics_json", {})
        else:
            out["params"] = {k: attr_value(v) for k, v in f["params"].attrs.items()}
            out["metrics"] = {k: attr_value(v) for k, v in f["metrics"].attrs.items()}
        out["series"] = {k: f["series"][k][()] for k in f["series"]}
        out["fields"] = {k: f["fields"][k][()] for k in f.get("fields", {})}
        out["attrs"] = {k: attr_value(v) for k, v in f["grid"].attrs.items()} if "grid" in f else {}
        out["effects"] = tuple(_loads(f, "effects_json", []))
        out["versions"] = _loads(f, "versions_json", None) or {
            k[len("version_") :]: attr_value(v)
            for k, v in f.attrs.items()
            if k.startswith("version_")
        }
        out["snapshots"] = read_snapshots(f)
        out["state"] = read_state(f["state"]) if "state" in f else None
        out["complete"] = bool(f.attrs.get("complete", True))
        out["checkpoint"] = _loads(f, "checkpoint_json", None)
        out["recording"] = _loads(f, "recording_json", {})
        diag = f.get("diagnostics")
        events = json.loads(attr_value(diag.attrs["events_json"])) if diag is not None else []
        out["events"] = [tuple(e) for e in events]
        raw = diag.attrs.get("stopped_json") if diag is not None else None
        out["stopped"] = None if raw is None else json.loads(attr_value(raw))
        phases = f["series"].attrs.get("phases_json")
        out["phases"] = (
            None if phases is None else [tuple(p) for p in json.loads(attr_value(phases))]
        )
    return out

"""Resume a checkpointed run file (``ibmdem resume FILE.h5``).

:func:`load_checkpoint` reads the file and refuses, with a ValueError naming
the file, one that is not a run file, a finished run and a run stopped
before its first checkpoint. :func:`resume_run` rebuilds the scene from the
stored parameters (``scene_json``), assembles the simulation the same way and
runs the scene under :func:`~.recording.recording` with ``resume=`` the
checkpoint: completed phases are skipped, the checkpointed one continues from
its stored state (:mod:`.recording`), and the checkpoints go on into the same
file. The caller writes the finished run over it (:func:`finish_file`).
"""

from __future__ import annotations

import pathlib
import time

from .hdf5 import read_run, write_run
from .recording import recording


def load_checkpoint(path) -> dict:
    """:func:`~.hdf5.read_run` of a resumable file (module doc)."""
    path = pathlib.Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such run file")
    data = read_run(path)
    if data["kind"] != "run":
        raise ValueError(f"{path} holds a {data['kind']}, not a single run; nothing to resume")
    if data["complete"]:
        raise ValueError(f"{path} holds a finished run ({data['steps']} steps); nothing to resume")
    ck = data["checkpoint"] or {}
    if ck.get("phase") is None or data["state"] is None:
        sets = " ".join(f"--set {k}={_text(v)}" for k, v in data["params"].items())
        every = data["recording"].get("checkpoint_every", 0)
        raise ValueError(
            f"{path} holds no checkpoint yet: the run stopped before its first checkpoint "
            f"(every {every} steps); start it again with: ibmdem run {data['scene']} {sets} "
            f"--checkpoint-every {every} --out {path}"
        )
    return data


def _text(v) -> str:
    if isinstance(v, tuple):
        return ",".join(repr(x) for x in v)
    return str(v)


def resume_run(path, *, progress: bool = True, versions: dict | None = None):
    """Continue the run of ``path``. Returns ``(spec, params, result, wall_s, rec)``."""
    from ..scenes import registry

    data = load_checkpoint(path)
    try:
        spec = registry.get(data["scene"])
    except KeyError:
        raise ValueError(f"{path}: unknown scene {data['scene']!r}") from None
    params = spec.resolve(**data["params"])
    scene = spec.build(params)
    settings = data["recording"]
    from ..api.result import stop_written

    t0 = time.perf_counter()
    with (
        stop_written(path) as rec_of,
        recording(
            snapshot_every=int(settings.get("snapshot_every", 0)),
            checkpoint_every=int(settings.get("checkpoint_every", 0)),
            checkpoint_path=path,
            scene=spec.name,
            params=params,
            versions=versions if versions is not None else data["versions"],
            effects=data["effects"],
            resume=data,
        ) as rec,
    ):
        rec_of.append(rec)
        result = spec.run(scene, params, progress=progress)
    return spec, params, result, time.perf_counter() - t0, rec


def finish_file(path, spec, params, result, rec, versions=None) -> pathlib.Path:
    """Write the finished run of a :func:`~.recording.recording` block to ``path``."""
    return write_run(
        path,
        spec.name,
        params,
        result,
        versions,
        effects=spec.effect_names(params),
        snapshots=rec.snapshots,
        state=rec.state,
        events=rec.events,
        phases=rec.phases,
        recording=rec.settings,
    )

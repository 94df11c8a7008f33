"""JSON run summaries (the ``--summary`` file of the CLI and the jobs)."""

from __future__ import annotations

import json
import pathlib

import numpy as np

#: Scalar series longer than this stay in the HDF5 file only.
MAX_SUMMARY_RECORDS = 20000


def summary_dict(scene: str, params: dict, result, wall_s: float, **extra) -> dict:
    """Scene name, resolved parameters, metrics, ``steps``, ``wall_s`` and the
    scalar time series (one value per record, up to ``MAX_SUMMARY_RECORDS``)."""
    series = {}
    for k, v in result.series.items():
        arr = np.asarray(v)
        if arr.ndim == 1 and arr.shape[0] <= MAX_SUMMARY_RECORDS:
            series[k] = arr.tolist()
    out = {
        "scene": scene,
        "params": params,
        "metrics": result.metrics,
        "steps": result.steps,
        "wall_s": wall_s,
        "series": series,
    }
    out.update(extra)
    return out


def _default(x):
    try:
        return x.item()
    except AttributeError:
        return str(x)


def write_summary(path, summary: dict) -> pathlib.Path:
    path = pathlib.Path(path)
    path.write_text(json.dumps(summary, indent=2, default=_default))
    return path


def write_outputs(
    folder, tag: str, scene: str, params: dict, result, wall_s: float, versions, effects=()
):
    """``<tag>.h5`` and ``<tag>.json`` in ``folder`` for one run (``effects``:
    the effect names the run composed, listed in the summary)."""
    from .hdf5 import write_run

    folder = pathlib.Path(folder)
    write_run(folder / f"{tag}.h5", scene, params, result, versions)
    summary = summary_dict(scene, params, result, wall_s, effects=list(effects))
    write_summary(folder / f"{tag}.json", summary)

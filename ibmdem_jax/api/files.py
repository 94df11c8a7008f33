"""Reading run files back into typed Python values, and sweep files.

Run files are written and read by :mod:`ibmdem_jax.io.hdf5`; this module only
turns the HDF5 attribute values back into the types the API hands out
(Python scalars, tuples for tuple parameters, None for JSON ``null``) and reads
the few attributes an older reader leaves out (grid attributes, versions).
Everything is read as data (HDF5 attributes, datasets and JSON), never
unpickled or evaluated.

A sweep file holds one run file per member::

    /                   attrs: format="ibmdem_jax-sweep", kind="sweep",
                        format_version, scene, swept (JSON list), info (JSON)
    /members/000000     a run file's layout (root attrs and groups), one per member
"""

from __future__ import annotations

import json
import pathlib
import tempfile

import h5py
import numpy as np

SWEEP_FORMAT = "ibmdem_jax-sweep"
SWEEP_FORMAT_VERSION = 1
_JSON_START = ("null", "true", "false", "[", "{", '"')


def decode_value(v):
    """An HDF5 attribute value as a plain Python value: NumPy scalars as Python
    scalars, bytes as str, JSON-encoded values (``null``, lists, dicts) decoded."""
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, str) and v.startswith(_JSON_START):
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v


def decode_params(scene: str, raw: dict) -> dict:
    """Parameters read from a file, typed as the scene resolves them (tuple
    parameters as tuples of floats); keys the scene no longer defines are
    kept as read."""
    from ..scenes import registry

    try:
        spec = registry.get(scene)
    except KeyError:
        spec = None
    kinds = {p.name: p.kind for p in spec.params} if spec is not None else {}
    out = {}
    for k, v in raw.items():
        kind = kinds.get(k)
        v = decode_value(v)
        if kind is tuple and v is not None:
            v = tuple(float(x) for x in np.atleast_1d(v))
        elif kind in (int, float, bool) and v is not None:
            v = kind(v)
        elif kind is str and v is not None:
            v = str(v)
        out[k] = v
    return out


def read_extras(path) -> dict:
    """``attrs`` (the ``/grid`` group), ``versions`` (root ``version_*``
    attributes) and ``effects`` (a root attribute) of a run file."""
    out = {}
    with h5py.File(path, "r") as f:
        if "grid" in f:
            out["attrs"] = {k: _array_or_value(v) for k, v in f["grid"].attrs.items()}
        out["versions"] = {
            k[len("version_") :]: decode_value(v)
            for k, v in f.attrs.items()
            if k.startswith("version_")
        }
        if "effects" in f.attrs:
            eff = decode_value(f.attrs["effects"])
            out["effects"] = tuple(eff) if not isinstance(eff, str) else tuple(eff.split(","))
    return out


def _array_or_value(v):
    return np.asarray(v) if isinstance(v, np.ndarray) else decode_value(v)


def sweep_kind(path) -> bool:
    """True for a sweep file (root attribute ``kind = "sweep"``)."""
    with h5py.File(path, "r") as f:
        return decode_value(f.attrs.get("kind", "run")) == "sweep"


def write_sweep(path, scene: str, swept: tuple, info: dict, members: list) -> pathlib.Path:
    """Write a sweep file: each member's run file (``member.save``) copied
    under ``/members/<index>``."""
    path = pathlib.Path(path)
    with tempfile.TemporaryDirectory() as tmp, h5py.File(path, "w") as f:
        f.attrs["format"] = SWEEP_FORMAT
        f.attrs["format_version"] = SWEEP_FORMAT_VERSION
        f.attrs["kind"] = "sweep"
        f.attrs["scene"] = scene
        f.attrs["swept"] = json.dumps(list(swept))
        f.attrs["info"] = json.dumps(info, default=_json_default)
        group = f.create_group("members")
        for i, member in enumerate(members):
            one = member.save(pathlib.Path(tmp) / f"{i:06d}.h5")
            with h5py.File(one, "r") as src:
                dst = group.create_group(f"{i:06d}")
                for k, v in src.attrs.items():
                    dst.attrs[k] = v
                for name in src:
                    src.copy(src[name], dst, name=name)
    return path


def read_sweep(path):
    """``(scene, swept, info, paths, tmp)``: the members are extracted as run
    files ``paths`` into the temporary folder ``tmp`` (a
    ``tempfile.TemporaryDirectory`` the caller cleans up), to be read by
    :func:`ibmdem_jax.io.hdf5.read_run`."""
    tmp = tempfile.TemporaryDirectory()
    paths = []
    with h5py.File(path, "r") as f:
        if decode_value(f.attrs.get("format", "")) != SWEEP_FORMAT:
            raise ValueError(f"{str(path)!r} is not a sweep file (format {SWEEP_FORMAT!r})")
        scene = str(decode_value(f.attrs["scene"]))
        swept = tuple(json.loads(f.attrs["swept"]))
        info = json.loads(f.attrs["info"])
        for key in sorted(f["members"]):
            src = f["members"][key]
            one = pathlib.Path(tmp.name) / f"{key}.h5"
            with h5py.File(one, "w") as dst:
                for k, v in src.attrs.items():
                    dst.attrs[k] = v
                for name in src:
                    f.copy(src[name], dst, name=name)
            paths.append(one)
    return scene, swept, info, paths, tmp


def _json_default(x):
    try:
        return x.item()
    except AttributeError:
        return str(x)

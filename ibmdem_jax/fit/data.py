"""Data a fit is compared with: restitution points or a rebound trajectory.

:func:`load_fit_data` reads three kinds of file, told apart by content:

- **HDF5 run file** (the 8-byte HDF5 signature), as written by ``ibmdem run
  rebound --out FILE.h5`` (layout: :mod:`ibmdem_jax.io.hdf5`): its series
  ``t`` [s] and ``gap`` [m] form a trajectory; its ``/params`` and
  ``/metrics`` attributes are kept. It is read as data only (h5py datasets
  and attributes; nothing is unpickled or evaluated).
- **Text, two numeric columns**, comma- or whitespace-separated, ``#``
  comments and blank lines skipped. The first line may be a header naming
  the columns:

  - ``St,e`` (Stokes number [-], restitution [-]): **points**;
  - ``t,gap`` [s, m], or no header at all: a **trajectory**, like the
    digitised Gondret et al. (2002) files ``gondret*_expy.dat``.

  So a points file needs the header ``St,e``, unless ``kind="points"`` is
  given; an explicit ``kind`` that contradicts the header is an error.

Checks (each failure is one ``ValueError``): the file exists and parses; at
least ``MIN_POINTS`` rows; finite values; points: ``St >= 0`` and ``e`` in
[0, 1]; trajectory: strictly increasing times and a rebound, i.e. at least
``MIN_POINTS`` consecutive samples of increasing gap (the sphere leaving the
wall: what a rebound velocity is read from, cf. ``ibmdem_jax.data``).
"""

from __future__ import annotations

import dataclasses
import pathlib
import re

import numpy as np

from ..io.hdf5 import attr_value

KINDS = ("points", "trajectory")
#: Fewest rows of a data file, and fewest rising samples of a rebound.
MIN_POINTS = 3
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_HEADERS = {("st", "e"): "points", ("t", "gap"): "trajectory"}


@dataclasses.dataclass(frozen=True)
class FitData:
    """Loaded fit data.

    Attributes:
        kind: ``"points"`` (arrays ``St``, ``e``) or ``"trajectory"``
            (arrays ``t`` [s], ``gap`` [m]), each (n,) float64.
        arrays: column name -> numpy array.
        path: the source file.
        source: ``"text"`` or ``"hdf5"``.
        params: the run's resolved scene parameters (HDF5 only, else ``None``).
        metrics: the run's metrics (HDF5 only, else ``None``).
    """

    kind: str
    arrays: dict
    path: str
    source: str
    params: dict | None = None
    metrics: dict | None = None

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def __len__(self) -> int:
        return len(next(iter(self.arrays.values())))


def _read_hdf5(path: pathlib.Path):
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != "ibmdem_jax-run":
                raise ValueError(f"{path}: an HDF5 file but not an ibmdem_jax run file")
            series = f.get("series")
            missing = [k for k in ("t", "gap") if series is None or k not in series]
            if missing:
                raise ValueError(f"{path}: run file has no series {', '.join(missing)}")
            arrays = {k: np.asarray(series[k][()], np.float64) for k in ("t", "gap")}
            shapes = {k: a.shape for k, a in arrays.items()}
            if len(set(shapes.values())) != 1 or arrays["t"].ndim != 1:
                raise ValueError(f"{path}: series t and gap must be (n,) alike; got {shapes}")
            params, metrics = (
                {k: attr_value(v) for k, v in f[g].attrs.items()} if g in f else {}
                for g in ("params", "metrics")
            )
    except OSError as err:
        raise ValueError(f"{path}: unreadable HDF5 file ({err})") from None
    return arrays, params, metrics


def _split(line: str) -> list[str]:
    return [x for x in re.split(r"[,\s]+", line.strip()) if x]


def _read_text(path: pathlib.Path, kind: str | None):
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: unreadable (not a text or HDF5 file)") from None
    rows, header, header_line = [], None, 0
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cells = _split(line)
        try:
            values = [float(x) for x in cells]
        except ValueError:
            if rows or header is not None:
                raise ValueError(f"{path}, line {lineno}: {line!r} is not two numbers") from None
            header, header_line = tuple(c.lower() for c in cells), lineno
            continue
        if len(values) != 2:
            raise ValueError(f"{path}, line {lineno}: {len(values)} columns; expected 2")
        rows.append(values)
    if header is not None:
        if header not in _HEADERS:
            raise ValueError(
                f"{path}, line {header_line}: header {','.join(header)!r} is not one of "
                f"'St,e' (points) or 't,gap' (trajectory)"
            )
        if kind is not None and kind != _HEADERS[header]:
            raise ValueError(f"{path}: kind = {kind!r} but its header names {_HEADERS[header]}")
        kind = _HEADERS[header]
    kind = kind or "trajectory"
    cols = ("St", "e") if kind == "points" else ("t", "gap")
    data = np.asarray(rows, np.float64).reshape(-1, 2)
    return kind, {cols[0]: data[:, 0], cols[1]: data[:, 1]}


def _validate(path, kind: str, arrays: dict):
    n = len(next(iter(arrays.values())))
    if n < MIN_POINTS:
        rows = "row" if n == 1 else "rows"
        raise ValueError(f"{path}: {n} data {rows}; a fit needs at least {MIN_POINTS}")
    for name, a in arrays.items():
        bad = ~np.isfinite(a)
        if bad.any():
            raise ValueError(f"{path}: {name} holds {a[bad][0]} at row {int(np.argmax(bad))}")
    if kind == "points":
        st, e = arrays["St"], arrays["e"]
        if (st < 0).any():
            i = int(np.argmax(st < 0))
            raise ValueError(f"{path}: St = {st[i]:g} at row {i} is out of range; allowed [0, inf)")
        out = (e < 0) | (e > 1)
        if out.any():
            i = int(np.argmax(out))
            raise ValueError(f"{path}: e = {e[i]:g} at row {i} is out of range; allowed [0, 1]")
        return
    t, gap = arrays["t"], arrays["gap"]
    step = np.diff(t) <= 0
    if step.any():
        i = int(np.argmax(step))
        raise ValueError(
            f"{path}: times not increasing: t = {t[i]:g} then {t[i + 1]:g} s at row {i + 1}"
        )
    rising = np.diff(gap) > 0
    run, best = 0, 0
    for r in rising:
        run = run + 1 if r else 0
        best = max(best, run)
    if best + 1 < MIN_POINTS:
        raise ValueError(
            f"{path}: no rebound: a trajectory needs at least {MIN_POINTS} consecutive samples "
            f"of increasing gap (the sphere leaving the wall); the longest rise has {best + 1}"
        )


def load_fit_data(path, kind: str | None = None) -> FitData:
    """Read fit data from ``path`` (module doc for the formats and checks).

    Args:
        path: a text or HDF5 file.
        kind: ``None`` (from the content), ``"points"`` or ``"trajectory"``.

    Returns:
        :class:`FitData`; ``ValueError`` with one message for any bad file.
    """
    if kind is not None and kind not in KINDS:
        raise ValueError(f"kind = {kind!r} is not allowed; choose one of {list(KINDS)}")
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"data file {path} not found")
    try:
        with path.open("rb") as f:
            magic = f.read(len(HDF5_SIGNATURE))
    except OSError as err:
        raise ValueError(f"{path}: unreadable ({err.strerror})") from None
    params = metrics = None
    if magic == HDF5_SIGNATURE:
        if kind == "points":
            raise ValueError(f"{path}: kind = 'points' but an HDF5 run file holds a trajectory")
        arrays, params, metrics = _read_hdf5(path)
        kind, source = "trajectory", "hdf5"
    else:
        kind, arrays = _read_text(path, kind)
        source = "text"
    _validate(path, kind, arrays)
    return FitData(kind, arrays, str(path), source, params, metrics)

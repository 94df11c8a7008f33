"""``ibmdem plot FILE.h5 [--out DIR]``: the figures of a run file.

The file is read by ``ibmdem_jax.load`` (a run or a sweep) where the package
exposes it, else by :func:`ibmdem_jax.io.hdf5.read_run` (runs only); the
figures are those of :func:`ibmdem_jax.plots.plot_run`, written to ``DIR``
(default: ``<FILE stem>_figures`` beside the file), one path per line on
stdout. Exit 2 with one line on stderr for a missing or unreadable file or bad input.
"""

from __future__ import annotations

import pathlib
import sys
import types


def load_run(path):
    """The run (or sweep) in ``path``: ``ibmdem_jax.load`` when it exists,
    else :func:`~ibmdem_jax.io.hdf5.read_run` as a namespace with ``scene``,
    ``params``, ``metrics``, ``series``, ``fields``, ``snapshots``."""
    import ibmdem_jax

    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"run file {str(path)!r} does not exist")
    if hasattr(ibmdem_jax, "load"):
        return ibmdem_jax.load(path)
    from ..io.hdf5 import read_run

    d = read_run(path)
    if d.get("kind", "run") != "run":
        raise ValueError(f"{str(path)!r} holds a {d['kind']!r}; this version reads runs only")
    return types.SimpleNamespace(
        scene=str(d["scene"]),
        params=dict(d["params"]),
        metrics=dict(d["metrics"]),
        series=dict(d["series"]),
        fields=dict(d.get("fields", {})),
        snapshots=list(d.get("snapshots") or ()),
    )


def cmd_plot(args) -> int:
    from . import plot_run

    src = pathlib.Path(args.file)
    out = pathlib.Path(args.out) if args.out else src.with_name(f"{src.stem}_figures")
    try:
        paths = plot_run(load_run(src), out)
    except (OSError, ValueError) as err:  # a missing or unreadable file, bad content
        print(f"error: {err}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


def add_plot_parser(sub) -> None:
    """Register ``plot`` on the ``ibmdem`` subparsers ``sub``."""
    p = sub.add_parser("plot", help="draw the figures of a run file (FILE.h5)")
    p.add_argument("file", metavar="FILE.h5")
    p.add_argument("--out", metavar="DIR", help="output folder (default FILE_figures/)")
    p.set_defaults(func=cmd_plot)

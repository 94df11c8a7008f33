"""Write the notebooks of this folder from the cells below and execute them.

    python notebooks/make_notebooks.py                 # every notebook, default size
    python notebooks/make_notebooks.py --small         # IBMDEM_NOTEBOOK_SMALL=1: seconds each
    python notebooks/make_notebooks.py quickstart      # one notebook
    python notebooks/make_notebooks.py --no-execute    # cells only, no outputs

Each notebook is built with nbformat from the cell lists of
``notebook_cells.py`` and executed with nbclient in a fresh ``python3``
kernel whose working directory is this folder, so that it is stored with the
outputs of a real run and reads well on GitHub. Every notebook reads
``IBMDEM_NOTEBOOK_SMALL=1`` (the test suite sets it, ``tests/test_notebooks.py``)
and then shrinks its grids, sweeps and iteration counts; otherwise it runs at
the size a user would choose. The execution time of each notebook is printed
and stored in its metadata (``ibmdem.execution_s``, ``ibmdem.small``).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import nbformat
from nbclient import NotebookClient

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from notebook_cells import NOTEBOOKS  # noqa: E402


def build(name: str) -> nbformat.NotebookNode:
    """The notebook ``name`` (a key of ``NOTEBOOKS``), without outputs."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    for kind, source in NOTEBOOKS[name]:
        src = source.strip("\n")
        cell = nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src)
        nb.cells.append(cell)
    return nb


def execute(nb: nbformat.NotebookNode, cwd: pathlib.Path, timeout: int = 3600) -> float:
    """Run ``nb`` in place from a clean ``python3`` kernel in ``cwd``; wall time [s]."""
    client = NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}
    )
    t0 = time.perf_counter()
    client.execute()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python notebooks/make_notebooks.py")
    ap.add_argument("names", nargs="*", help=f"notebooks to build (default: all of {list(NOTEBOOKS)})")
    ap.add_argument("--small", action="store_true", help="run with IBMDEM_NOTEBOOK_SMALL=1")
    ap.add_argument("--no-execute", action="store_true", help="write the cells without outputs")
    args = ap.parse_args(argv)
    names = args.names or list(NOTEBOOKS)
    unknown = [n for n in names if n not in NOTEBOOKS]
    if unknown:
        raise ValueError(f"notebook {unknown[0]!r} unknown; choose from {list(NOTEBOOKS)}")
    if args.small:
        os.environ["IBMDEM_NOTEBOOK_SMALL"] = "1"
    else:
        os.environ.pop("IBMDEM_NOTEBOOK_SMALL", None)
    for name in names:
        nb = build(name)
        if not args.no_execute:
            wall = execute(nb, HERE)
            nb.metadata["ibmdem"] = {"execution_s": round(wall, 1), "small": args.small}
            print(f"{name}: executed in {wall:.1f} s ({'small' if args.small else 'default'} size)")
        nbformat.write(nb, HERE / f"{name}.ipynb")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The ``ibmdem`` command line.

    ibmdem scenes [--json]
    ibmdem run SCENE [--set KEY=VALUE ...] [--out FILE.h5] [--summary FILE.json] [--quiet]
               [--snapshot-every N] [--checkpoint-every N]
    ibmdem resume FILE.h5 [--summary FILE.json] [--quiet]
    ibmdem fit rebound --data FILE --params eta,e_max [--tier ode] --summary FIT.json
    ibmdem plot FILE.h5 [--out DIR]

``ibmdem scenes``, ``ibmdem run`` and ``ibmdem resume`` go through the Python
API (:func:`ibmdem_jax.api.scenes`, :func:`~ibmdem_jax.api.run`,
:func:`~ibmdem_jax.api.resume`): the same listing, validation and results.
``--out FILE.h5`` also writes the scene's figures as ``FILE_<name>.png``; the
summary lists the ``effects`` the run composed. ``--snapshot-every N`` stores
field snapshots every N steps in FILE.h5 (with the XDMF sidecar FILE.xmf for
ParaView); ``--checkpoint-every N`` rewrites FILE.h5 atomically every N
steps, and ``ibmdem resume FILE.h5`` continues a run killed at any moment
from its last checkpoint (docs/output.md). ``ibmdem plot`` draws a run
file's figures (:mod:`ibmdem_jax.plots`); ``ibmdem fit`` fits contact
parameters to data (:mod:`ibmdem_jax.fit.cli`).

Exit codes: 0 success, 2 bad usage or bad parameter (one ``error:`` line on
stderr), 3 the run stopped on a non-finite or out-of-bounds state (one
``error:`` line naming the step, time, quantity and place; with ``--out`` the
run file holds the last good state and why the run stopped).
"""

from __future__ import annotations

import argparse
import sys

from .api.result import device as _device
from .api.result import versions
from .core.results import SimulationError
from .fit.cli import add_parser as add_fit_parser
from .io.summary import write_summary
from .plots.cli import add_plot_parser

__all__ = ["_device", "main", "versions"]


def _parse_sets(items: list[str]) -> dict:
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set {item!r} must look like KEY=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v
    return out


def cmd_scenes(args) -> int:
    from .api import scenes

    listing = scenes()
    if args.json:
        print(listing.to_json())
        return 0
    for info in listing:
        print(info)
        print()
    return 0


def cmd_run(args) -> int:
    from .api.result import run_overrides

    try:
        overrides = _parse_sets(args.set or [])
        if args.checkpoint_every and not args.out:
            raise ValueError(f"--checkpoint-every {args.checkpoint_every} needs --out FILE.h5")
        result = run_overrides(
            args.scene,
            overrides,
            progress=not args.quiet,
            snapshot_every=args.snapshot_every,
            checkpoint=args.out,
            checkpoint_every=args.checkpoint_every,
        )
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: run stopped: {err}", file=sys.stderr)
        return 3
    return _report(args, result)


def cmd_resume(args) -> int:
    from .api.result import resume

    try:
        result = resume(args.file, progress=not args.quiet)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: run stopped: {err}", file=sys.stderr)
        return 3
    args.out = args.file
    return _report(args, result)


def _report(args, result) -> int:
    """Print the metrics, write the summary, the run file (with the snapshots
    and the final state) and the figures."""
    if not args.quiet:
        for k, v in result.metrics.items():
            print(f"{k:>24s} = {v}")
        print(f"{'steps':>24s} = {result.steps}\n{'wall_s':>24s} = {result.wall_s:.3f}")
    if args.summary:
        write_summary(args.summary, result.summary())
    if args.out:
        out = result.save(args.out)
        for name, draw in result.figures.items():
            draw(out.with_name(f"{out.stem}_{name}.png"))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ibmdem", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("scenes", help="list scenes with their parameters, defaults and units")
    p.add_argument("--json", action="store_true", help="machine-readable JSON listing")
    p.set_defaults(func=cmd_scenes)
    p = sub.add_parser("run", help="run a scene")
    p.add_argument("scene")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter")
    p.add_argument("--out", metavar="FILE.h5", help="write an HDF5 run file")
    p.add_argument("--summary", metavar="FILE.json", help="write a JSON summary")
    p.add_argument("--quiet", action="store_true", help="no progress bar or printout")
    p.add_argument(
        "--snapshot-every", type=int, default=0, metavar="N", help="field snapshots every N steps"
    )
    p.add_argument(
        "--checkpoint-every",
        type=int,
        default=0,
        metavar="N",
        help="rewrite --out atomically every N steps (resume with `ibmdem resume FILE.h5`)",
    )
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("resume", help="continue a checkpointed run file")
    p.add_argument("file", metavar="FILE.h5")
    p.add_argument("--summary", metavar="FILE.json", help="write a JSON summary")
    p.add_argument("--quiet", action="store_true", help="no progress bar or printout")
    p.set_defaults(func=cmd_resume)
    add_fit_parser(sub)
    add_plot_parser(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

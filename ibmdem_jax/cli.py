"""The ``ibmdem`` command line.

    ibmdem scenes
    ibmdem run SCENE [--set KEY=VALUE ...] [--out FILE.h5] [--summary FILE.json] [--quiet]
               [--snapshot-every N] [--checkpoint-every N]
    ibmdem resume FILE.h5 [--summary FILE.json] [--quiet]
    ibmdem fit rebound --data FILE --params eta,e_max [--tier ode] --summary FIT.json
    ibmdem plot FILE.h5 [--out DIR]

``--out FILE.h5`` also writes the scene's figures as ``FILE_<name>.png``;
the summary lists the ``effects`` the run composed. ``--snapshot-every N``
stores field snapshots every N steps in FILE.h5 (with the XDMF sidecar
FILE.xmf for ParaView); ``--checkpoint-every N`` rewrites FILE.h5 atomically
every N steps, and ``ibmdem resume FILE.h5`` continues a run killed at any
moment from its last checkpoint (docs/output.md). ``ibmdem fit`` fits
contact parameters to data (:mod:`ibmdem_jax.fit.cli`).

Exit codes: 0 success, 2 bad usage or bad parameter (message on stderr),
3 the run stopped on a non-finite state.
"""

from __future__ import annotations

import argparse
import pathlib
import platform
import sys
import time
from importlib import metadata

from .core.results import SimulationError
from .fit.cli import add_parser as add_fit_parser
from .io.summary import summary_dict, write_summary
from .plots.cli import add_plot_parser
from .scenes import registry


def versions() -> dict:
    out = {"python": platform.python_version()}
    for pkg in ("ibmdem_jax", "jax", "jaxlib", "equinox", "diffrax", "optax", "numpy", "h5py"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _device() -> str:
    import jax

    d = jax.devices()[0]
    return f"{d.platform}:{getattr(d, 'device_kind', '')}"


def _parse_sets(items: list[str]) -> dict:
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set {item!r} must look like KEY=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v
    return out


def cmd_scenes(args) -> int:
    for spec in registry.all_specs():
        print(f"{spec.name}: {spec.doc}")
        print(f"    effects: {', '.join(spec.effect_names(spec.resolve()))}")
        for p in spec.params:
            print(f"    {p.describe()}")
        print()
    return 0


def run_scene(name: str, overrides: dict, *, progress: bool = True):
    """Resolve, build and run a scene. Returns ``(spec, params, result, wall_s)``."""
    spec = registry.get(name)
    params = spec.resolve(overrides)
    scene = spec.build(params)
    t0 = time.perf_counter()
    result = spec.run(scene, params, progress=progress)
    return spec, params, result, time.perf_counter() - t0


def cmd_run(args) -> int:
    try:
        spec = registry.get(args.scene)
    except KeyError:
        names = [s.name for s in registry.all_specs()]
        print(f"error: unknown scene {args.scene!r}; choose one of {names}", file=sys.stderr)
        return 2
    try:
        overrides = _parse_sets(args.set or [])
        with _recording(args, spec, overrides) as rec:
            spec, params, result, wall = run_scene(args.scene, overrides, progress=not args.quiet)
    except registry.UnknownParameter as err:
        valid = ", ".join(p.name for p in spec.params)
        print(
            f"error: unknown parameter {err.args[0]!r} for scene {spec.name!r}; "
            f"valid keys: {valid}",
            file=sys.stderr,
        )
        return 2
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: run stopped: {err}", file=sys.stderr)
        return 3
    return _report(args, spec, params, result, wall, rec)


def _recording(args, spec, overrides):
    """The recording of ``--snapshot-every``/``--checkpoint-every`` (:mod:`.io.recording`)."""
    from .io.recording import recording

    if args.checkpoint_every and not args.out:
        raise ValueError(f"--checkpoint-every {args.checkpoint_every} needs --out FILE.h5")
    return recording(
        snapshot_every=args.snapshot_every,
        checkpoint_path=args.out,
        checkpoint_every=args.checkpoint_every,
        scene=spec.name,
        params=spec.resolve(overrides),
        versions=versions(),
        effects=spec.effect_names(spec.resolve(overrides)) if args.checkpoint_every else (),
    )


def cmd_resume(args) -> int:
    from .io.resume import resume_run

    try:
        spec, params, result, wall, rec = resume_run(
            args.file, progress=not args.quiet, versions=versions()
        )
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: run stopped: {err}", file=sys.stderr)
        return 3
    args.out = args.file
    return _report(args, spec, params, result, wall, rec)


def _report(args, spec, params, result, wall, rec) -> int:
    """Print the metrics, write the summary and the run file (with the recorder's
    snapshots and final state) and the figures."""
    vers = versions()
    summary = summary_dict(
        spec.name,
        params,
        result,
        wall,
        effects=spec.effect_names(params),
        device=_device(),
        versions=vers,
    )
    if not args.quiet:
        for k, v in result.metrics.items():
            print(f"{k:>24s} = {v}")
        print(f"{'steps':>24s} = {result.steps}\n{'wall_s':>24s} = {wall:.3f}")
    if args.summary:
        write_summary(args.summary, summary)
    if args.out:
        from .io.resume import finish_file

        finish_file(args.out, spec, params, result, rec, vers)
        out = pathlib.Path(args.out)
        for name, draw in result.figures.items():
            draw(out.with_name(f"{out.stem}_{name}.png"))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ibmdem", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("scenes", help="list scenes with their parameters, defaults and units")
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

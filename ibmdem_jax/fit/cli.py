"""``ibmdem fit``: fit contact parameters of a scene to data.

    ibmdem fit rebound --data FILE --params eta,e_max [--tier ode|axisymmetric|3d]
                       [--set KEY=VALUE ...] [--method lbfgs|adam] [--max-iter N]
                       [--kind points|trajectory] [--t-max S] --summary FIT.json [--quiet]

``--set`` resolves the case exactly as ``ibmdem run rebound`` does; the
fitted parameters start from its values. ``--data`` is read by
:func:`~.data.load_fit_data`, the residuals come from the tier
(:mod:`.tiers`), the fit from :func:`~.optimize.fit`. The summary holds
:meth:`~.optimize.FitResult.to_json` plus ``scene``, ``tier``, ``data``,
``data_kind``, ``params`` (the fitted names), ``case`` (the resolved scene),
``device`` and ``versions``.

Exit codes: 0 the fit ran (``converged`` says whether a tolerance stopped
it), 2 bad usage, parameter or data (one line on stderr), 3 a forward run
stopped on a non-finite state.
"""

from __future__ import annotations

import sys

#: Scenes that can be fitted.
FITTABLE = ("rebound",)


def add_parser(sub) -> None:
    """Register the ``fit`` subcommand on the CLI's subparsers ``sub``."""
    p = sub.add_parser("fit", help="fit contact parameters of a scene to data")
    p.add_argument("scene", help="the scene to fit (rebound)")
    p.add_argument("--data", required=True, metavar="FILE", help="points, trajectory or run.h5")
    p.add_argument("--params", required=True, metavar="A,B", help="comma-separated fit names")
    p.add_argument("--tier", default="ode", help="forward model: ode, axisymmetric or 3d")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="set a scene parameter")
    p.add_argument("--method", default="lbfgs", help="optimiser: lbfgs or adam")
    p.add_argument("--max-iter", type=int, default=200, help="most optimiser updates")
    p.add_argument("--kind", default=None, help="data kind: points or trajectory")
    p.add_argument(
        "--t-max", type=float, default=None, help="fit a trajectory up to t_max after contact [s]"
    )
    p.add_argument("--summary", required=True, metavar="FIT.json", help="write the fit summary")
    p.add_argument("--quiet", action="store_true", help="no printout")
    p.set_defaults(func=cmd_fit)


def _fmt(x) -> str:
    return "inf" if x == float("inf") else f"{x:.6g}"


def _table(result) -> str:
    lines = [f"{'parameter':>16s} {'initial':>12s} {'fitted':>12s} {'std error':>12s}"]
    for n in result.names:
        lines.append(
            f"{n:>16s} {_fmt(result.initial[n]):>12s} {_fmt(result.fitted[n]):>12s} "
            f"{_fmt(result.standard_error[n]):>12s}"
        )
    lines.append(
        f"loss {result.loss_initial:.4g} -> {result.loss_final:.4g} in {result.iterations} "
        f"iterations, {result.wall_s:.2f} s; converged: {'yes' if result.converged else 'no'} "
        f"({result.message})"
    )
    return "\n".join(lines)


def _run(args):
    from .. import cli
    from ..core.dtypes import use_dtype
    from ..scenes import registry
    from .data import load_fit_data
    from .optimize import fit
    from .residuals import fit_window
    from .tiers import check_names, get_tier

    if args.scene not in FITTABLE:
        raise ValueError(f"scene {args.scene!r} cannot be fitted; fittable: {', '.join(FITTABLE)}")
    names = check_names(args.params.split(","))
    spec = registry.get(args.scene)
    try:
        p = spec.resolve(cli._parse_sets(args.set or []))
    except registry.UnknownParameter as err:
        valid = ", ".join(q.name for q in spec.params)
        raise ValueError(
            f"unknown parameter {err.args[0]!r} for scene {spec.name!r}; valid keys: {valid}"
        ) from None
    use_dtype(p["dtype"])
    data = fit_window(load_fit_data(args.data, kind=args.kind), args.t_max)
    residuals, initial = get_tier(args.tier)(p, data, names)
    missing = [n for n in names if n not in initial]
    if missing:
        raise ValueError(
            f"tier {args.tier!r} cannot fit {', '.join(missing)}; it takes {', '.join(initial)}"
        )
    result = fit(residuals, initial, names, method=args.method, max_iter=args.max_iter)
    summary = result.to_json()
    summary.update(
        scene=spec.name,
        tier=args.tier,
        data=str(data.path),
        data_kind=data.kind,
        params=list(names),
        case=p,
        device=cli._device(),
        versions=cli.versions(),
    )
    return result, summary


def cmd_fit(args) -> int:
    """Run ``ibmdem fit`` (module doc); returns the exit code."""
    from ..core.results import SimulationError
    from ..io.summary import write_summary

    try:
        result, summary = _run(args)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: a forward run stopped: {err}", file=sys.stderr)
        return 3
    write_summary(args.summary, summary)
    if not args.quiet:
        print(_table(result))
    return 0

"""Benchmark entry point.

    python benchmarks/run.py all      [--quick] [--json FILE] [--only a,b] [--skip a,b]
    python benchmarks/run.py fluid    [--quick] [--json FILE]
    python benchmarks/run.py dem      [--quick] [--json FILE]
    python benchmarks/run.py coupled  [--quick] [--json FILE]
    python benchmarks/run.py scaling  [--quick] [--json FILE]
    python benchmarks/run.py compile_time [--quick] [--json FILE]
    python benchmarks/run.py sharding [--quick] [--json FILE]
    python benchmarks/run.py accuracy [--quick] [--json FILE]
    python benchmarks/run.py effects  [--quick] [--json FILE]
    python benchmarks/run.py stopping_angle [--quick] [--json FILE]
    python benchmarks/run.py gradient [--quick] [--json FILE]
    python benchmarks/run.py fit_gondret [--quick] [--tiers ode,axisymmetric] [--json FILE]
    python benchmarks/run.py tier_gap [--quick] [--json FILE]
    python benchmarks/run.py bounds   [--quick] [--json FILE]
    python benchmarks/run.py collision_models [--quick] [--json FILE]
    python benchmarks/run.py rebound_convergence [--quick] [--json FILE]
    python benchmarks/run.py lubrication_form [--parts tune,sweep,wide3d,confinement] [--json FILE]
    python benchmarks/run.py reversal_reaction [--quick] [--parts wall,free,shell,indicator,
        approach] [--json FILE]

``all`` runs the suite (``benchmarks/suite.py``): every benchmark in its own
process, then one table (``suite.md``), ``suite.json`` and a figure of every
target. Timings use compiled ``lax.scan`` rollouts, warm-up excluded, median of
several repeats. Results go to ``benchmarks/results/`` unless ``--json`` says
otherwise.
"""

from __future__ import annotations

import importlib
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

SUITES = (
    "all",
    "fluid",
    "dem",
    "coupled",
    "scaling",
    "compile_time",
    "sharding",
    "accuracy",
    "effects",
    "stopping_angle",
    "gradient",
    "fit_gondret",
    "tier_gap",
    "bounds",
    "collision_models",
    "rebound_convergence",
    "lubrication_form",
    "reversal_reaction",
)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in SUITES:
        print(__doc__)
        return 2
    if argv[0] == "all":
        from benchmarks.suite import main as suite_main

        return 1 if suite_main(argv[1:])["failed"] else 0
    module = importlib.import_module(f"benchmarks.{argv[0]}")
    module.main(argv[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Benchmark entry point.

    python benchmarks/run.py fluid    [--quick] [--json FILE]
    python benchmarks/run.py dem      [--quick] [--json FILE]
    python benchmarks/run.py accuracy [--quick] [--json FILE]
    python benchmarks/run.py effects  [--quick] [--json FILE]
    python benchmarks/run.py stopping_angle [--quick] [--json FILE]
    python benchmarks/run.py gradient [--quick] [--json FILE]
    python benchmarks/run.py fit_gondret [--quick] [--tiers ode,axisymmetric] [--json FILE]
    python benchmarks/run.py tier_gap [--quick] [--json FILE]
    python benchmarks/run.py coupled  [--quick] [--json FILE]
    python benchmarks/run.py scaling  [--quick] [--json FILE]
    python benchmarks/run.py compile_time [--quick] [--json FILE]

Timings use compiled ``lax.scan`` rollouts, warm-up excluded, median of
several repeats. Results go to ``benchmarks/results/`` unless ``--json`` says
otherwise.
"""

from __future__ import annotations

import importlib
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

SUITES = (
    "fluid",
    "dem",
    "accuracy",
    "effects",
    "stopping_angle",
    "gradient",
    "fit_gondret",
    "tier_gap",
    "coupled",
    "scaling",
    "compile_time",
)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in SUITES:
        print(__doc__)
        return 2
    module = importlib.import_module(f"benchmarks.{argv[0]}")
    module.main(argv[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

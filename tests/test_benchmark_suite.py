"""The benchmark suite's plumbing (``benchmarks/suite.py``), timed nothing.

Checks that every benchmark the suite names exists with a ``main`` and a row
builder, that the stored results turn into well-formed rows, that the
markdown table has one line per row, that targets parse and the target
figure is a valid PNG, and that ``run.py all`` runs a benchmark in its own
process and records a failure without stopping.
"""

from __future__ import annotations

import importlib
import json
import pathlib

import pytest

from benchmarks import suite

RESULTS = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "results"
KEYS = {"case", "metric", "value", "unit", "target", "met", "benchmark"}


@pytest.mark.parametrize("name", suite.NAMES)
def test_every_benchmark_has_main_and_rows(name):
    module = importlib.import_module(f"benchmarks.{name}")
    assert callable(module.main)
    assert callable(getattr(module, "summary_rows", None) or suite.FALLBACK_ROWS.get(name))


@pytest.mark.parametrize("name", suite.NAMES)
def test_stored_results_give_rows(name):
    path = RESULTS / f"{name}.json"
    if not path.exists():
        pytest.skip(f"{path.name} not stored")
    rows = [dict(r, benchmark=name) for r in suite.rows_for(name, json.loads(path.read_text()))]
    assert rows
    for r in rows:
        assert set(r) == KEYS
        assert r["met"] in (True, False, None)
        if r["met"] is not None and suite._bound(r["target"]) is not None:
            op, bound = suite._bound(r["target"])
            v = r["value"]
            assert r["met"] == (v >= bound if op == ">=" else v <= bound), r


def test_bounds_markdown_and_figure(tmp_path):
    assert suite._bound(">= 2") == (">=", 2.0)
    assert suite._bound("<= 0.3 of the step") == ("<=", 0.3)
    assert suite._bound("close to 1") is None
    rows = [
        dict(suite.row("a", "x", 2.5, "x", ">= 2", True), benchmark="b1"),
        dict(suite.row("c", "y", 0.4, "", "<= 0.3", False), benchmark="b2"),
        dict(suite.row("d", "z", 7, "s"), benchmark="b2"),
    ]
    md = suite.markdown(rows, {"cpu_model": "cpu", "cpu_count": 2, "device": "cpu"})
    table = [ln for ln in md.splitlines() if ln.startswith("| b") and "benchmark" not in ln]
    assert len(table) == 3 and "**no**" in table[1] and "yes" in table[0]
    png = suite.plot_targets(rows, tmp_path / "t.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_failed_benchmark_is_recorded(tmp_path, monkeypatch):
    """A benchmark that exits non-zero is reported with its output tail."""
    rec = suite.run_one("no_such_benchmark", True, tmp_path, timeout_s=60)
    assert rec["rc"] != 0 and "log_tail" in rec

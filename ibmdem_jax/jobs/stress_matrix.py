"""The stress matrix job: run the hard cases of :mod:`ibmdem_jax.stability`
and print (and optionally write) the table and the raw records.

``python -m ibmdem_jax.jobs.stress_matrix [--only NAME ...] [--json FILE]
[--markdown FILE]``: runs every case (or those named), in float64, each to
its end; prints the markdown table ``case | figure measured | pass``; with
``--json`` writes the records (figure, expectation, checks, details, step
counts, wall times); an existing file's records of the cases not rerun are
kept.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time


def _num(x) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def table(records: list[dict]) -> str:
    """The markdown table of ``records``."""
    lines = ["| case | figure measured | pass |", "|---|---|---|"]
    for r in records:
        f = r["figure"]
        unit = "" if f["unit"] in ("-", "") else f" {f['unit']}"
        failed = [k for k, v in r["checks"].items() if v is False]
        mark = "yes" if r["passed"] else "**no** (" + ", ".join(failed) + ")"
        lines.append(f"| {r['case']} | {f['name']} = {_num(f['value'])}{unit} | {mark} |")
    return "\n".join(lines)


def _write(path, records: dict, argv, t0: float, header: dict) -> None:
    """Write the records; the file's other keys (``machine``, ``note``) are
    kept and this run is appended to its ``runs``."""
    from ..stability import CASES

    run = {
        "command": "python -m ibmdem_jax.jobs.stress_matrix " + " ".join(argv or sys.argv[1:]),
        "wall_s": time.perf_counter() - t0,
        "cases": [n for n in CASES if n in records and records[n].get("_new")],
    }
    out = {k: v for k, v in header.items() if k != "records"}
    out["runs"] = list(header.get("runs", [])) + [run]
    out["records"] = [
        {k: v for k, v in records[n].items() if k != "_new"} for n in CASES if n in records
    ]
    pathlib.Path(path).write_text(json.dumps(out, indent=1) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ibmdem_jax.jobs.stress_matrix")
    ap.add_argument("--only", nargs="*", default=None, help="case names (default: all)")
    ap.add_argument("--json", default=None, help="write the records here")
    ap.add_argument("--markdown", default=None, help="write the table here")
    args = ap.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    from ..stability import CASES

    names = list(CASES) if not args.only else args.only
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; choose from {list(CASES)}")
    records, header = {}, {}
    if args.json and pathlib.Path(args.json).exists():
        header = json.loads(pathlib.Path(args.json).read_text())
        records = {r["name"]: r for r in header.get("records", [])}
    t0 = time.perf_counter()
    for name in names:
        t = time.perf_counter()
        rec = CASES[name]()
        rec = dict(rec, name=name, total_wall_s=time.perf_counter() - t, _new=True)
        records[name] = rec
        print(
            f"{name}: {rec['figure']['name']} = {_num(rec['figure']['value'])} "
            f"pass={rec['passed']} ({rec['total_wall_s']:.0f} s)",
            flush=True,
        )
        if args.json:  # after every case, so that a long run keeps what it has
            _write(args.json, records, argv, t0, header)
    ordered = [records[n] for n in CASES if n in records]
    text = table(ordered)
    print(text)
    if args.json:
        _write(args.json, records, argv, t0, header)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Per-op times of a compiled function from ``jax.profiler`` on XLA:CPU, grouped by stage.

XLA:CPU's thunk executor records one trace event per executed HLO
instruction (``hlo_op`` stat: the instruction's name in the compiled module),
on the calling thread and on the thread-pool threads. :func:`op_times` runs
a compiled executable once under ``jax.profiler.trace`` and returns each
instruction's *exclusive* time (its events' durations minus those of the
events nested in them: a ``while`` thunk contains its body's thunks), summed
over all threads and executions. :func:`hlo_scopes` reads the compiled
module's text for each instruction's ``op_name`` metadata, the
``jax.named_call`` path it was traced under (a fusion without metadata takes
the most frequent path of its fused instructions); :func:`by_stage` maps
each path to the innermost scope listed in a stage table.

Summed op time is CPU time, not wall time: ops of the thread pool overlap
the calling thread, and the gaps between thunks (dispatch, the profiler's
own cost per event) are in no op. Shares are therefore of the summed op
time; the callers report the wall time of the same executable beside it.
"""

from __future__ import annotations

import collections
import glob
import re
import shutil
import tempfile

import jax

_INSTR = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s+=\s")
_CALLS = re.compile(r"calls=%?([\w.\-]+)")
_OPNAME = re.compile(r'op_name="([^"]*)"')
_COMP = re.compile(r"^\s*(?:ENTRY\s+)?%?([\w.\-]+)\s.*\{\s*$")


def hlo_scopes(text: str) -> dict:
    """``{instruction name: op_name path}`` of a compiled module's ``as_text()``."""
    own, calls, members = {}, {}, collections.defaultdict(list)
    comp = None
    for line in text.splitlines():
        if " = " not in line and line.rstrip().endswith("{"):
            m = _COMP.match(line)
            comp = m.group(1) if m else None
            continue
        m = _INSTR.match(line)
        if not m:
            continue
        name = m.group(1)
        op = _OPNAME.search(line)
        c = _CALLS.search(line)
        if op:
            own[name] = op.group(1)
            if comp is not None:
                members[comp].append(op.group(1))
        if c:
            calls[name] = c.group(1)
    out = dict(own)
    for name, comp in calls.items():
        if name not in out and members.get(comp):
            out[name] = collections.Counter(members[comp]).most_common(1)[0][0]
    return out


def op_times(compiled, *args) -> dict:
    """``{hlo instruction: exclusive seconds}`` of one call of ``compiled(*args)``."""
    jax.block_until_ready(compiled(*args))
    tmp = tempfile.mkdtemp(prefix="op_profile_")
    try:
        with jax.profiler.trace(tmp):
            jax.block_until_ready(compiled(*args))
        path = glob.glob(f"{tmp}/**/*.xplane.pb", recursive=True)[0]
        data = jax.profiler.ProfileData.from_file(path)
        total = collections.Counter()
        for plane in data.planes:
            if plane.name != "/host:CPU":
                continue
            for line in plane.lines:
                total.update(_line_exclusive(list(line.events)))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {k: v * 1e-9 for k, v in total.items()}


def _line_exclusive(events) -> collections.Counter:
    evs = sorted(
        (e for e in events if not e.name.startswith("end:")),
        key=lambda e: (e.start_ns, -e.duration_ns),
    )
    out = collections.Counter()
    stack = []  # [end_ns, hlo name or None, children ns]
    for e in evs:
        while stack and e.start_ns >= stack[-1][0]:
            _close(stack.pop(), out)
        if stack:
            stack[-1][2] += e.duration_ns
        stack.append([e.end_ns, dict(e.stats).get("hlo_op"), 0.0, e.duration_ns])
    while stack:
        _close(stack.pop(), out)
    return out


def _close(frame, out):
    end, name, children, dur = frame
    if name is not None:
        out[name] += max(dur - children, 0.0)


def stage_of(path: str, table: dict, default: str = "other") -> str:
    """The stage of the innermost scope of ``path`` that ``table`` lists."""
    for part in reversed(path.split("/")):
        if part in table:
            return table[part]
    return default


def by_stage(times: dict, scopes: dict, table: dict) -> dict:
    """``{stage: seconds}``: op times grouped by :func:`stage_of` their path."""
    out = collections.Counter()
    for name, t in times.items():
        out[stage_of(scopes.get(name, ""), table)] += t
    return dict(out)

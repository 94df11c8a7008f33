"""Figures of a run or a sweep, chosen by what it holds: :func:`plot_run`.

Figure families (one module each, shared style in :mod:`.style`):

- :mod:`.trajectory`: gap and vertical velocity against time of a single
  sphere (series ``t``, ``gap``, ``velocity``: the rebound and settling
  scenes), with the Gondret et al. (2002) record where the run's sphere and
  liquid match a packaged case (:mod:`.reference`), aligned at the contact;
- :mod:`.vorticity`: the vorticity slice around the sphere from the snapshot
  closest to the contact instant (runs with ``snapshots``);
- :mod:`.profiles`: the inclined plane's velocity profiles;
- :mod:`.restitution`: e / e_dry against St for a rebound sweep, with the
  measured points and the exp(-35/St) trend.

Inputs are duck-typed: a run has ``.scene``, ``.params``, ``.metrics``,
``.series`` and ``.snapshots`` (``ibmdem_jax.api.Result``); a sweep has
``.scene`` and ``.members`` (runs). Files are written as
``<out_dir>/<scene>_<figure>.png``.
"""

from __future__ import annotations

import pathlib
import sys

from .profiles import profiles_figure
from .restitution import Group, restitution_figure, sweep_groups
from .trajectory import case_text, trajectory_figure
from .vorticity import mirrored, vorticity_figure, vorticity_slice

__all__ = [
    "Group",
    "mirrored",
    "plot_run",
    "profiles_figure",
    "restitution_figure",
    "sweep_groups",
    "trajectory_figure",
    "vorticity_figure",
    "vorticity_slice",
]

#: Scenes whose runs hold one sphere's trajectory (series t, gap, velocity).
SPHERE_SCENES = ("rebound", "settling")


def _note(text: str) -> None:
    print(f"ibmdem plot: {text}", file=sys.stderr)


def _plot_sweep(sweep, out: pathlib.Path) -> list[pathlib.Path]:
    if sweep.scene != "rebound":
        _note(f"no sweep figure for scene {sweep.scene!r} (restitution against St: rebound only)")
        return []
    members = list(sweep.members)
    if not members:
        raise ValueError("sweep.members is empty; allowed: at least one member")
    p = getattr(members[0], "params", {}) or {}
    caption = (
        f"rebound sweep of {len(members)} runs ({p.get('geometry', '?')}, "
        f"D/dx = {p.get('resolution', '?')}): restitution against St"
    )
    path = out / "rebound_restitution_vs_stokes.png"
    return [restitution_figure(sweep_groups(members), path, caption=caption)]


def plot_run(run, out_dir=".") -> list[pathlib.Path]:
    """Write the figures that suit ``run`` (module doc) to ``out_dir``;
    returns their paths. A figure the run lacks the data for is skipped with
    a one-line note on stderr; missing packaged reference data raises."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if hasattr(run, "members"):
        return _plot_sweep(run, out)
    scene, series = run.scene, run.series
    paths = []
    if {"t", "gap", "velocity"} <= set(series):
        paths.append(trajectory_figure(run, out / f"{scene}_trajectory.png"))
    if scene == "inclined-plane" and ({"fluid_velocity", "grain_velocity"} & set(series)):
        paths.append(profiles_figure(series, run.params, out / f"{scene}_profiles.png"))
    snapshots = list(getattr(run, "snapshots", None) or ())
    with_velocity = [s for s in snapshots if "velocity" in s.fields]
    if with_velocity:
        run_v = _WithSnapshots(run, with_velocity)
        case = case_text(scene, run.params)
        paths.append(vorticity_figure(run_v, out / f"{scene}_vorticity.png", caption_case=case))
    elif scene in SPHERE_SCENES:
        _note(
            "vorticity slice skipped: the run holds no velocity snapshots "
            "(run it with snapshot_every > 0)"
        )
    if not paths:
        _note(f"no figure suits scene {scene!r} with series {sorted(series)}")
    return paths


class _WithSnapshots:
    """``run`` with its snapshots replaced (the ones holding a velocity)."""

    def __init__(self, run, snapshots):
        self.scene, self.params, self.metrics = run.scene, run.params, run.metrics
        self.snapshots = snapshots

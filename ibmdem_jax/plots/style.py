"""Shared figure style: off-screen figures, markers for experiments, legends off the data.

Every figure is a :class:`matplotlib.figure.Figure` written with the Agg
renderer (no screen, whatever the caller's backend). Experiments are drawn
as points (:data:`EXPERIMENT`: open markers, no line), simulations as lines.
:func:`place_legend` puts the legend in a corner of the axes that holds no
data, else outside the axes on the right.
"""

from __future__ import annotations

import math
import pathlib
import textwrap

import numpy as np

#: Experimental points: open black circles, no line.
EXPERIMENT = dict(ls="none", marker="o", ms=4, mfc="none", mec="k", mew=0.9, color="k")
#: Simulation lines (one colour per curve, in order).
LINES = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown")
#: Reference curves (correlations, trends): thin dashed black.
REFERENCE = dict(color="k", ls="--", lw=1.0)
DPI = 130

#: Corners tried by :func:`place_legend`, in order.
CORNERS = ("upper right", "upper left", "lower right", "lower left")


def new_figure(ncols: int = 1, *, width: float = 8.4, height: float = 4.2):
    """``(fig, axes)``: an off-screen figure with ``ncols`` axes side by side
    (``axes`` a list, also for one)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def caption(fig, text: str, width: int = 110) -> None:
    """A caption-like title above all axes, wrapped to ``width`` characters."""
    fig.suptitle("\n".join(textwrap.wrap(text, width)), fontsize=9)


def _data_points(ax) -> np.ndarray:
    """Every plotted point of ``ax`` in axes fractions (N, 2), the segments
    of drawn lines filled in (20 points each)."""
    ax.get_xlim(), ax.get_ylim()  # settle the lazy autoscaling first
    to_axes = ax.transData + ax.transAxes.inverted()
    pts = []
    for line in ax.lines:
        xy = to_axes.transform(np.asarray(line.get_xydata(), float).reshape(-1, 2))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if line.get_linestyle() not in ("None", "none", "", " ") and len(xy) > 1:
            f = np.linspace(0.0, 1.0, 20, endpoint=False)[None, :, None]
            xy = np.concatenate(
                [(xy[:-1, None] + f * (xy[1:] - xy[:-1])[:, None]).reshape(-1, 2), xy[-1:]]
            )
        pts.append(xy)
    for c in ax.collections:
        off = np.asarray(c.get_offsets(), float).reshape(-1, 2)
        pts.append(to_axes.transform(off) if len(off) else off)
    pts = [p for p in pts if len(p)]
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def _clear(ax, legend, xy) -> bool:
    """Whether ``legend``'s box (inside ``ax``) holds none of the points ``xy``."""
    box = legend.get_window_extent(ax.figure.canvas.get_renderer())
    (x0, y0), (x1, y1) = ax.transAxes.inverted().transform(box.get_points())
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    return not inside.any()


def place_legend(ax, *, outside: bool = False, fontsize: float = 7):
    """A legend off the data: in the first corner of :data:`CORNERS` whose
    legend box holds no plotted point, else (or with ``outside``) beside the
    axes on the right. Call after the limits and the layout are final (the
    box is measured in axes fractions). Returns the legend (None when nothing
    is labelled)."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    if not outside:
        xy = _data_points(ax)
        for loc in CORNERS:
            legend = ax.legend(fontsize=fontsize, loc=loc, frameon=False)
            if _clear(ax, legend, xy):
                return legend
            legend.remove()
    return ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)


def save(fig, path) -> pathlib.Path:
    """Write ``fig`` as a PNG to ``path`` (parents created); returns the path."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return path


def number(value) -> float:
    """``value`` as a float; NaN for None, ``"null"`` (a JSON None read back
    from a run file) or anything else that is not a number."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        return math.nan
    return out


def fmt(value: float, unit: str = "") -> str:
    """``value`` to 3 significant figures with its unit."""
    return f"{value:.3g}{' ' + unit if unit else ''}"

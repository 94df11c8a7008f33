"""``rebound``: a sphere falls onto the bottom wall in a viscous liquid and rebounds.

The set-up of :mod:`.settling` (same parameters), run through the first
impact and rebound. Defaults: a steel sphere in silicone oil, the St = 27
case of Gondret, Lance & Petit 2002 (D = 6 mm, rho_p = 7800, rho_f = 965,
mu = 0.1 Pa s, u_in = 0.518 m/s), started at u_in with a prescribed approach
over 2 D (so that the wake exists) and released 2 D above the wall, with the
paper's contact parameters (e_max = 0.97, t_c = 1e-4 s, mu_c = 0.25,
eta/R = 4e-4, lubrication cut-off R/2).

Metrics (Izard et al. 2013, sec. 3):

- ``v_impact``: maximum approach speed of the free sphere before the first
  contact (the paper's v_T; the prescribed approach does not count);
- ``v_rebound``: maximum upward speed after the first contact;
  both read from the velocity extrema over each step's DEM substeps;
- ``restitution``: v_rebound / v_impact (0 when there is no rebound);
- ``stokes``: (rho_p + rho_f/2) v_T D / (9 mu); ``stokes_dry``: rho_p v_T D / (9 mu);
- ``reynolds``: rho_f v_T D / mu;
- ``apex_gap``: maximum gap [m] between the first rebound and the next descent;
- ``rebounded``: whether the sphere left the wall (v_rebound > 1 % of v_impact);
- ``t_contact``: time of the first contact [s] (the first step whose
  velocity is upward, the contact lasting ~t_c << dt).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .registry import RunResult, SceneSpec, register
from .settling import PARAMS as SETTLING_PARAMS
from .settling import STATIC_KEYS, base_metrics, grid_attrs, observe, simulate
from .settling import build as settling_build

#: Gondret et al. 2002, St = 27 (fluid properties: shared/data/README.md).
DEFAULTS = {
    "diameter": 6e-3,
    "rho_p": 7800.0,
    "rho_f": 965.0,
    "mu": 0.1,
    "box": (24e-3, 24e-3, 42e-3),
    "lateral": "wall",
    "release_height": 6e-3 / 2 + 4 * 6e-3,
    "release_velocity": 0.518,
    "approach_length": 2 * 6e-3,
    "t_end": 0.08,
}


def _params():
    out = []
    for prm in SETTLING_PARAMS:
        if prm.name in DEFAULTS:
            prm = dataclasses.replace(prm, default=DEFAULTS[prm.name])
        out.append(prm)
    return tuple(out)


PARAMS = _params()


def build(p: dict):
    return settling_build(p, name="rebound")


def rebound_metrics(series: dict, p: dict, n_pre: int = 0) -> dict:
    """Paper's rebound metrics from the time series (module doc); the first
    ``n_pre`` (prescribed-approach) steps do not count for ``v_impact``."""
    vz = series["velocity"][:, -1]
    # extrema over each step's DEM substeps (a contact lasts ~t_c << dt)
    vmin = np.asarray(series.get("vz_min", vz))
    vmax = np.asarray(series.get("vz_max", vz))
    gap = series["gap"]
    t = series["t"]
    start = min(n_pre, len(vz) - 1)
    down = np.nonzero(vmin[start:] < 0)[0] + start
    first = None
    if down.size:
        up = np.nonzero(vmax > 0)[0]
        later = up[up > down[0]]
        first = int(later[0]) if later.size else None
    end = first + 1 if first is not None else len(vz)
    v_impact = float(max(-vmin[start:end].min(), 0.0))
    out = {
        "v_impact": v_impact,
        "v_rebound": 0.0,
        "restitution": 0.0,
        "apex_gap": 0.0,
        "rebounded": False,
        "t_contact": float("nan"),
    }
    if first is not None:
        desc = np.nonzero(vz[first:] <= 0)[0]
        stop = first + (int(desc[0]) if desc.size else len(vz) - first)
        v_reb = float(vmax[first : max(stop, first + 1)].max())
        out["t_contact"] = float(t[first - 1]) if first > 0 else float(t[0])
        out["v_rebound"] = v_reb
        out["rebounded"] = bool(v_reb > 0.01 * v_impact)
        out["restitution"] = v_reb / v_impact if out["rebounded"] else 0.0
        out["apex_gap"] = float(gap[first : stop + 1].max()) if out["rebounded"] else 0.0
    D, mu = p["diameter"], p["mu"]
    out["stokes"] = (p["rho_p"] + 0.5 * p["rho_f"]) * v_impact * D / (9 * mu)
    out["stokes_dry"] = p["rho_p"] * v_impact * D / (9 * mu)
    out["reynolds"] = p["rho_f"] * v_impact * D / mu
    return out


def metrics(series: dict, p: dict, sim) -> dict:
    """Settling metrics, the rebound metrics (module doc), dt and substeps."""
    m = base_metrics(series, p)
    m.update(rebound_metrics(series, p, sim.n_pre))
    m.update({"dt": sim.dt, "substeps": sim.n_sub})
    return m


def run(scene, p: dict, progress: bool = True) -> RunResult:
    state, series, sim = simulate(scene, p, progress, "rebound")
    return RunResult(
        metrics=metrics(series, p, sim), steps=sim.n_steps, series=series, attrs=grid_attrs(sim)
    )


SPEC = register(
    SceneSpec(
        "rebound",
        __doc__.splitlines()[0].split(": ", 1)[1],
        PARAMS,
        build,
        run,
        static_keys=STATIC_KEYS,
        observe=observe,
        metrics=metrics,
    )
)

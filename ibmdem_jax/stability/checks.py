"""The generic checks of a stress case, computed from its series.

Every case returns a record (:func:`record`): the case name, one measured
figure (name, value, unit), the physical expectation in words, and the
checks, each a bool:

- ``finite``: every recorded value is finite (the guarded driver already
  stops a run at a non-finite state, so a run that reached its end passes);
- ``energy_bounded``: the mechanical energy never exceeds its initial value
  plus the work of the buoyant weight (:func:`energy_bound_ok`);
- ``in_domain``: every particle centre stayed within the wall-bounded extent
  of the box (periodic axes excepted, :func:`in_domain_ok`);
- ``overlap_small``: the largest overlap over the run, not only at its end,
  stays below 5 % of R (:func:`peak_overlap`);
- ``expectation``: the case's physical expectation.

Energy bound. Particles (density rho_p, volume V) in a fluid of density rho,
gravity g: the fluid and the contacts only dissipate, and the weight minus
the buoyancy of the displaced fluid does the work W(t) = sum (rho_p - rho) V
g . (x(t) - x(0)), so E(t) <= E(0) + W(t) for E = particle kinetic energy +
fluid kinetic energy (+ the elastic energy of the contact springs). On the
grid the fluid kinetic energy ``1/2 rho sum |u|^2 dV`` includes the fluid
inside the spheres, which the immersed-boundary forcing holds at the
particle velocity (a fictitious ``1/2 rho V |v|^2`` per particle), so the
particles count with ``(rho_p - rho)``: ``E = sum 1/2 (rho_p - rho) V |v|^2
+ 1/2 rho sum |u|^2 dV``. The tolerance, 5 % of ``E(0) + max W``, covers
the smoothed interface (the interior is rigid only to the width of the
regularised indicator) and the staggered sampling of |u|^2; an instability
grows without bound and passes it.

Overlap between records. The gap g(t) of a sphere and a plane has
|dg/dt| <= L, the largest normal speed over the DEM substeps (the substep
velocity extrema, ``vz_min``/``vz_max``), so between two records a step dt
apart the overlap -g is at most ``(-g_1 - g_2 + L dt) / 2`` (a function of
Lipschitz constant L on an interval of length dt peaks at most there): an
upper bound of the true peak overlap, not a sample of it.
"""

from __future__ import annotations

import math

import numpy as np

#: Largest accepted overlap / R over a run.
MAX_OVERLAP = 0.05
#: Energy tolerance, a fraction of E(0) + max W (module doc).
ENERGY_TOL = 0.05


def _clean(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    return x


def record(case, figure, value, unit, expectation, checks, details=None, steps=None, wall_s=None):
    """One row of the matrix (a JSON-ready dict). ``checks``: name -> bool,
    or None where the check does not apply (e.g. no contact in the case);
    ``passed`` is the conjunction of those that apply."""
    checks = {k: (None if v is None else bool(v)) for k, v in checks.items()}
    return _clean(
        {
            "case": case,
            "figure": {"name": figure, "value": float(value), "unit": unit},
            "expectation": expectation,
            "checks": checks,
            "passed": all(v for v in checks.values() if v is not None),
            "steps": steps,
            "wall_s": wall_s,
            "details": details or {},
        }
    )


def all_finite(series: dict) -> bool:
    """Every floating value of every series is finite."""
    for v in series.values():
        a = np.asarray(v)
        if np.issubdtype(a.dtype, np.inexact) and not np.all(np.isfinite(a)):
            return False
    return True


def peak_overlap(gap, v_extreme, dt: float) -> float:
    """Upper bound [m] of the largest overlap between consecutive records
    (module doc): ``gap`` (T,) [m] sphere-plane gaps, ``v_extreme`` (T,) [m/s]
    the largest |normal speed| over each step's substeps."""
    g = np.asarray(gap, float)
    lip = float(np.max(np.abs(v_extreme)))
    pairs = 0.5 * (-g[1:] - g[:-1] + lip * dt) if g.size > 1 else -g
    return float(max(np.max(-g), np.max(pairs)))


def energy_bound_ok(energy, work, tol: float = ENERGY_TOL) -> tuple[bool, float]:
    """``(ok, worst)``: E(t) <= E(0) + W(t) + tol (E(0) + max W) at every
    record; ``worst`` is max (E - E(0) - W) / (E(0) + max W) (negative: slack)."""
    e, w = np.asarray(energy, float), np.asarray(work, float)
    scale = max(e[0] + max(float(np.max(w)), 0.0), 1e-300)
    worst = float(np.max(e - e[0] - w)) / scale
    return worst <= tol, worst


def in_domain_ok(pos, lo, hi, bounded) -> bool:
    """Centres ``pos`` (T, N, d) or (T, d) within [lo, hi] on the ``bounded`` axes."""
    p = np.asarray(pos, float)
    b = np.asarray(bounded, bool)
    lo, hi = np.asarray(lo, float)[b], np.asarray(hi, float)[b]
    q = p[..., b]
    return bool(np.all(q >= lo) and np.all(q <= hi))


def sphere_energy(series: dict, radius: float, rho_p: float, rho_f: float, g) -> tuple:
    """One sphere's ``(E, W)`` series (module doc) from its ``velocity``,
    ``position`` and the recorded fluid kinetic energy ``fluid_ke`` [J]."""
    vol = 4.0 / 3.0 * math.pi * radius**3
    v = np.asarray(series["velocity"], float)
    x = np.asarray(series["position"], float)
    e = 0.5 * (rho_p - rho_f) * vol * np.sum(v * v, -1) + np.asarray(series["fluid_ke"])
    w = (rho_p - rho_f) * vol * ((x - x[0]) @ np.asarray(g, float))
    return e, w

"""Running a registered scene to its end for a stress case, with the series
the generic checks need (:mod:`.checks`)."""

from __future__ import annotations

import time

import jax.numpy as jnp
import numpy as np

from ..coupling.assemble import make_simulation
from ..coupling.rollout import run_simulation
from ..scenes import registry
from . import checks


def fluid_kinetic_energy(u, grid, rho):
    """``1/2 rho sum_a sum |u_a|^2 dV`` [J] (cell-centre volumes; ``2 pi r dr dz``
    per radius on the axisymmetric grid)."""
    vol = grid.cell_volumes(u[0].dtype)
    return 0.5 * rho * sum(jnp.sum(c * c * vol) for c in u)


def sphere_observe(sim, rho_f):
    """The settling/rebound series (:func:`ibmdem_jax.scenes.settling.observe`)
    plus ``fluid_ke`` [J]."""
    from ..scenes.settling import observe

    def obs(s):
        out = observe(s)
        out["fluid_ke"] = fluid_kinetic_energy(s.fluid.u, sim.grid, rho_f)
        return out

    return obs


def run_sphere(name: str, **values):
    """Resolve, build and run one single-sphere scene (``settling``/``rebound``)
    to its end: ``(p, scene, sim, series, wall_s)``."""
    spec = registry.get(name)
    p = spec.resolve(**values)
    scene = spec.build(p)
    t0 = time.perf_counter()
    sim = make_simulation(scene)
    _, series = run_simulation(
        sim, sphere_observe(sim, p["rho_f"]), progress=False, walls=scene.walls
    )
    return p, scene, sim, series, time.perf_counter() - t0


def sphere_checks(p, scene, sim, series, gravity=None) -> tuple[dict, dict]:
    """The generic checks of one sphere over its free phase: ``(checks, details)``."""
    n0 = sim.n_pre
    free = {k: np.asarray(v)[n0:] for k, v in series.items()}
    R = p["diameter"] / 2
    g = np.asarray(scene.gravity.g if gravity is None else gravity, float)
    e, w = checks.sphere_energy(free, R, p["rho_p"], p["rho_f"], g)
    e_ok, worst = checks.energy_bound_ok(e, w)
    vz = np.maximum(np.abs(free["vz_min"]), np.abs(free["vz_max"]))
    peak = checks.peak_overlap(free["gap"], vz, sim.dt)
    lengths = np.asarray(scene.domain.lengths, float)
    d = len(lengths)
    if scene.domain.geometry == "axisymmetric":
        lo, hi, bounded = np.zeros(d), lengths, (False, True)
    else:
        per = np.asarray(scene.domain.periodic, bool)
        lo, hi, bounded = np.zeros(d), lengths, ~per
    out = {
        "finite": checks.all_finite(series),
        "energy_bounded": e_ok,
        "in_domain": checks.in_domain_ok(free["position"], lo, hi, bounded),
        "overlap_small": peak / R < checks.MAX_OVERLAP,
    }
    details = {
        "energy_excess": worst,
        "peak_overlap_over_R": peak / R,
        "min_gap_over_R": float(np.min(free["gap"])) / R,
        "dt": sim.dt,
        "substeps": sim.n_sub,
        "steps": sim.n_steps,
    }
    return out, details

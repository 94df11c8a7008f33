"""Stress cases of contacts and grid geometry: a very stiff dry impact
(scene ``collision``) and a sphere on or across the periodic faces of a
triply periodic box (scene ``drag-periodic``, Stokes flow, the reference
Hasimoto / Sangani-Acrivos drag of a simple cubic array)."""

from __future__ import annotations

import time

import equinox as eqx
import numpy as np

from ..scenes import registry
from . import checks


def stiff_contact(t_c: float = 1e-6, e_max: float = 0.97) -> dict:
    """A dry steel sphere (R = 1 mm) hits a wall at 1 m/s with contact time
    ``t_c``: the DEM step is t_c / steps_per_tc (20 substeps per t_c, chosen
    from t_c). Restitution within 2 % of e_max; overlap (every DEM step
    recorded) < 5 % R; kinetic energy after <= before."""
    spec = registry.get("collision")
    p = spec.resolve(t_c=t_c, e_max=e_max, target="wall")
    t0 = time.perf_counter()
    res = spec.run(spec.build(p), p, progress=False)
    wall = time.perf_counter() - t0
    m, s = res.metrics, res.series
    v1 = np.asarray(s["v1"])
    ke = np.sum(v1 * v1, -1)
    z = np.asarray(res.state.particles.pos)[:, 2]
    gen = {
        "finite": checks.all_finite(s),
        "energy_bounded": bool(np.all(ke <= ke[0] * (1 + 1e-9))),
        "in_domain": bool(np.all(z > 0)),
        "overlap_small": m["max_overlap_ratio"] < checks.MAX_OVERLAP,
    }
    ratio = m["restitution"] / e_max
    gen["expectation"] = abs(ratio - 1) < 0.02
    det = dict(m, e_max=e_max, t_c=t_c, dem_dt=m["dt"], steps_per_tc=p["substeps"])
    return checks.record(
        f"stiff dry contact t_c = {t_c:g} s",
        "e / e_max",
        ratio,
        "-",
        "restitution within 2 % of e_max; overlap < 5 % R",
        gen,
        det,
        res.steps,
        wall,
    )


def _drag_run(position_cells=None, **values):
    """Run ``drag-periodic`` with the sphere centre moved to ``position_cells``
    (cell units from the origin, i.e. on faces for integers): ``(p, result, wall)``."""
    spec = registry.get("drag-periodic")
    p = spec.resolve(**values)
    scene = spec.build(p)
    if position_cells is not None:
        h = scene.domain.lengths[0] / scene.domain.cells[0]
        pos = np.asarray(position_cells, float)[None] * h
        scene = eqx.tree_at(lambda s: s.particles.position, scene, pos)
    t0 = time.perf_counter()
    res = spec.run(scene, p, progress=False)
    return p, scene, res, time.perf_counter() - t0


def periodic_corner(resolution: int = 8) -> dict:
    """A sphere (D/dx = 8, cube 3 D) translated along x with its centre on
    the periodic faces y = 0 and z = 0 (the box edge: its support wraps
    round two periodic axes at once), crossing the face x = 0 - the box
    corner - at 3/4 of the run (Stokes flow, fluid at rest on average). The
    drag is continuous across the crossing: the largest step-to-step change
    over the measured half is < 0.5 % of the mean drag; the drag matches
    Hasimoto within 3 % (the acceptance bound of the centred sphere)."""
    n = 3 * resolution
    values = dict(resolution=resolution, box_over_d=3.0, U=0.0, viscous_times=12.0)
    spec = registry.get("drag-periodic")
    p0 = spec.resolve(**values)
    # speed: half a box over the run, so the centre crosses x = 0 (== L) at 3/4
    from ..scenes.drag_periodic import _timing

    h = p0["diameter"] / resolution
    dt, n_steps = _timing(p0, h, n * h)
    v = 0.5 * n * h / (dt * n_steps)
    x0 = n - 0.375 * n  # cells
    p, scene, res, wall = _drag_run((x0, 0.0, 0.0), **values, sphere_velocity=v)
    m, s = res.metrics, res.series
    f = np.asarray(s["drag"])[:, 0]
    m0 = len(f) // 2
    tail = f[m0:]
    jump = float(np.max(np.abs(np.diff(tail))) / abs(np.mean(tail)))
    x = np.asarray(s["x"])
    crossed = bool(np.any(x[m0:] >= n * h) or np.any(np.diff(x[m0:]) < 0))
    k_ratio = m["drag_over_stokes"] / m["hasimoto"]
    gen = {
        "finite": checks.all_finite(s),
        "energy_bounded": None,  # prescribed motion: energy is put in
        "in_domain": None,  # periodic on every axis
        "overlap_small": None,  # no contact
        "expectation": crossed and jump < 5e-3 and abs(k_ratio - 1) < 0.03,
    }
    det = dict(
        max_step_jump=jump,
        force_oscillation=m["force_oscillation"],
        drag_over_hasimoto=k_ratio,
        crossed_corner=crossed,
        cells_crossed=m["cells_crossed"],
        sphere_velocity=v,
        x_start_cells=x0,
    )
    return checks.record(
        "periodic corner crossing (centre on y, z faces)",
        "max step jump of drag / mean",
        jump,
        "-",
        "drag continuous across the periodic corner (jump < 0.5 %), within 3 % of Hasimoto",
        gen,
        det,
        res.steps,
        wall,
    )


def centre_on_face(resolution: int = 8) -> dict:
    """A fixed sphere in the periodic cube (D/dx = 8, L = 3 D) with its centre
    exactly on the box corner (0, 0, 0) - on a cell face of every axis and on
    every periodic face - against the same sphere centred in a cell: the
    drag agrees within 1 % (a periodic array is translation invariant; the
    grid dependence measured at D/dx 8 is 0.3 %) and matches Hasimoto within 3 %."""
    n = 3 * resolution
    values = dict(resolution=resolution, box_over_d=3.0)
    _, _, a, wa = _drag_run((0.0, 0.0, 0.0), **values)
    _, _, b, wb = _drag_run((n / 2 + 0.5,) * 3, **values)
    ka, kb = a.metrics["drag_over_stokes"], b.metrics["drag_over_stokes"]
    diff = abs(ka / kb - 1)
    gen = {
        "finite": checks.all_finite(a.series) and checks.all_finite(b.series),
        "energy_bounded": None,  # a fixed sphere in a driven flow
        "in_domain": None,
        "overlap_small": None,
        "expectation": diff < 0.01 and abs(ka / a.metrics["hasimoto"] - 1) < 0.03,
    }
    det = dict(k_corner=ka, k_cell_centre=kb, hasimoto=a.metrics["hasimoto"])
    return checks.record(
        "centre exactly on cell faces (periodic corner)",
        "abs(K_face / K_centre - 1)",
        diff,
        "-",
        "drag independent of the centre's place (< 1 %), within 3 % of Hasimoto",
        gen,
        det,
        a.steps,
        wa + wb,
    )

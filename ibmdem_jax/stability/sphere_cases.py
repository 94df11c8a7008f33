"""Stress cases of one sphere in a liquid: settling at high Reynolds number,
rebound over Stokes numbers, tiny roughness, float32 against float64,
density ratios (scenes ``settling`` and ``rebound``, axisymmetric tier: one
sphere moving along the axis of a no-slip cylinder, :mod:`ibmdem_jax.scenes.settling`).

Each function runs its case to the end and returns a :func:`.checks.record`.
"""

from __future__ import annotations

import math
import time
import types

import numpy as np

from ..correlations import (
    confined_schiller_naumann_velocity,
    schiller_naumann_velocity,
    tube_factor,
)
from ..scenes.rebound import rebound_metrics
from . import checks
from .runs import run_sphere, sphere_checks

#: Cylinder radius / D of the settling cases: the Stokes wall factor there is
#: K = 1.056, the bound on the confinement error of the reference at any Re.
SETTLING_CYLINDER = 20.0


def _cylinder_box(r_out: float, height: float) -> tuple:
    """The (Lx, Ly, Lz) duct whose axisymmetric cylinder has radius ``r_out``."""
    side = r_out * math.sqrt(math.pi)
    return (side, side, height)


def settling_mu(re: float, D: float, rho_p: float, rho_f: float) -> float:
    """Viscosity [Pa s] at which the unbounded Schiller-Naumann terminal
    Reynolds number rho_f U D / mu is ``re`` (bisection in log mu)."""
    lo, hi = 1e-7, 1e3
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        r = rho_f * schiller_naumann_velocity(D, rho_p, rho_f, mid) * D / mid
        lo, hi = (mid, hi) if r > re else (lo, mid)
    return math.sqrt(lo * hi)


def settling_re(
    re: float, resolution: int = 10, advection: str = "central", geometry: str = "axisymmetric"
) -> dict:
    """A sphere (D = 2 mm, rho_p/rho_f = 4) at the viscosity of terminal
    Reynolds number ``re``: moved at 0.9 x the reference speed over 3 D (its
    wake forms), then free over 10 D (3D: 7 D); the terminal velocity (mean
    over the last quarter of the free records) against Schiller-Naumann
    divided by a wall factor K.

    ``advection``: ``'central'`` or the upwind-biased ``'van_leer'`` (MUSCL,
    both tiers). ``axisymmetric``: on the axis
    of a no-slip cylinder of radius 20 D, K = 1.056 (Stokes; at higher Re the
    walls, far outside the Oseen length D/Re, matter less, so K bounds the
    reference's confinement error). ``3d``: a box 6 D x 6 D periodic
    laterally (a square array of spheres: blockage pi/144 = 2.2 % of the
    cross-section), 16 D tall, K = 1 (unbounded)."""
    D, rho_p, rho_f = 2e-3, 4000.0, 1000.0
    mu = settling_mu(re, D, rho_p, rho_f)
    axi = geometry == "axisymmetric"
    K = tube_factor(0.5 / SETTLING_CYLINDER) if axi else 1.0
    u_ref = confined_schiller_naumann_velocity(D, rho_p, rho_f, mu, K)
    u_sn = schiller_naumann_velocity(D, rho_p, rho_f, mu)
    height = (20 if axi else 16) * D
    t_free = (10 if axi else 7) * D / u_ref
    box = _cylinder_box(SETTLING_CYLINDER * D, height) if axi else (6 * D, 6 * D, height)
    p, scene, sim, series, wall = run_sphere(
        "settling",
        diameter=D,
        rho_p=rho_p,
        rho_f=rho_f,
        mu=mu,
        box=box,
        lateral="wall" if axi else "periodic",
        top="wall",
        geometry=geometry,
        advection=advection,
        release_height=height - 2 * D,
        release_velocity=0.9 * u_ref,
        approach_length=3 * D,
        resolution=resolution,
        t_end=3 * D / (0.9 * u_ref) + t_free,
        diffusion_number=1.0,
    )
    gen, det = sphere_checks(p, scene, sim, series)
    v = -np.asarray(series["velocity"])[sim.n_pre :, -1]
    tail = v[int(0.75 * len(v)) :]
    vt = float(np.mean(tail))
    half = len(tail) // 2
    drift = float(abs(np.mean(tail[half:]) - np.mean(tail[:half])) / vt)
    ratio = vt / u_ref
    gen["expectation"] = abs(ratio - 1) < 0.10 and drift < 0.02
    det.update(
        reynolds=rho_f * vt * D / mu,
        target_reynolds=re,
        mu=mu,
        terminal_velocity=vt,
        reference_velocity=u_ref,
        unbounded_schiller_naumann=u_sn,
        wall_factor=K,
        ratio_to_unbounded=vt / u_sn,
        tail_drift=drift,
        resolution=resolution,
        advection=advection,
    )
    return checks.record(
        f"settling Re {re:g} ({geometry}, {advection}, D/dx {resolution})",
        "v_t / v_SN,confined",
        ratio,
        "-",
        "stable; v_t within 10 % of Schiller-Naumann / K_wall, steady (tail drift < 2 %)",
        gen,
        det,
        sim.n_steps,
        wall,
    )


def _rebound_case(st: int, resolution: int, **extra) -> dict:
    """Scene values of the Gondret case ``st`` on the axisymmetric tier
    (:func:`ibmdem_jax.jobs.rebound_sweep.case_params`)."""
    from ..jobs.rebound_sweep import case_params

    return case_params(st, resolution, "axisymmetric", **extra)


def stokes_sweep(mus=(1.0, 0.1, 0.01, 1e-3), resolution: int = 12) -> dict:
    """A 3 mm steel sphere moved at 0.585 m/s over 2 D and released 2 D above
    the wall (the St = 152 set-up) in liquids of viscosity ``mus`` [Pa s]
    (St = rho_p v D / (9 mu) = 1.5 .. 1500 at the approach speed), one
    batched rollout (:func:`ibmdem_jax.scenes.batch.simulate_batch`). Measured
    St is that of the impact (rebound metrics). Expectations: no rebound
    below St 10, read off the trajectory as the experiments read it
    (restitution < 0.05; the most viscous sphere creeps and never reverses);
    the contact-scale restitution (substep extrema) rises with St (by more
    than -0.02 between neighbours) and exceeds 0.9 e_max at the top.
    Measured (D/dx 12): St 1.5 (never reaches the wall), 8.9 (trajectory e
    0.032, contact scale 0.107), 147 (0.70, 0.86), 1556 (0.74, 0.96)."""
    from ..scenes import registry
    from ..scenes.batch import simulate_batch
    from .runs import sphere_observe

    spec = registry.get("rebound")
    sets = [spec.resolve(**_rebound_case(152, resolution, mu=mu)) for mu in mus]
    t0 = time.perf_counter()
    series, metrics, info = simulate_batch(
        "rebound", sets, progress=False, observe=lambda sim: sphere_observe(sim, sets[0]["rho_f"])
    )
    wall = time.perf_counter() - t0
    e_max = sets[0]["e_max"]
    scenes = [spec.build(p) for p in sets]
    sim = types.SimpleNamespace(**{k: info[k] for k in ("n_pre", "dt", "n_sub", "n_steps")})
    rows, gen = [], {"finite": not info["failures"]}
    for p, sc, s, m in zip(sets, scenes, series, metrics):
        c, d = sphere_checks(p, sc, sim, s)
        for k, v in c.items():
            gen[k] = gen.get(k, True) and v
        rows.append(
            dict(
                mu=p["mu"],
                stokes_dry=m.get("stokes_dry"),
                reached_wall=m.get("reached_wall"),
                rebounded=m.get("rebounded"),
                contact_restitution=m.get("contact_restitution"),
                restitution=m.get("restitution"),
                peak_overlap_over_R=d["peak_overlap_over_R"],
                energy_excess=d["energy_excess"],
            )
        )
    st = np.array([r["stokes_dry"] for r in rows], float)
    ec = np.array([r["contact_restitution"] or 0.0 for r in rows], float)
    low = st < 10
    order = np.argsort(st)
    top = int(order[-1])
    e_traj = np.array([r["restitution"] or 0.0 for r in rows], float)
    gen["expectation"] = bool(
        np.all(e_traj[low] < 0.05) and np.all(np.diff(ec[order]) > -0.02) and ec[top] / e_max > 0.9
    )
    det = dict(
        members=rows,
        e_over_emax_top=ec[top] / e_max,
        trajectory_e_over_emax_top=(rows[top]["restitution"] or 0.0) / e_max,
        stokes_range=[float(st.min()), float(st.max())],
        dt=info["dt"],
        substeps=info["n_sub"],
        resolution=resolution,
    )
    return checks.record(
        f"rebound St {st.min():.2g}..{st.max():.3g} (mu {max(mus):g}..{min(mus):g} Pa s)",
        "e_contact / e_max at top St",
        ec[top] / e_max,
        "-",
        "no rebound below St 10 (e < 0.05); e rises with St to > 0.9 e_max; stable when viscous",
        gen,
        det,
        info["n_steps"],
        wall,
    )


def rebound_one(name: str, values: dict, figure: str, expect, expectation: str):
    """Run the rebound ``values``; ``expect(metrics, details) -> (ok, value)``."""
    p, scene, sim, series, wall = run_sphere("rebound", **values)
    gen, det = sphere_checks(p, scene, sim, series)
    m = rebound_metrics(series, p, sim.n_pre)
    det.update({k: m.get(k) for k in ("stokes_dry", "restitution", "contact_restitution")})
    det.update(rebounded=m.get("rebounded"), reached_wall=m.get("reached_wall"))
    ok, value = expect(m, det)
    gen["expectation"] = ok
    return checks.record(name, figure, value, "-", expectation, gen, det, sim.n_steps, wall)


def roughness(eta: float = 1e-6, resolution: int = 12) -> dict:
    """The St = 27 Gondret rebound with eta/R = ``eta`` and lubrication on:
    the film force ~ 1/gap is regularised only at eta R = 3 nm."""
    values = _rebound_case(27, resolution, eta=eta)
    return rebound_one(
        f"roughness eta/R = {eta:g} (St 27, lubrication)",
        values,
        "min gap / R",
        lambda m, d: (d["min_gap_over_R"] > -0.05 and m["reached_wall"], d["min_gap_over_R"]),
        "stable; no tunnelling: min gap > -0.05 R (peak overlap bound < 0.05 R)",
    )


def precision(resolution: int = 12) -> dict:
    """The St = 152 Gondret rebound in float32 and float64: restitution
    (read off the trajectory) within 2 %."""
    out = {}
    for dt in ("float64", "float32"):
        out[dt] = rebound_one(
            dt,
            _rebound_case(152, resolution, dtype=dt),
            "e",
            lambda m, d: (m["rebounded"], m["restitution"]),
            "",
        )
    e64, e32 = (out[k]["figure"]["value"] for k in ("float64", "float32"))
    gen = {
        k: out["float64"]["checks"][k] and out["float32"]["checks"][k]
        for k in out["float64"]["checks"]
    }
    rel = abs(e32 / e64 - 1)
    gen["expectation"] = gen.pop("expectation") and rel < 0.02
    det = {
        "e_float64": e64,
        "e_float32": e32,
        "float64": out["float64"]["details"],
        "float32": out["float32"]["details"],
    }
    return checks.record(
        f"St 152 rebound float32 vs float64 (D/dx {resolution})",
        "abs(e32 / e64 - 1)",
        rel,
        "-",
        "float32 restitution within 2 % of float64",
        gen,
        det,
        out["float64"]["steps"],
        out["float64"]["wall_s"] + out["float32"]["wall_s"],
    )


def contact_start(resolution: int = 10) -> dict:
    """A sphere (D = 2 mm, rho_p/rho_f = 4, mu = 0.1 Pa s) released at rest
    exactly touching the bottom wall (gap 0) with lubrication: it stays
    there (no launch: upward speed < 1 % of the Stokes settling speed)."""
    D = 2e-3
    values = dict(
        diameter=D,
        rho_p=4000.0,
        rho_f=1000.0,
        mu=0.1,
        box=(6 * D, 6 * D, 6 * D),
        lateral="wall",
        top="wall",
        geometry="axisymmetric",
        release_height=D / 2,
        resolution=resolution,
        t_end=0.02,
    )
    p, scene, sim, series, wall = run_sphere("settling", **values)
    gen, det = sphere_checks(p, scene, sim, series)
    u_st = 3000 * 9.81 * D * D / (18 * 0.1)
    up = float(np.max(np.asarray(series["vz_max"]))) / u_st
    gen["expectation"] = up < 0.01 and abs(det["min_gap_over_R"]) < 0.01
    det.update(max_up_over_stokes=up, final_gap_over_R=float(series["gap"][-1]) / (D / 2))
    return checks.record(
        "sphere starting in contact (gap 0)",
        "max v_up / v_Stokes",
        up,
        "-",
        "stays on the wall: upward speed < 1 % of v_Stokes, |gap| < 0.01 R",
        gen,
        det,
        sim.n_steps,
        wall,
    )


def rebound_inviscid(mu: float = 1.5e-4, resolution: int = 12) -> dict:
    """The St = 152 set-up at mu = ``mu`` (St = rho_p v D / (9 mu) ~ 1e4 at
    the approach speed; Re = rho_f v D / mu ~ 1.1e4, far beyond what D/dx 12
    resolves): it must stay stable, and the contact-scale restitution, with
    the fluid barely resisting, exceeds 0.9 e_max."""
    values = _rebound_case(152, resolution, mu=mu)
    return rebound_one(
        f"rebound St ~ 1e4 (mu = {mu:g} Pa s)",
        values,
        "e_contact / e_max",
        lambda m, d: (
            m["contact_restitution"] / values["e_max"] > 0.9,
            m["contact_restitution"] / values["e_max"],
        ),
        "stable at Re ~ 1e4; contact restitution > 0.9 e_max",
    )

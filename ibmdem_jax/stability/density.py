"""Stress cases over the density ratio rho_p / rho_f: settling and rebound of
one sphere (axisymmetric tier), each set one batched rollout
(:func:`ibmdem_jax.scenes.batch.simulate_batch`: the members differ in
rho_p only), one record per ratio."""

from __future__ import annotations

import functools
import time
import types

import numpy as np

from ..correlations import confined_schiller_naumann_velocity, tube_factor
from ..scenes import registry
from ..scenes.batch import simulate_batch
from ..scenes.rebound import rebound_metrics
from . import checks
from .runs import sphere_checks, sphere_observe
from .sphere_cases import _cylinder_box, _rebound_case

#: The density ratios of the rows.
RATIOS = (0.5, 1.0, 1.5, 2.6, 8.0, 100.0)


def _failed(case: str, figure: str, expectation: str, err, n_steps: int, wall: float):
    """The record of a member whose run stopped (its SimulationError)."""
    det = {"error": str(err).splitlines()[0][:400], "step": getattr(err, "step", None)}
    gen = dict.fromkeys(("finite", "energy_bounded", "in_domain", "overlap_small"), None)
    gen.update(finite=False, expectation=False)
    return checks.record(case, figure, float("nan"), "-", expectation, gen, det, n_steps, wall)


def _batch(name: str, sets: list[dict]):
    spec = registry.get(name)
    t0 = time.perf_counter()
    series, metrics, info = simulate_batch(
        name, sets, progress=False, observe=lambda sim: sphere_observe(sim, sets[0]["rho_f"])
    )
    wall = time.perf_counter() - t0
    sim = types.SimpleNamespace(**{k: info[k] for k in ("n_pre", "dt", "n_sub", "n_steps")})
    scenes = [spec.build(p) for p in sets]
    return series, metrics, info, sim, scenes, wall


@functools.lru_cache(maxsize=2)
def settling(ratios=RATIOS, resolution: int = 10) -> dict:
    """Spheres (D = 2 mm) of density ratio ``ratios`` released at rest on the
    axis of a no-slip cylinder of radius 4 D, 16 D tall, 11 D above the
    bottom, in one liquid (mu = 1.27 Pa s: terminal Re = 0.2 at ratio 100,
    less below, so the walls lie inside the Oseen length D/Re and the Stokes
    wall factor K = 1.35 applies), for 5 relaxation times (rho_p + rho_f/2)
    D^2 / (18 mu) of the heaviest. The mean vertical velocity over the last
    quarter: heavy spheres settle and light ones rise at Schiller-Naumann /
    K within 10 %; the neutral one does not move (|v| < 1 % of the ratio-2
    sphere's speed). Returns ratio -> record."""
    D, rho_f, mu = 2e-3, 1000.0, 1.27
    r_out, height = 4 * D, 16 * D
    K = tube_factor(0.5 * D / r_out)
    tau = (max(ratios) + 0.5) * rho_f * D * D / (18 * mu)
    spec = registry.get("settling")
    base = dict(
        diameter=D,
        rho_f=rho_f,
        mu=mu,
        box=_cylinder_box(r_out, height),
        lateral="wall",
        top="wall",
        geometry="axisymmetric",
        release_height=11 * D,
        resolution=resolution,
        t_end=5 * tau,
        diffusion_number=1.0,
    )
    sets = [spec.resolve(**base, rho_p=r * rho_f) for r in ratios]
    series, _, info, sim, scenes, wall = _batch("settling", sets)
    u2 = confined_schiller_naumann_velocity(D, 2 * rho_f, rho_f, mu, K)
    failed = {e.member: e for e in info["failures"]}
    out = {}
    for i, (r, p, sc, ser) in enumerate(zip(ratios, sets, scenes, series)):
        if i in failed:
            out[r] = _failed(
                f"settling rho_p/rho_f = {r:g}",
                "v / v_SN,confined",
                "stable",
                failed[i],
                sim.n_steps,
                wall / len(ratios),
            )
            continue
        gen, det = sphere_checks(p, sc, sim, ser)
        vz = np.asarray(ser["velocity"])[:, -1]
        v = float(np.mean(vz[int(0.75 * len(vz)) :]))
        if r == 1.0:
            value, ok = abs(v) / u2, abs(v) / u2 < 0.01
            figure, expect = (
                "abs(v) / v(ratio 2)",
                "neutral: no net settling (|v| < 1 % of v(ratio 2))",
            )
        else:
            u = confined_schiller_naumann_velocity(D, r * rho_f, rho_f, mu, K)
            value = (-v if r > 1 else v) / u
            ok = abs(value - 1) < 0.10
            figure = "v / v_SN,confined"
            expect = ("settles" if r > 1 else "rises") + " at Schiller-Naumann / K (10 %)"
        gen["expectation"] = ok
        det.update(
            ratio=r,
            velocity=v,
            mu=mu,
            wall_factor=K,
            reynolds=rho_f * abs(v) * D / mu,
            relaxation_time_heaviest=tau,
            batch_wall_s=wall,
        )
        out[r] = checks.record(
            f"settling rho_p/rho_f = {r:g}",
            figure,
            value,
            "-",
            expect,
            gen,
            det,
            sim.n_steps,
            wall / len(ratios),
        )
    return out


@functools.lru_cache(maxsize=2)
def rebound(ratios=RATIOS, resolution: int = 12) -> dict:
    """The St = 152 Gondret set-up (D = 3 mm moved at 0.585 m/s over 2 D,
    released 2 D above the wall, mu = 0.0100 Pa s) with spheres of density
    ratio ``ratios`` (St = 9 .. 1800 at the approach speed): stable, no tunnelling; no rebound
    below St 10 (trajectory e < 0.05, as in :func:`.sphere_cases.stokes_sweep`),
    the contact-scale restitution below e_max and rising with the ratio
    (by more than -0.02 between neighbours). Returns ratio -> record."""
    spec = registry.get("rebound")
    base = _rebound_case(152, resolution)
    sets = [spec.resolve(**dict(base, rho_p=r * base["rho_f"])) for r in ratios]
    series, metrics, info, sim, scenes, wall = _batch("rebound", sets)
    e_max = base["e_max"]
    failed = {e.member: e for e in info["failures"]}
    ec = []
    rows = []
    for i, (p, ser) in enumerate(zip(sets, series)):
        m = {} if i in failed else rebound_metrics(ser, p, sim.n_pre, label="")
        rows.append(m)
        ec.append((m.get("contact_restitution") or 0.0) if m.get("reached_wall") else 0.0)
    ok = [i not in failed for i in range(len(ratios))]
    rising = bool(np.all(np.diff(np.asarray(ec)[ok]) > -0.02))
    out = {}
    for i, (r, p, sc, ser, m, e) in enumerate(zip(ratios, sets, scenes, series, rows, ec)):
        if i in failed:
            out[r] = _failed(
                f"rebound rho_p/rho_f = {r:g}",
                "e_contact / e_max",
                "stable",
                failed[i],
                sim.n_steps,
                wall / len(ratios),
            )
            continue
        gen, det = sphere_checks(p, sc, sim, ser)
        st = m.get("stokes_dry") or 0.0
        e_traj = m.get("restitution") or 0.0
        gen["expectation"] = e <= e_max and (st >= 10 or e_traj < 0.05) and rising
        det.update(
            ratio=r,
            stokes_dry=st,
            contact_restitution=e,
            restitution=e_traj,
            reached_wall=m.get("reached_wall"),
            rebounded=m.get("rebounded"),
            contact_restitution_by_ratio=ec,
            batch_wall_s=wall,
        )
        out[r] = checks.record(
            f"rebound rho_p/rho_f = {r:g} (St {st:.3g})",
            "e_contact / e_max",
            e / e_max,
            "-",
            "stable; e below e_max, rising with the ratio; none below St 10",
            gen,
            det,
            sim.n_steps,
            wall / len(ratios),
        )
    return out

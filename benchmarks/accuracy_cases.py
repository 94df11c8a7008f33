"""Cases of the accuracy-against-cost benchmark.

Each case is a scene run described by a plain dict (``kind``, ``geometry``,
``resolution``, ...). :func:`run_isolated` runs one case in a fresh Python
process so that its wall time includes compilation (what a user waits for)
and its peak resident memory (``ru_maxrss``; on the CPU the XLA buffers live
in host memory) is its own.

References:

- rebound: Gondret et al. 2002 (package data ``ibmdem_jax/_data/gondret2002``): the first
  apex measured on the digitised trajectory, and the RMS gap misfit over the
  measured times after contact (simulation aligned at its first contact);
- settling (Re ~ 0.2, sphere on the axis of a duct / cylinder with no-slip
  walls): Stokes drag times the confinement factor. The walls lie well inside
  the Oseen length nu/U = D/Re = 5 D, so the Stokes wall factor applies and
  Schiller-Naumann's inertial factor (1 + 0.15 Re^0.687 = 1.05, an unbounded
  correction) does not. Cylinder (axisymmetric tier): Haberman & Sayre 1958,
  exact series; square duct (3D): the same series with the equivalent radius
  that reproduces Happel & Brenner's first-order duct coefficient 1.903
  (uncertain by ~2 %, see tests/ibm/test_settling.py).
"""

from __future__ import annotations

import json
import math
import pathlib
import resource
import subprocess
import sys
import time

import numpy as np

from ibmdem_jax.correlations import duct_factor, tube_factor
from ibmdem_jax.data import GONDRET_CASES, load_gondret, measured_rebound

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: The validated coupling (scene defaults) and the paper's literal model.
VALIDATED = dict(inertia="explicit", added_mass=0.5, wall_added_mass=True, lub_separation=0.24)
PAPER = dict(inertia="implicit", added_mass=0.0, wall_added_mass=False, lub_separation=1.0)


def measured_apex(st: int) -> float:
    """First rebound apex [m] of the digitised Gondret trajectory."""
    return measured_rebound(st)["apex_gap"]


def rebound_params(st: int, resolution: int, geometry="3d", width=4.0, **extra) -> dict:
    """Gondret case ``st``: box width x width x 7 D (lateral no-slip walls, so
    both tiers run the same case), prescribed approach at u_in over 2 D,
    release 2 D above the wall, the paper's contact parameters."""
    c = GONDRET_CASES[st]
    D = c["diameter"]
    p = dict(
        diameter=D,
        rho_p=7800.0,
        rho_f=c["rho_f"],
        mu=c["mu"],
        box=(width * D, width * D, 7 * D),
        lateral="wall",
        release_height=D / 2 + 4 * D,
        release_velocity=c["u_in"],
        approach_length=2 * D,
        resolution=resolution,
        e_max=0.97,
        t_c=1e-4,
        mu_c=0.25,
        eta=4e-4,
        lub_cutoff=0.5,
        t_end=0.11 if st == 152 else 0.1,
        geometry=geometry,
        **VALIDATED,
    )
    p.update(extra)
    return p


def gap_misfit(st: int, t_contact: float, t_sim, gap_sim) -> float:
    """RMS (simulated - measured gap) / D over the measured times after contact."""
    t, g = load_gondret(st)
    ts = np.asarray(t_sim) - t_contact
    sel = (t > 0) & (t < ts[-1])
    if not np.any(sel) or not math.isfinite(t_contact):
        return float("nan")
    gs = np.interp(t[sel], ts, np.asarray(gap_sim))
    return float(np.sqrt(np.mean((gs - g[sel]) ** 2)) / GONDRET_CASES[st]["diameter"])


# settling: D = 2 mm, rho_p/rho_f = 4, mu = 0.2 Pa s (Re ~ 0.2), duct side 5 D
SETTLING = dict(D=2e-3, rho_p=4000.0, rho_f=1000.0, mu=0.2, side=10e-3)


def settling_params(resolution: int, geometry="3d", **extra) -> dict:
    s = SETTLING
    p = dict(
        diameter=s["D"],
        rho_p=s["rho_p"],
        rho_f=s["rho_f"],
        mu=s["mu"],
        box=(s["side"], s["side"], 2.5 * s["side"]),
        lateral="wall",
        top="wall",
        release_height=1.25 * s["side"] + 0.3 * s["D"],
        resolution=resolution,
        t_end=3 * s["D"] ** 2 * s["rho_f"] / s["mu"],
        diffusion_number=0.5,
        geometry=geometry,
    )
    p.update(extra)
    return p


def settling_reference(geometry: str, r_out: float | None = None) -> float:
    """Stokes terminal velocity times 1/K (module doc) [m/s]."""
    s = SETTLING
    a = s["D"] / 2
    if geometry == "axisymmetric":
        k = tube_factor(a / r_out)
    else:
        k = duct_factor(a, s["side"] / 2)
    return (s["rho_p"] - s["rho_f"]) * 9.81 * s["D"] ** 2 / (18 * s["mu"] * k)


def run_case(case: dict) -> dict:
    """Run one case in this process; returns metrics, errors, wall time, steps."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from ibmdem_jax.scenes import registry

    kind = case["kind"]
    extra = dict(case.get("extra", {}))
    if kind == "rebound":
        width = extra.pop("box_width", 4.0)
        p = rebound_params(case["st"], case["resolution"], case["geometry"], width, **extra)
    else:
        p = settling_params(case["resolution"], case["geometry"], **extra)
    spec = registry.get(kind)
    p = spec.resolve(**p)
    scene = spec.build(p)
    t0 = time.perf_counter()
    res = spec.run(scene, p, progress=False)
    wall = time.perf_counter() - t0
    m = {k: v for k, v in res.metrics.items() if isinstance(v, (bool, int, float))}
    out = dict(case, metrics=m, wall_s=wall, steps=res.steps)
    if kind == "rebound":
        apex = measured_apex(case["st"])
        out["measured_apex"] = apex
        out["error"] = m["apex_gap"] / apex - 1
        out["gap_rms_over_D"] = gap_misfit(
            case["st"], m["t_contact"], res.series["t"], res.series["gap"]
        )
        out["measured_restitution"] = measured_rebound(case["st"])["restitution"]
        if case.get("series"):
            out["series"] = {k: np.asarray(res.series[k]).tolist() for k in ("t", "gap")}
    elif not case.get("extra"):  # the reference holds for the default set-up only
        ref = settling_reference(case["geometry"], scene.domain.lengths[0])
        out["reference"] = ref
        out["error"] = m["terminal_velocity"] / ref - 1
    else:
        out["error"] = float("nan")
    return out


def run_sweep(res: int, n: int) -> dict:
    """The main job's batched sweep (one vmapped rollout of n Stokes numbers)."""
    from ibmdem_jax.jobs.rebound_sweep import batched_sweep

    t0 = time.perf_counter()
    rows, info = batched_sweep(res, n, progress=False)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "members": n, "resolution": res, "steps": info["n_steps"], "rows": rows}


def run_isolated(job: dict, timeout: float = 1800.0) -> dict:
    """:func:`run_case` (or :func:`run_sweep` for ``job['kind'] == 'sweep'``) in a
    child process; adds ``peak_rss_mb``."""
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.accuracy_cases", json.dumps(job)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"job {job} failed:\n{proc.stderr[-3000:]}")


if __name__ == "__main__":
    job = json.loads(sys.argv[1])
    if job["kind"] == "sweep":
        result = run_sweep(job["resolution"], job["members"])
    else:
        result = run_case(job)
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print("RESULT " + json.dumps(result, default=float))

"""Fit eta/R and e_max to one Gondret trajectory, predict the other: each tier.

    python benchmarks/run.py fit_gondret [--quick] [--tiers ode,axisymmetric] [--json FILE]

Calibrate on the St = 27 trajectory, validate on St = 152 with the fitted
values, and the other way round (like with like: both trajectories over the
first flight, from the contact to the next impact: St 27 the whole record,
St 152 up to 80 ms after contact). Each case is the main job's
(:func:`ibmdem_jax.jobs.rebound_sweep.case_params`: release 4 D above the
wall, prescribed approach over 2 D, 8 D cylinder / duct, the paper's contact
parameters as the start), ``t_end`` extended to cover the data. The misfit is
the RMS of ``(gap_model - gap_measured) / D`` at the measured times, the model
aligned at its contact instant (:mod:`ibmdem_jax.fit.residuals`), before
(the paper's e_max = 0.97, eta/R = 4e-4) and after the fit; the fit is
L-BFGS (:func:`ibmdem_jax.fit.fit`), with Gauss-Newton standard errors.
Resolved tier: D/dx = 10 (``--quick``: 6), float64.
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from benchmarks.common import RESULTS, machine, write_json

NAMES = ("eta", "e_max")
T_MAX = {27: None, 152: 0.08}


def _data(st):
    from ibmdem_jax.data import GONDRET_CASES, load_gondret
    from ibmdem_jax.fit.data import FitData
    from ibmdem_jax.fit.residuals import fit_window

    t, g = load_gondret(st)
    d = FitData("trajectory", {"t": t, "gap": g}, GONDRET_CASES[st]["file"], "package")
    return fit_window(d, T_MAX[st])


def _case(st, tier, res):
    from ibmdem_jax.jobs.rebound_sweep import case_params
    from ibmdem_jax.scenes import registry

    geometry = "axisymmetric" if tier == "ode" else tier
    extra = {"tier": "ode"} if tier == "ode" else {}
    return registry.get("rebound").resolve(**case_params(st, res, geometry), **extra)


def _rms(residuals, theta):
    r = np.asarray(jax.jit(residuals)(theta))
    return float(np.sqrt(np.mean(r**2)))


def run_tier(tier: str, res: int, max_iter: int, names=NAMES) -> list:
    from ibmdem_jax.fit import fit, get_tier

    rows = []
    for cal, val in ((27, 152), (152, 27)):
        p_cal, p_val = _case(cal, tier, res), _case(val, tier, res)
        r_cal, init = get_tier(tier)(p_cal, _data(cal), names)
        r_val, init_v = get_tier(tier)(p_val, _data(val), names)
        before = {"calibration": _rms(r_cal, init), "validation": _rms(r_val, init_v)}
        t0 = time.perf_counter()
        result = fit(r_cal, init, names, method="lbfgs", max_iter=max_iter)
        wall = time.perf_counter() - t0
        fitted = {**init_v, **result.fitted}
        after = {"calibration": _rms(r_cal, result.fitted), "validation": _rms(r_val, fitted)}
        rows.append(
            {
                "tier": tier,
                "calibrated_on": cal,
                "validated_on": val,
                "resolution": None if tier == "ode" else res,
                "initial": result.initial,
                "fitted": result.fitted,
                "standard_error": result.standard_error,
                "correlation": result.correlation,
                "iterations": result.iterations,
                "converged": result.converged,
                "fit_wall_s": wall,
                "rms_misfit_over_D_before": before,
                "rms_misfit_over_D_after": after,
            }
        )
        vals = ", ".join(
            f"{n} {result.fitted[n]:.4g} (+-{result.standard_error[n]:.2g})" for n in names
        )
        print(
            f"{tier:>12s} cal St {cal:3d}: {vals}; misfit cal {before['calibration']:.4f}"
            f" -> {after['calibration']:.4f}, val St {val} {before['validation']:.4f} -> "
            f"{after['validation']:.4f}; {wall:.1f} s",
            flush=True,
        )
    return rows


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py fit_gondret")
    ap.add_argument("--quick", action="store_true", help="resolved tier at D/dx = 6")
    ap.add_argument("--tiers", default="ode,axisymmetric")
    ap.add_argument("--max-iter", type=int, default=40)
    ap.add_argument("--params", default=",".join(NAMES), help="fitted names (eta,e_max)")
    ap.add_argument("--json", default=str(RESULTS / "fit_gondret.json"))
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    res = 6 if args.quick else 10
    names = tuple(args.params.split(","))
    out = {"machine": machine(), "names": list(names), "paper_eta_over_R": 4e-4, "rows": []}
    for tier in args.tiers.split(","):
        out["rows"] += run_tier(tier, res, args.max_iter, names)
    write_json(out, args.json)
    return out

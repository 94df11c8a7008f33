"""How far the ODE tier is from the resolved model: restitution against St.

    python benchmarks/run.py tier_gap [--quick] [--json FILE]

The main job's St = 152 case (3 mm steel sphere at 0.585 m/s, 8 D cylinder,
the paper's contact parameters), the viscosity setting St = rho_p u D /
(9 mu) = 15, 30, 60, 150, 400, 1000; the experiment-defined restitution
(:func:`ibmdem_jax.fit.predict_restitution`) on the ODE tier and on the
resolved axisymmetric tier (D/dx = 16, ``--quick`` 8; one vmapped batch),
with the wall time of each (compilation included, the curve's cost to a
user).
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from benchmarks.common import RESULTS, machine, write_json

STOKES = (15.0, 30.0, 60.0, 150.0, 400.0, 1000.0)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py tier_gap")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=str(RESULTS / "tier_gap.json"))
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    from ibmdem_jax.data import legendre_trend
    from ibmdem_jax.fit import predict_restitution
    from ibmdem_jax.jobs.rebound_sweep import case_params
    from ibmdem_jax.scenes import registry

    res = 8 if args.quick else 16
    base = dict(case_params(152, res, "axisymmetric"), t_end=0.045)
    spec = registry.get("rebound")
    out = {"machine": machine(), "resolution": res, "stokes": list(STOKES)}
    for tier, extra in (("ode", {"tier": "ode"}), ("axisymmetric", {})):
        t0 = time.perf_counter()
        e = predict_restitution(tier, spec.resolve(**base, **extra), STOKES)
        out[tier] = {"restitution": e.tolist(), "wall_s": time.perf_counter() - t0}
    ode, axi = np.asarray(out["ode"]["restitution"]), np.asarray(out["axisymmetric"]["restitution"])
    out["ode_minus_resolved"] = (ode - axi).tolist()
    out["trend_e_dry_exp(-35/St)"] = (0.97 * legendre_trend(np.asarray(STOKES))).tolist()
    for i, st in enumerate(STOKES):
        print(f"St {st:6.0f}: ode {ode[i]:.3f}  resolved {axi[i]:.3f}  diff {ode[i] - axi[i]:+.3f}")
    print(f"wall: ode {out['ode']['wall_s']:.1f} s, resolved {out['axisymmetric']['wall_s']:.1f} s")
    write_json(out, args.json)
    return out

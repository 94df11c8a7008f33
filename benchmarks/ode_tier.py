"""ODE tier: wall time of a restitution curve and the Gondret cases.

``python -m benchmarks.ode_tier`` prints (and writes ``results/ode_tier.json``):

- the wall time of :func:`ibmdem_jax.ode.restitution_curve` for 20 members
  (St 5..1000, D = 6 mm steel, u_in = 0.5 m/s), compilation excluded (median
  of repeats), and its e/e_max next to the fit exp(-35/St);
- the Gondret St = 27 and 152 runs of the ``rebound`` scene on the ODE tier
  (:func:`ibmdem_jax.ode.simulate_ode`, the set-up of
  ``accuracy_cases.rebound_params``), for ``lub_separation = 0`` (a
  cavitating film) and the paper's 1: first apex and restitution (scene reading and the
  trajectory reading of ``data.trajectory_restitution``) against the data.
"""

from __future__ import annotations

import json
import statistics
import time

import jax
import numpy as np

from benchmarks.accuracy_cases import gap_misfit, measured_apex, rebound_params
from benchmarks.common import RESULTS


def curve_timing(repeats: int = 5) -> dict:
    from ibmdem_jax.data import legendre_trend
    from ibmdem_jax.ode import restitution_curve

    st = np.geomspace(5.0, 1000.0, 20)
    t0 = time.perf_counter()
    c = jax.block_until_ready(restitution_curve(st))
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c = jax.block_until_ready(restitution_curve(st))
        times.append(time.perf_counter() - t0)
    return {
        "members": len(st),
        "first_call_s": first,
        "median_s": statistics.median(times),
        "stokes": st.tolist(),
        "e_over_emax": (np.asarray(c.restitution) / 0.97).tolist(),
        "e_film_over_emax": (np.asarray(c.restitution_film) / 0.97).tolist(),
        "legendre": legendre_trend(st).tolist(),
    }


def gondret(st: int, lub_separation: float) -> dict:
    from ibmdem_jax.data import experimental_restitution, trajectory_restitution
    from ibmdem_jax.ode import simulate_ode
    from ibmdem_jax.scenes import registry
    from ibmdem_jax.scenes.rebound import rebound_metrics

    spec = registry.get("rebound")
    p = spec.resolve(**rebound_params(st, 16, lub_separation=lub_separation))
    series, info = simulate_ode(p)
    m = rebound_metrics(series, p, info["n_pre"])
    t, gap = series["t"], series["gap"]
    return {
        "st": st,
        "lub_separation": lub_separation,
        "apex_mm": 1e3 * m["apex_gap"],
        "measured_apex_mm": 1e3 * measured_apex(st),
        "restitution": m["restitution"],
        "trajectory_restitution": trajectory_restitution(st, m["t_contact"], t, gap),
        "measured_restitution": experimental_restitution(st),
        "gap_rms_over_D": gap_misfit(st, m["t_contact"], t, gap),
        "solver_steps": info["solver_steps"],
    }


def main():
    jax.config.update("jax_enable_x64", True)
    out = {"curve": curve_timing()}
    out["gondret"] = [gondret(st, sep) for st in (27, 152) for sep in (0.0, 1.0)]
    print(f"curve: {out['curve']['median_s']:.3f} s for {out['curve']['members']} members")
    for g in out["gondret"]:
        print(
            f"St {g['st']} lub_separation {g['lub_separation']:g}: apex {g['apex_mm']:.2f} mm "
            f"(measured {g['measured_apex_mm']:.2f}), e {g['restitution']:.3f}, trajectory e "
            f"{g['trajectory_restitution']:.3f} (measured {g['measured_restitution']:.3f}), "
            f"gap rms/D {g['gap_rms_over_D']:.3f}"
        )
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "ode_tier.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

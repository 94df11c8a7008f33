"""What a gradient costs and how right it is: the resolved rebound, float64.

    python benchmarks/run.py gradient [--quick] [--json FILE]

On the axisymmetric tier (the case of ``tests/fit/test_resolved_gradients.py``:
a 3 mm steel sphere in oil, St ~ 75, approach, impact and rebound over
25 ms; D/dx = 8, ``--quick`` 6):

- ``fd_rel_error``: the largest relative difference between the reverse-mode
  Jacobian and central finite differences (relative step 1e-5) of the
  restitution, the apex and a trajectory misfit with respect to e_max,
  eta/R, t_c and mu;
- ``bwd_fwd_ratio``: the median time of ``value_and_grad`` of the fit
  objective (0.5 sum of squared misfits) over the median time of its forward
  run, timed in turns, for each adjoint (``ibmdem_jax.core.adjoint``);
- ``peak_memory_mb`` against the number of steps T (250, 1000, 4000;
  ``--quick`` 250, 1000): XLA's buffer assignment for the compiled
  ``value_and_grad`` of a T-step free rollout (arguments + outputs + temporaries
  - aliased), per adjoint, and the fitted exponent of T.
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.common import RESULTS, machine, time_interleaved, write_json

NAMES = ("e_max", "eta", "t_c", "mu")


def _load_case():
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[1] / "tests/fit/test_resolved_gradients.py"
    spec = importlib.util.spec_from_file_location("gradient_case", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def fd_check(case, res: int) -> dict:
    outputs, sim = case._case("axisymmetric", res)
    x0 = np.asarray(case.X0)
    f = jax.jit(outputs)
    jac = np.asarray(jax.jit(jax.jacrev(outputs))(jnp.asarray(x0)))
    errs = {}
    for i, name in enumerate(NAMES):
        h = case.FD_REL * x0[i]
        e = np.zeros(len(x0))
        e[i] = h
        fd = (np.asarray(f(jnp.asarray(x0 + e))) - np.asarray(f(jnp.asarray(x0 - e)))) / (2 * h)
        for j, out in enumerate(("restitution", "apex", "misfit")):
            errs[f"d{out}/d{name}"] = float(abs(jac[j, i] / fd[j] - 1))
    return {
        "fd_rel_error": max(errs.values()),
        "fd_rel_step": case.FD_REL,
        "entries": errs,
        "steps": sim.n_steps,
        "substeps": sim.n_sub,
        "grid": list(sim.grid.shape),
    }


def _objective(case, res, adjoint):
    from ibmdem_jax.fit.resolved import rebound_forward
    from ibmdem_jax.observables import rebound_observables, trajectory_misfit

    p = case.case_params("axisymmetric", res)
    forward, sim = rebound_forward(p, adjoint=adjoint)
    t0 = sim.n_pre * sim.dt
    t_ref, g_ref = case.misfit_reference(forward, sim)

    def loss(x):
        s = forward(dict(zip(NAMES, x)))
        tc = rebound_observables(s["t"], s["gap"], t_start=t0)["t_contact"]
        r = trajectory_misfit(s["t"], s["gap"], tc, t_ref, g_ref, scale=case.D)
        return 0.5 * jnp.sum(r**2)

    return loss


def _adjoints():
    from ibmdem_jax.core.adjoint import (
        DirectAdjoint,
        RecursiveCheckpointAdjoint,
        StepCheckpointAdjoint,
    )

    return {
        "recursive_checkpoint": RecursiveCheckpointAdjoint(),
        "step_checkpoint": StepCheckpointAdjoint(),
        "direct": DirectAdjoint(),
    }


def ratios(case, res: int, repeats: int) -> dict:
    x0 = jnp.asarray(case.X0)
    out = {}
    for name, adj in _adjoints().items():
        loss = _objective(case, res, adj)
        t = time_interleaved(
            {"forward": (loss, x0), "value_and_grad": (jax.value_and_grad(loss), x0)}, repeats
        )
        out[name] = {
            "forward_s": t["forward"]["median_s"],
            "value_and_grad_s": t["value_and_grad"]["median_s"],
            "bwd_fwd_ratio": t["value_and_grad"]["median_s"] / t["forward"]["median_s"],
            "compile_s": {k: v["compile_s"] for k, v in t.items()},
        }
    return out


def memory(case, res: int, steps) -> dict:
    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.fit.resolved import set_leaves
    from ibmdem_jax.scenes.settling import observe

    p = case.case_params("axisymmetric", res)
    sim = make_simulation(case.registry.get("rebound").build(p))
    x0 = jnp.asarray(case.X0)
    out = {}
    for name, adj in _adjoints().items():
        rows = []
        for n in steps:

            def loss(x, n=n, adj=adj):
                prm = set_leaves(sim.params, dict(zip(NAMES, x)))
                _, obs = adj.scan(lambda s: sim.step(s, prm), sim.state, n, observe)
                return jnp.sum(obs["gap"])

            compiled = jax.jit(jax.value_and_grad(loss)).lower(x0).compile()
            m = compiled.memory_analysis()
            peak = (
                m.argument_size_in_bytes
                + m.output_size_in_bytes
                + m.temp_size_in_bytes
                - m.alias_size_in_bytes
            )
            rows.append({"steps": n, "peak_memory_mb": peak / 2**20})
        t = np.log([r["steps"] for r in rows])
        y = np.log([r["peak_memory_mb"] for r in rows])
        out[name] = {"rows": rows, "exponent": float(np.polyfit(t, y, 1)[0])}
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py gradient")
    ap.add_argument("--quick", action="store_true", help="D/dx = 6, T up to 1000")
    ap.add_argument("--json", default=str(RESULTS / "gradient.json"))
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    case = _load_case()
    res = 6 if args.quick else 8
    steps = (250, 1000) if args.quick else (250, 1000, 4000)
    out = {"machine": machine(), "resolution": res, "geometry": "axisymmetric", "dtype": "float64"}
    out["fd"] = fd_check(case, res)
    print(f"fd_rel_error = {out['fd']['fd_rel_error']:.2e}", flush=True)
    out["timing"] = ratios(case, res, args.repeats)
    for k, v in out["timing"].items():
        print(f"{k:>22s}: bwd_fwd_ratio = {v['bwd_fwd_ratio']:.2f}", flush=True)
    out["bwd_fwd_ratio"] = out["timing"]["recursive_checkpoint"]["bwd_fwd_ratio"]
    out["memory"] = memory(case, res, steps)
    for k, v in out["memory"].items():
        mb = ", ".join(f"T={r['steps']}: {r['peak_memory_mb']:.1f} MB" for r in v["rows"])
        print(f"{k:>22s}: {mb}  (exponent {v['exponent']:.2f})", flush=True)
    write_json(out, args.json)
    return out

"""How the cost grows: fluid step against grid size, DEM step against particle count.

    python benchmarks/run.py scaling [--quick] [--json FILE]

Fluid: ``fluid.navier_stokes`` with the coupled runs' scheme (AB2, central
advection, Crank-Nicolson diffusion, FFT pressure projection) on periodic
cubes of n^3 cells, n = 32, 48, 64, 96, 128 (``--quick``: 32, 48), float32.
DEM: ``dem.make_dem_step`` / ``run_substeps`` with the cell list
(``neighbor_list_spec``), the full model of ``benchmarks/dem.py`` (normal
and tangential contacts, rotation, lubrication) on a dense periodic packing,
N = 250, 1000, 2500, 10000, 25000 (``--quick``: up to 2500); a run whose pair
list overflowed is re-allocated larger and re-timed. Each point: a compiled
``lax.scan`` of K steps, median of repeats, divided by K.

Fits (least squares in log-log): ``t = a N^b`` for both (N = cells or
particles), and for the grid ``t = a N log N`` (the FFT's cost; one free
constant, its rms log residual reported beside the power law's). Plot:
``benchmarks/results/scaling.png``.
"""

from __future__ import annotations

import argparse
import math

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.common import RESULTS, machine, time_compiled, write_json

F32 = jnp.float32
GRIDS = (32, 48, 64, 96, 128)
COUNTS = (250, 1000, 2500, 10000, 25000)


def fluid_time(n: int, repeats: int, work: float = 4e6) -> dict:
    from ibmdem_jax.fluid import FluidParams, StaggeredGrid, navier_stokes
    from ibmdem_jax.fluid.poisson import PressureSolver, project

    grid = StaggeredGrid((n, n, n), (1.0, 1.0, 1.0), (("periodic", "periodic"),) * 3)
    h = 1.0 / n
    nu = 1e-3
    dt = 0.2 * h  # CFL 0.2 at |u| ~ 1
    init, step = navier_stokes(grid, dt, diffusion="crank_nicolson")
    prm = FluidParams(F32(1.0), F32(nu), jnp.zeros(3, F32))
    rng = np.random.default_rng(0)
    u = tuple(jnp.asarray(rng.standard_normal(grid.shape), F32) for _ in range(3))
    s0 = init(project(u, grid, PressureSolver(grid, "fft"))[0])
    k = max(2, int(work / n**3))  # ~work cell-steps per rollout

    def roll(s):
        return jax.lax.scan(lambda s, _: (step(s, prm), None), s, None, length=k)[0].u

    t = time_compiled(roll, s0, repeats=repeats)
    return {"n": n, "cells": n**3, "steps": k, "step_s": t["median_s"] / k, **t}


def _packing(n: int, seed: int = 0):
    m = math.ceil(n ** (1 / 3))
    box = 2.0 * m
    rng = np.random.default_rng(seed)
    g = (np.arange(m) + 0.5) * 2.0
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos = pos[rng.permutation(len(pos))[:n]] + rng.uniform(-0.05, 0.05, (n, 3))
    return pos, rng.normal(scale=0.1, size=(n, 3)), box


def dem_time(n: int, repeats: int, work: float = 2e5) -> dict:
    from ibmdem_jax.dem import DEMParams, Effects, make_dem_step, make_particles, run_substeps
    from ibmdem_jax.dem.pairs import neighbor_list_spec
    from ibmdem_jax.dem.space import make_space

    pos, vel, box = _packing(n)
    space = make_space([box] * 3, (True,) * 3, dtype=F32)
    p = make_particles(pos, 1.0, 1.0, vel=vel, dtype=F32)
    params = DEMParams(e_max=0.9, t_c=1.0, mu_c=0.3, mu=1e-3, dtype=F32)
    init_fn, step_fn = make_dem_step(Effects(wall_contacts=False, lubrication=True), space)
    k = max(5, int(work / n))
    cap = None
    for realloc in range(4):  # noqa: B007 (reported)
        pl = neighbor_list_spec(pos, p.radius, space, lub_cut=0.25, capacity=cap)
        state = init_fn(p, params, pl)

        def roll(s):
            return run_substeps(step_fn, s, params, None, None, 0.05, k)[0]

        out = jax.jit(roll)(state)
        if not bool(out.pairs.overflow):
            break
        cap = math.ceil(1.25 * int(out.pairs.needed[0]))
    t = time_compiled(roll, state, repeats=repeats)
    return {"n": n, "steps": k, "step_s": t["median_s"] / k, "reallocations": realloc, **t}


def power_law(x, t) -> dict:
    """``t = a x^b`` by least squares in log-log; rms of the log residual."""
    lx, lt = np.log(np.asarray(x, float)), np.log(np.asarray(t, float))
    b, la = np.polyfit(lx, lt, 1)
    res = lt - (la + b * lx)
    return {
        "a": float(np.exp(la)),
        "b": float(b),
        "rms_log_residual": float(np.sqrt(np.mean(res**2))),
    }


def n_log_n(x, t) -> dict:
    """``t = a x log x`` (one constant) by least squares in log space."""
    x = np.asarray(x, float)
    lt, lf = np.log(np.asarray(t, float)), np.log(x * np.log(x))
    la = float(np.mean(lt - lf))
    res = lt - (la + lf)
    return {"a": float(np.exp(la)), "rms_log_residual": float(np.sqrt(np.mean(res**2)))}


def plot(out: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    fl, de = out["fluid"], out["dem"]
    x = np.array([r["cells"] for r in fl], float)
    ax1.loglog(x, [r["step_s"] for r in fl], "o", label="measured")
    f = out["fits"]["fluid_power_law"]
    ax1.loglog(x, f["a"] * x ** f["b"], "-", label=f"$a N^{{{f['b']:.2f}}}$")
    g = out["fits"]["fluid_n_log_n"]
    ax1.loglog(x, g["a"] * x * np.log(x), "--", label="$a N \\log N$")
    ax1.set(xlabel="cells N", ylabel="s per fluid step", title="fluid (3D periodic, f32)")
    ax1.legend()
    y = np.array([r["n"] for r in de], float)
    ax2.loglog(y, [r["step_s"] for r in de], "o", label="measured")
    d = out["fits"]["dem_power_law"]
    ax2.loglog(y, d["a"] * y ** d["b"], "-", label=f"$a N^{{{d['b']:.2f}}}$")
    ax2.set(xlabel="particles N", ylabel="s per DEM step", title="DEM (cell list, f32)")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py scaling")
    ap.add_argument("--quick", action="store_true", help="grids up to 48^3, N up to 2500")
    ap.add_argument("--json", default=str(RESULTS / "scaling.json"))
    ap.add_argument("--plot", default=str(RESULTS / "scaling.png"))
    args = ap.parse_args(argv)
    grids = GRIDS[:2] if args.quick else GRIDS
    counts = COUNTS[:3] if args.quick else COUNTS
    repeats = 3 if args.quick else 5
    out = {"benchmark": "scaling", "dtype": "float32", "machine": machine()}
    out["fluid"] = []
    for n in grids:
        r = fluid_time(n, repeats, 1.5e6 if args.quick else 4e6)
        out["fluid"].append(r)
        print(f"fluid {n}^3: {1e3 * r['step_s']:.2f} ms/step", flush=True)
    out["dem"] = []
    for n in counts:
        r = dem_time(n, repeats, 5e4 if args.quick else 2e5)
        out["dem"].append(r)
        print(f"dem N = {n}: {1e3 * r['step_s']:.3f} ms/step", flush=True)
    cells = [r["cells"] for r in out["fluid"]]
    tf = [r["step_s"] for r in out["fluid"]]
    out["fits"] = {
        "fluid_power_law": power_law(cells, tf),
        "fluid_n_log_n": n_log_n(cells, tf),
        "dem_power_law": power_law([r["n"] for r in out["dem"]], [r["step_s"] for r in out["dem"]]),
    }
    for k, v in out["fits"].items():
        print(f"{k}: {v}")
    plot(out, args.plot)
    out["summary"] = summary_rows(out)
    path = write_json(out, args.json)
    print(f"wrote {path} and {args.plot}")
    return out


def summary_rows(results: dict) -> list[dict]:
    """Flat rows (case, metric, value, target, met) for the suite table."""
    fits = results["fits"]
    rows = [
        dict(
            case=f"fluid {r['n']}^3",
            metric="step_ms",
            value=1e3 * r["step_s"],
            target=None,
            met=None,
        )
        for r in results["fluid"]
    ]
    rows += [
        dict(
            case=f"dem N={r['n']}", metric="step_ms", value=1e3 * r["step_s"], target=None, met=None
        )
        for r in results["dem"]
    ]
    rows.append(
        dict(
            case="fluid",
            metric="power_law_exponent",
            value=fits["fluid_power_law"]["b"],
            target=None,
            met=None,
        )
    )
    rows.append(
        dict(
            case="fluid",
            metric="n_log_n_rms_log_residual",
            value=fits["fluid_n_log_n"]["rms_log_residual"],
            target=None,
            met=None,
        )
    )
    rows.append(
        dict(
            case="dem",
            metric="power_law_exponent",
            value=fits["dem_power_law"]["b"],
            target=None,
            met=None,
        )
    )
    return rows


if __name__ == "__main__":
    main()

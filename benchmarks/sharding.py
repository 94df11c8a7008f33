"""One fluid run split across devices: time and communication of a slab decomposition.

    python benchmarks/sharding.py [--quick] [--n 64] [--devices 1,2,4] [--json FILE]

For each device count ``P`` a fresh interpreter with
``XLA_FLAGS=--xla_force_host_platform_device_count=P`` (virtual CPU devices)
places a 3D ``n^3`` state in ``P`` slabs along x (``core.grid_sharding``) and
compiles, float32:

- ``step_auto``: the Navier-Stokes step of the coupled runs (AB2,
  Crank-Nicolson, central advection; 1 pressure + 3 Helmholtz solves) as the
  fluid package builds it, partitioned by XLA (``sharded_step``);
- ``step_slab``: the same step built with ``spectral=`` the slab solvers
  (``core.slab_spectral.slab_solvers``: the transforms per slab, one
  all-to-all transpose each way);
- ``step_halo``: in addition ``stencils=`` the advection and Laplacian per
  slab with one halo exchange (``core.halo.halo_map``);
- ``projection_{auto,slab}`` and ``helmholtz_{auto,slab}``: the pressure
  projection and the three Helmholtz solves alone;
- ``coupled_slab`` / ``coupled_halo`` (not with ``--quick``): the coupled
  step of the test's four-sphere case (:func:`coupled_simulation`, 32 x 24 x
  16 grid whatever ``--n``) with the slab solvers, and with the halo
  stencils too; no model (its IBM window gathers are still partitioned by
  XLA). XLA's own partitioning of this case fails in XLA:CPU's FFT thunk
  (walls on z, slabs along x; ``docs/multi_device_grid.md``).

Each is timed (median of repeats of the compiled call, taken in turns) and its
compiled HLO's collectives are counted with the bytes a device receives per
call (``grid_sharding.collectives``). The virtual devices share the machine's
cores, so the times show the partitioning's overhead, not a speed-up.

Communication model (bytes a device receives per call, ``b`` bytes a real
number, ``P`` devices, slabs along x of an ``n^3`` grid), for an ideal slab
decomposition: a halo exchange of ghost width ``g`` brings ``2 g n^2 b``
(both neighbours) per component per stencil pass, a one-sided shift ``g n^2
b``; a transpose of the complex spectrum (``n^2 (n/2+1)`` values, ``2b``
bytes each) moves ``(P-1)/P`` of a device's block, ``(P-1)/P^2 n^2 (n/2+1) 2b``.
Per call: projection = 2 one-sided shifts (``div``: u_x from below, ``grad``:
phi from above) + 2 transposes; Helmholtz = 6 transposes; the step =
projection + Helmholtz + one exchange of ``g = 1`` planes on both sides per
velocity component (the advection and the Crank-Nicolson right side's
Laplacian read the same ``u``; XLA merges their identical exchanges).
``model_bytes`` is that number; ``hlo_bytes`` what the compiled HLO moves.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.common import RESULTS, machine, write_json  # noqa: E402

VARIANTS = (
    "step_auto",
    "step_slab",
    "projection_auto",
    "projection_slab",
    "helmholtz_auto",
    "helmholtz_slab",
)


def model_bytes(variant: str, n: int, p: int, itemsize: int = 4) -> float:
    """Bytes a device receives per call in an ideal slab decomposition (module doc)."""
    if p == 1:
        return 0.0
    plane = n * n * itemsize
    transpose = (p - 1) / p**2 * n * n * (n // 2 + 1) * 2 * itemsize
    proj = 2 * plane + 2 * transpose
    helm = 6 * transpose
    kind = variant.rsplit("_", 1)[0]
    if kind == "projection":
        return proj
    if kind == "helmholtz":
        return helm
    return proj + helm + 3 * 2 * plane


def coupled_simulation(dtype: str = "float32", spectral=None, stencils=None):
    """The coupled case of ``tests/core/test_grid_sharding.py``: four free
    spheres (D/dx = 6) in a 32 x 24 x 16 box between no-slip walls, with
    wall and pair contacts, friction and lubrication (20 DEM substeps)."""
    import numpy as np

    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.scene import (
        Contact,
        Domain,
        Effects,
        Fluid,
        Gravity,
        Numerics,
        Particles,
        Scene,
        TimeControl,
        Wall,
    )

    h, cells = 1e-3, (32, 24, 16)
    L = tuple(c * h for c in cells)
    pos = np.array([[6, 8, 4.0], [14, 12, 8], [19.98, 12, 8], [26, 16, 10]]) * h
    vel = np.array([[0, 0, -0.02], [0.03, 0, 0], [-0.03, 0, 0], [0.0, 0.02, 0.01]])
    n, ez = len(pos), np.array([0.0, 0.0, 1.0])
    fx = {"fluid", "advection", "ibm", "gravity", "wall_contact", "pair_contact"}
    fx |= {"friction", "rotation", "lubrication"}
    scene = Scene(
        name="grains",
        effects=Effects(frozenset(fx)),
        time=TimeControl(t_end=3e-4, dt=1e-4),
        domain=Domain(L, cells, (("periodic",) * 2, ("periodic",) * 2, ("no-slip", "no-slip"))),
        fluid=Fluid(rho=1000.0, mu=0.01),
        particles=Particles(
            position=pos,
            velocity=vel,
            omega=np.zeros((n, 3)),
            radius=np.full(n, 3 * h),
            density=np.full(n, 2500.0),
            fixed=(False,) * n,
        ),
        walls=(Wall(np.zeros(3), ez), Wall(L[2] * ez, -ez)),
        gravity=Gravity(np.array([0.0, 0.0, -9.81])),
        contact=Contact(),
        numerics=Numerics(dtype=dtype),
    )
    return make_simulation(scene, pairs=False, spectral=spectral, stencils=stencils)


def _time_in_turns(calls: dict, repeats: int) -> dict:
    """Median wall time [s] of each compiled ``call()``, the repeats taken in
    turns over all of them (a change of the machine's load hits each alike)."""
    import jax

    times = {k: [] for k in calls}
    for fn in calls.values():
        jax.block_until_ready(fn())  # warm-up
    for _ in range(repeats):
        for k, fn in calls.items():
            t0 = time.perf_counter()
            jax.block_until_ready(fn())
            times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def _worker(n: int, repeats: int, coupled: bool = False) -> dict:
    """One device count (this interpreter's devices): build, count, time."""

    import jax
    import jax.numpy as jnp
    import numpy as np

    from ibmdem_jax.core import grid_sharding as gs
    from ibmdem_jax.core.halo import halo_map
    from ibmdem_jax.core.slab_spectral import slab_solvers
    from ibmdem_jax.fluid import FluidParams, StaggeredGrid, navier_stokes
    from ibmdem_jax.fluid.poisson import HelmholtzSolver, PressureSolver, project

    p = jax.device_count()
    mesh = gs.grid_mesh()
    grid = StaggeredGrid((n, n, n), (1.0,) * 3, (("periodic",) * 2,) * 3)
    dt, f32 = 1e-3, jnp.float32
    rng = np.random.default_rng(0)
    u0 = tuple(jnp.asarray(rng.standard_normal(grid.shape), f32) for _ in range(3))
    prm = FluidParams(f32(1.0), f32(1e-3), jnp.zeros(3, f32))

    def halos(op, width):
        return lambda u, g: halo_map(op, g, mesh, width=width)(u)

    init, step_auto = navier_stokes(grid, dt, diffusion="crank_nicolson")
    slab = functools.partial(slab_solvers, mesh=mesh, axis=0)
    _, step_slab = navier_stokes(grid, dt, diffusion="crank_nicolson", spectral=slab)
    _, step_halo = navier_stokes(
        grid, dt, diffusion="crank_nicolson", spectral=slab, stencils=halos
    )
    state = gs.shard_fluid(init(u0), mesh)
    prm_r = gs.replicate(prm, mesh)
    u_sh = gs.shard_tree(u0, mesh, grid.shape)
    ps_slab, hs_slab = slab_solvers(PressureSolver(grid), HelmholtzSolver(grid), mesh=mesh)
    ps_auto, hs_auto = PressureSolver(grid), HelmholtzSolver(grid)

    def stepper_of(step):
        compiled = gs.sharded_step(step, mesh, state, prm).lower(state, prm_r).compile()
        return compiled, lambda: compiled(state, prm_r)

    def solve(ps=None, hs=None):
        fn = (lambda u: project(u, grid, ps)) if ps is not None else (lambda u: hs.solve(u, 0.1))
        compiled = jax.jit(fn).lower(u_sh).compile()
        return compiled, lambda: compiled(u_sh)

    built = {
        "step_auto": stepper_of(step_auto),
        "step_slab": stepper_of(step_slab),
        "step_halo": stepper_of(step_halo),
        "projection_auto": solve(ps=ps_auto),
        "projection_slab": solve(ps=ps_slab),
        "helmholtz_auto": solve(hs=hs_auto),
        "helmholtz_slab": solve(hs=hs_slab),
    }
    field = n**3 * 4
    fields = dict.fromkeys(built, field)
    if coupled:
        # XLA's own partitioning of this case (walls on z, slabs along x) fails
        # in XLA:CPU's FFT thunk (docs/multi_device_grid.md): the slab forms only
        sim_s = coupled_simulation(spectral=slab)
        placed_s = gs.shard_coupled(sim_s.state, mesh)
        cprm = gs.replicate(sim_s.params, mesh)
        jitted = gs.sharded_step(sim_s.step, mesh, placed_s, sim_s.params)
        compiled_s = jitted.lower(placed_s, cprm).compile()
        built["coupled_slab"] = (compiled_s, lambda: compiled_s(placed_s, cprm))
        fields["coupled_slab"] = int(np.prod(sim_s.grid.shape)) * 4
        sim_h = coupled_simulation(spectral=slab, stencils=halos)
        placed_h = gs.shard_coupled(sim_h.state, mesh)
        compiled_h = gs.sharded_step(sim_h.step, mesh, placed_h, sim_h.params)
        compiled_h = compiled_h.lower(placed_h, cprm).compile()
        built["coupled_halo"] = (compiled_h, lambda: compiled_h(placed_h, cprm))
        fields["coupled_halo"] = fields["coupled_slab"]
    out = {"devices": p, "n": n, "field_bytes": field, "variants": {}}
    for name, (compiled, _) in built.items():
        field = fields[name]
        c = gs.collectives(compiled.as_text(), p)
        gathers = [b for op, _, b in c["largest"] if op == "all-gather"]
        out["variants"][name] = {
            "count": c["count"],
            "bytes": c["bytes"],
            "hlo_bytes": c["total_bytes"],
            "model_bytes": None if name.startswith("coupled") else model_bytes(name, n, p),
            "field_bytes": field,
            "gathered_fields": c["bytes"].get("all-gather", 0.0) / (field * (p - 1) / p)
            if p > 1
            else 0.0,
            "largest_gather_bytes": max(gathers) if gathers else 0.0,
        }
    times = _time_in_turns({k: v[1] for k, v in built.items()}, repeats)
    for name, t in times.items():
        out["variants"][name]["median_s"] = t
    out["machine"] = machine()
    return out


def _run_worker(p: int, n: int, repeats: int, coupled: bool = False) -> dict:
    env = dict(os.environ, PYTHONPATH=str(REPO), JAX_PLATFORMS="cpu")
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={p}"
    code = (
        "import json, sys; from benchmarks.sharding import _worker; "
        f"print('RESULT ' + json.dumps(_worker({n}, {repeats}, {coupled})))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900
    )
    if proc.returncode != 0:
        raise RuntimeError(f"worker with {p} devices failed:\n{proc.stderr[-3000:]}")
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT ") :])


def summary_rows(results: dict) -> list[dict]:
    """Flat rows ``case, metric, value, target, met`` (``target``/``met`` None
    for numbers without a target). Targets: the slab solves and the step with
    both hooks move the model's bytes (within 5 %); no variant gathers a
    whole field (met only where the slab forms are used: the record of what
    XLA's own partitioning does)."""
    rows = []

    def row(case, metric, value, target=None, met=None):
        rows.append(dict(case=case, metric=metric, value=value, target=target, met=met))

    base = {r["n"]: r for r in results["runs"] if r["devices"] == 1}
    for r in results["runs"]:
        case = f"n={r['n']} P={r['devices']}"
        one = base.get(r["n"])
        for name, v in r["variants"].items():
            row(case, f"{name}_median_s", v["median_s"])
            if one is not None and r["devices"] > 1 and name in one["variants"]:
                t1 = one["variants"][name]["median_s"]
                row(case, f"{name}_time_vs_1_device", v["median_s"] / t1)
            if r["devices"] == 1:
                continue
            row(case, f"{name}_hlo_bytes_per_device", v["hlo_bytes"])
            if v["model_bytes"] is not None:
                row(case, f"{name}_model_bytes_per_device", v["model_bytes"])
            if name in ("projection_slab", "helmholtz_slab", "step_halo"):
                ratio = v["hlo_bytes"] / v["model_bytes"]
                row(case, f"{name}_hlo_over_model", ratio, "1 +- 0.05", abs(ratio - 1) <= 0.05)
            g = v["gathered_fields"]
            if name in ("projection_slab", "helmholtz_slab", "step_halo"):
                row(case, f"{name}_gathered_fields", g, "<= 0", g < 1e-9)
            else:  # what XLA's own partitioning gathers (IBM windows in coupled_*)
                row(case, f"{name}_gathered_fields", g)
    return rows


def main(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="benchmarks/sharding.py")
    ap.add_argument("--quick", action="store_true", help="n = 32, devices 1 and 4")
    ap.add_argument("--n", type=int, default=None)
    ap.add_argument("--devices", default=None, help="comma-separated device counts")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--json", default=str(RESULTS / "sharding.json"))
    args = ap.parse_args(argv)
    n = args.n or (32 if args.quick else 64)
    devices = [int(x) for x in (args.devices or ("1,4" if args.quick else "1,2,4")).split(",")]
    repeats = args.repeats or (3 if args.quick else 5)
    results = {"machine": machine(), "dtype": "float32", "slab_axis": 0, "runs": []}
    for p in devices:
        results["runs"].append(_run_worker(p, n, repeats, coupled=not args.quick))
    results["rows"] = summary_rows(results)
    print(
        f"{'case':>12s} {'variant':>16s} {'ms':>9s} {'hlo MB':>8s} {'model MB':>9s} "
        f"{'gathered':>8s}  collectives"
    )
    for r in results["runs"]:
        for name, v in r["variants"].items():
            print(
                f"n={r['n']} P={r['devices']:<4d} {name:>16s} {1e3 * v['median_s']:9.2f} "
                f"{v['hlo_bytes'] / 1e6:8.3f} {(v['model_bytes'] or 0.0) / 1e6:9.3f} "
                f"{v['gathered_fields']:8.2f}  {v['count']}"
            )
    path = write_json(results, args.json)
    print(f"wrote {path}")
    return results


if __name__ == "__main__":
    main(sys.argv[1:])

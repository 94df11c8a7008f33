"""DEM benchmark: particle-steps per second, ours vs JAX-MD, timed in turns.

    python benchmarks/run.py dem [--quick] [--json FILE]

Dense 3D random packing (jittered simple-cubic lattice, spacing 2R, jitter
+-0.05 R, random velocities), periodic box, float32. Ours runs two variants on
the cell list: the full model (normal spring-dashpot, tangential history with
Coulomb limit, rotation, lubrication) and, like for like with JAX-MD, the
normal spring-dashpot only (no friction, rotation, lubrication or walls). At
N <= 2500 the full model also runs on all pairs. JAX-MD runs
``soft_sphere_neighbor_list`` (sigma = 2R, list skin ``dr_threshold`` = 0.3 R
like ours) with ``simulate.nve`` at the same N, density, initial velocities
and dt, calling its neighbour-list update every step (it rebuilds, like ours,
only when a particle moved more than half the skin). All start at 1.25 x the
pairs needed; a run that overflows is re-allocated larger and re-timed
(``reallocations``), so no timing comes from a run that dropped pairs.
Compiled ``lax.scan`` rollouts, warm-up excluded. JAX-MD and our cell-list
variants are timed in turns (``common.time_interleaved``), so a change in
load hits all alike; ``ratio_vs_jax_md`` = ours / JAX-MD particle-steps per
s, the median over rounds of the per-round ratio. Targets: normal-only >= 1.5
at N = 2500 and 25000, full model >= 1 at every N.
"""

from __future__ import annotations

import argparse
import math
import statistics

import jax
import jax.numpy as jnp
import numpy as np

from benchmarks.common import RESULTS, machine, time_compiled, time_interleaved, write_json

F32 = jnp.float32
R, RHO, T_C = 1.0, 1.0, 1.0
DT = T_C / 20
UNROLL = 4  # same scan unroll for ours and JAX-MD (amortises CPU loop overhead)
ALL_PAIRS_MAX_N = 2500  # all pairs is O(N^2): at N = 25000 it needs 3.1e8 pair slots


def packing(n: int, seed: int = 0):
    m = math.ceil(n ** (1 / 3))
    box = 2.0 * R * m
    rng = np.random.default_rng(seed)
    g = (np.arange(m) + 0.5) * 2.0 * R
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos = pos[rng.permutation(len(pos))[:n]] + rng.uniform(-0.05, 0.05, (n, 3)) * R
    vel = rng.normal(scale=0.1, size=(n, 3))
    return pos, vel, box


NORMAL_ONLY = dict(friction=False, rotation=False, lubrication=False, wall_contacts=False)
TARGETS = {"normal": {2500: 1.5, 25000: 1.5}, "full": {250: 1.0, 2500: 1.0, 25000: 1.0}}


def prepare_ours(
    n: int, strategy: str, steps: int, variant: str = "full", count_builds: bool = True
):
    """``(roll, state, info)``: our compiled-rollout function, its initial state and the
    list facts (no overflow after up to 3 reallocations; ``list_builds``, the
    rebuilds in one rollout, when ``count_builds``). ``variant``: "full" or
    "normal" (normal spring-dashpot only, no lubrication cut-off in the list)."""
    from ibmdem_jax.dem import DEMParams, Effects, make_dem_step, make_particles, run_substeps
    from ibmdem_jax.dem.pairs import neighbor_list_spec
    from ibmdem_jax.dem.space import make_space

    pos, vel, box = packing(n)
    space = make_space([box] * 3, (True,) * 3, dtype=F32)
    p = make_particles(pos, R, RHO, vel=vel, dtype=F32)
    params = DEMParams(e_max=0.9, t_c=T_C, mu_c=0.3, mu=1e-3, dtype=F32)
    if variant == "full":
        eff, lub_cut = Effects(wall_contacts=False, lubrication=True), 0.25 * R
    else:
        eff, lub_cut = Effects(**NORMAL_ONLY), 0.0
    init_fn, step_fn = make_dem_step(eff, space)
    pl = neighbor_list_spec(pos, p.radius, space, strategy=strategy, lub_cut=lub_cut)
    need = int(pl.needed[0])
    cap = math.ceil(1.25 * need)  # JAX-MD's allocation policy: 1.25 x the pairs needed now
    for realloc in range(4):  # noqa: B007 (reported) -- on overflow grow 1.25 x seen, re-time
        if strategy == "cell":
            pl = neighbor_list_spec(pos, p.radius, space, lub_cut=lub_cut, capacity=cap)
        state = init_fn(p, params, pl)

        def roll(s, step_fn=step_fn):
            return run_substeps(step_fn, s, params, None, None, DT, steps, unroll=UNROLL)[0]

        out = jax.jit(roll)(state)
        ok = out.pairs is None or not bool(out.pairs.overflow)
        if ok:
            break
        cap = math.ceil(1.25 * int(out.pairs.needed[0]))
    info = {
        "no_overflow": ok,
        "reallocations": realloc,
        "pair_slots": int(pl.capacity),
        "pairs_needed_at_start": need if strategy == "cell" else int(pl.capacity),
    }
    if strategy == "cell" and count_builds:

        def probe(s0):
            return run_substeps(
                step_fn, s0, params, None, None, DT, steps, lambda q: jnp.sum(q.pairs.ref_pos)
            )[1]

        info["list_builds"] = _count_changes(jnp.sum(state.pairs.ref_pos), jax.jit(probe)(state))
    return roll, state, info


def _count_changes(ref0, refs) -> int:
    """Rebuilds in a rollout: steps whose list reference checksum changed."""
    seq = np.concatenate([[float(ref0)], np.asarray(refs, float)])
    return int(np.count_nonzero(np.diff(seq)))


def bench_ours(n: int, strategy: str, steps: int, repeats: int, variant: str = "full") -> dict:
    """Ours alone (``time_compiled``): used for all pairs, too slow to interleave."""
    roll, state, info = prepare_ours(n, strategy, steps, variant)
    t = time_compiled(roll, state, repeats=repeats)
    return {"particle_steps_per_s": n * steps / t["median_s"], **info, **t}


def prepare_jax_md(n: int, steps: int, count_builds: bool = True):
    """``(roll, carry, info)`` for JAX-MD soft spheres + NVE (see the module doc)."""
    from jax_md import energy, simulate, space

    pos, vel, box = packing(n)
    disp, shift = space.periodic(box)
    mult = 1.25  # JAX-MD's default capacity_multiplier
    for realloc in range(4):  # noqa: B007 (reported) -- on overflow allocate more, re-time
        neighbor_fn, energy_fn = energy.soft_sphere_neighbor_list(
            disp, box, sigma=2 * R, dr_threshold=0.3 * R, capacity_multiplier=mult
        )
        nbrs = neighbor_fn.allocate(jnp.asarray(pos, F32))
        init, apply = simulate.nve(energy_fn, shift, dt=DT)
        mass = RHO * 4 / 3 * math.pi * R**3
        st = init(jax.random.PRNGKey(0), jnp.asarray(pos, F32), kT=1e-2, mass=mass, neighbor=nbrs)
        st = st.set(momentum=jnp.asarray(mass * vel, F32))  # the same initial velocities as ours

        def roll(carry, apply=apply):
            def body(c, _):
                s, nb = c
                nb = nb.update(s.position)
                return (apply(s, neighbor=nb), nb), None

            return jax.lax.scan(body, carry, None, length=steps, unroll=UNROLL)[0]

        _, nb = jax.jit(roll)((st, nbrs))
        ok = not bool(nb.did_buffer_overflow)
        if ok:
            break
        mult *= 1.5
    info = {"no_overflow": ok, "reallocations": realloc, "pair_slots": int(nb.idx.shape[-1])}

    def probe(carry, apply=apply):
        def body(c, _):
            s, nb = c
            nb = nb.update(s.position)
            return (apply(s, neighbor=nb), nb), jnp.sum(nb.reference_position)

        return jax.lax.scan(body, carry, None, length=steps)[1]

    if count_builds:
        refs = jax.jit(probe)((st, nbrs))
        info["list_builds"] = _count_changes(jnp.sum(nbrs.reference_position), refs)
    return roll, (st, nbrs), info


def bench_jax_md(n: int, steps: int, repeats: int) -> dict:
    """JAX-MD alone (``time_compiled``)."""
    roll, carry, info = prepare_jax_md(n, steps)
    t = time_compiled(roll, carry, repeats=repeats)
    return {"particle_steps_per_s": n * steps / t["median_s"], **info, **t}


def bench_interleaved(n: int, steps: int, repeats: int, count_builds: bool = True) -> dict:
    """JAX-MD, ours full and ours normal-only (cell list), timed in turns."""
    prep = {
        "jax_md": prepare_jax_md(n, steps, count_builds),
        "ours_cell": prepare_ours(n, "cell", steps, "full", count_builds),
        "ours_cell_normal": prepare_ours(n, "cell", steps, "normal", count_builds),
    }
    t = time_interleaved({k: (v[0], v[1]) for k, v in prep.items()}, repeats=repeats)
    out = {}
    for k, (_, _, info) in prep.items():
        out[k] = {"particle_steps_per_s": n * steps / t[k]["median_s"], **info, **t[k]}
    ref = t["jax_md"]["times_s"]
    for k in ("ours_cell", "ours_cell_normal"):
        paired = [a / b for a, b in zip(ref, t[k]["times_s"])]
        out[k]["ratio_vs_jax_md"] = statistics.median(paired)
    return out


def summary_rows(results: dict) -> list[dict]:
    """Flat rows ``{case, metric, value, target, met}`` for the suite's markdown table
    (``target``/``met`` None where no target applies)."""
    rows = []
    for c in results["cases"]:
        n = c["n"]
        for key, variant in (("ours_cell", "full"), ("ours_cell_normal", "normal")):
            if "ratio_vs_jax_md" not in c.get(key, {}):
                continue
            r = c[key]["ratio_vs_jax_md"]
            tgt = TARGETS[variant].get(n)
            rows.append(
                {
                    "case": f"N = {n}, {variant}" + (" model" if variant == "full" else "-only"),
                    "metric": "ratio_vs_jax_md (cell list)",
                    "value": r,
                    "target": None if tgt is None else f">= {tgt}",
                    "met": None if tgt is None else bool(r >= tgt),
                }
            )
        for key, label in (
            ("jax_md", "JAX-MD"),
            ("ours_cell", "ours full, cell list"),
            ("ours_cell_normal", "ours normal-only, cell list"),
            ("ours_all", "ours full, all pairs"),
        ):
            if "particle_steps_per_s" in c.get(key, {}):
                rows.append(
                    {
                        "case": f"N = {n}, {label}",
                        "metric": "particle-steps/s",
                        "value": c[key]["particle_steps_per_s"],
                        "target": None,
                        "met": None,
                    }
                )
    return rows


def main(argv: list[str]) -> dict:
    ap = argparse.ArgumentParser(prog="benchmarks/run.py dem")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=str(RESULTS / "dem.json"))
    args = ap.parse_args(argv)
    if args.quick:
        sizes, repeats = [(250, 40), (2500, 16)], 3
    else:
        sizes, repeats = [(250, 400), (2500, 100), (25000, 20)], 5
    results = {
        "machine": machine(),
        "dtype": "float32",
        "dt_over_tc": DT / T_C,
        "scan_unroll": UNROLL,
        "cases": [],
    }
    print(
        f"{'N':>6s} {'jax-md':>10s} {'ours full':>10s} {'ours normal':>11s} "
        f"{'ours all':>10s}  ratio(full) ratio(normal)"
    )
    for n, steps in sizes:
        case = {"n": n, "steps": steps, **bench_interleaved(n, steps, repeats, not args.quick)}
        if n <= ALL_PAIRS_MAX_N and not args.quick:
            s_all = max(2, steps // (n // 250))
            case["ours_all"] = bench_ours(n, "all", s_all, max(2, repeats // 2))
            case["ours_all"]["ratio_vs_jax_md"] = (
                case["ours_all"]["particle_steps_per_s"] / case["jax_md"]["particle_steps_per_s"]
            )
        else:
            case["ours_all"] = {
                "skipped": "--quick"
                if n <= ALL_PAIRS_MAX_N
                else f"all pairs at N = {n} needs {n * (n - 1) // 2:.2e} pair "
                "slots (O(N^2) memory and time); use the cell list"
            }
        results["cases"].append(case)

        def fmt(c, w=10):
            if "particle_steps_per_s" in c:
                return f"{c['particle_steps_per_s']:{w}.3e}"
            return f"{'skipped':>{w}s}"

        print(
            f"{n:6d} {fmt(case['jax_md'])} {fmt(case['ours_cell'])} "
            f"{fmt(case['ours_cell_normal'], 11)} {fmt(case['ours_all'])}  "
            f"{case['ours_cell']['ratio_vs_jax_md']:11.3f} "
            f"{case['ours_cell_normal']['ratio_vs_jax_md']:13.3f}",
            flush=True,
        )
    results["summary"] = summary_rows(results)
    for row in results["summary"]:
        if row["target"] is not None:
            verdict = "met" if row["met"] else "NOT met"
            print(
                f"{row['case']}: {row['metric']} = {row['value']:.3f} "
                f"(target {row['target']}: {verdict})"
            )
    path = write_json(results, args.json)
    print(f"wrote {path}")
    return results

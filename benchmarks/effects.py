"""What each effect costs: the inclined plane's step as effects are switched on.

    python benchmarks/run.py effects [--quick] [--json FILE]

The scene of the paper's section 4 (``inclined-plane``: 250 grains on a fixed
layer, 10 D x 3 D x 10 D) is assembled with a growing set of effects, and one
outer step of each assembly is timed (compiled, warm-up excluded, the
variants timed in turns, median of repeats):

1. ``fluid``: the grain-free film, Stokes (fluid, body_force, gravity);
2. ``+ advection``;
3. ``dem``: the dry bed alone (gravity, contacts, friction, rotation), the
   same DEM substeps per outer step as the coupled runs;
4. ``+ ibm + contacts``: coupled, normal contacts only (frictionless);
5. ``+ friction``;
6. ``+ rotation``;
7. ``+ lubrication``: the full scene;

and, on the same grid, the one-sphere ``rebound`` step (lateral faces
periodic, free-slip top, as the inclined plane). ``--quick``: D/dx = 5;
default: the paper's D/dx = 10. float32.
"""

from __future__ import annotations

import argparse

import equinox as eqx

from benchmarks.common import RESULTS, machine, time_interleaved, write_json

LADDER = (
    ("fluid", {"fluid", "body_force", "gravity"}),
    ("+ advection", {"fluid", "body_force", "gravity", "advection"}),
    ("dem (dry bed)", {"gravity", "wall_contact", "pair_contact", "friction", "rotation"}),
    (
        "+ ibm + contacts",
        {"fluid", "body_force", "gravity", "advection", "ibm", "wall_contact", "pair_contact"},
    ),
    (
        "+ friction",
        {"fluid", "body_force", "gravity", "advection", "ibm", "wall_contact", "pair_contact"}
        | {"friction"},
    ),
    (
        "+ rotation",
        {"fluid", "body_force", "gravity", "advection", "ibm", "wall_contact", "pair_contact"}
        | {"friction", "rotation"},
    ),
    (
        "+ lubrication",
        {"fluid", "body_force", "gravity", "advection", "ibm", "wall_contact", "pair_contact"}
        | {"friction", "rotation", "lubrication"},
    ),
)


def _scene_with(scene, names):
    from ibmdem_jax.scene import Effects

    sc = eqx.tree_at(lambda s: s.effects, scene, Effects(frozenset(names)))
    if "fluid" not in names:  # the dry bed: no fluid part, the coupled runs' step
        sc = eqx.tree_at(lambda s: s.fluid, sc, None, is_leaf=lambda x: x is None)
    return sc


def _stepper(sim):
    return lambda s: sim.step(s, sim.params), sim.state


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py effects")
    ap.add_argument("--quick", action="store_true", help="D/dx = 5 instead of 10")
    ap.add_argument("--json", default=str(RESULTS / "effects.json"))
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)

    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.scenes import registry
    from ibmdem_jax.scenes.inclined_plane import record_dt

    res = 5 if args.quick else 10
    spec = registry.get("inclined-plane")
    p = spec.resolve(resolution=res, dtype="float32", t_end=0.01)
    full = spec.build(p)
    dt = record_dt(full, 1)
    fns, info = {}, {}
    for name, names in LADDER:
        sim = make_simulation(_scene_with(full, names), dt=dt)
        fns[name] = _stepper(sim)
        info[name] = {
            "kind": sim.kind,
            "effects": sorted(names),
            "n_sub": sim.n_sub,
            "pair_capacity": None if sim.kind == "fluid" else _capacity(sim),
        }
    rb = registry.get("rebound")
    L = full.domain.lengths
    q = rb.resolve(
        diameter=p["diameter"],
        box=L,
        resolution=res,
        lateral="periodic",
        top="free-slip",
        release_height=L[2] / 2,
        release_velocity=0.5,
        approach_length=0.0,
        t_end=0.05,
        dtype="float32",
        rho_p=p["rho_p"],
        rho_f=p["rho_f"],
        mu=p["mu"],
    )
    one = make_simulation(rb.build(q), dt=dt)
    assert one.grid.shape == make_simulation(full, dt=dt).grid.shape
    fns["one-sphere rebound"] = _stepper(one)
    info["one-sphere rebound"] = {
        "kind": one.kind,
        "effects": list(one.effects),
        "n_sub": one.n_sub,
    }
    times = time_interleaved(fns, repeats=args.repeats)
    rows = []
    fluid_s = times["+ advection"]["median_s"]
    for name in fns:
        t = times[name]
        rows.append(
            {
                "variant": name,
                **info[name],
                "step_ms": 1e3 * t["median_s"],
                "min_ms": 1e3 * t["min_s"],
                "compile_s": t["compile_s"],
                "times_ms": [1e3 * x for x in t["times_s"]],
                "ratio_to_fluid_step": t["median_s"] / fluid_s,
            }
        )
        print(
            f"{name:>20s}: {1e3 * t['median_s']:8.2f} ms/step  "
            f"({t['median_s'] / fluid_s:5.2f} x fluid)",
            flush=True,
        )
    out = {
        "benchmark": "effects",
        "scene": "inclined-plane",
        "resolution": res,
        "grid": list(one.grid.shape),
        "grains": int(full.particles.count),
        "dt": dt,
        "dtype": "float32",
        "machine": machine(),
        "rows": rows,
    }
    write_json(out, args.json)
    return out


def _capacity(sim):
    dem = sim.state if sim.kind == "dem" else sim.state.dem
    return None if dem.pairs is None else int(dem.pairs.capacity)


if __name__ == "__main__":
    main()

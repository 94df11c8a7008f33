"""The fluid's reaction to the rebound's velocity reversal, under grid refinement.

    python benchmarks/run.py reversal_reaction [--quick] [--parts wall,free,shell,indicator,
        approach] [--json FILE]

The contact (t_c = 1e-4 s) reverses the sphere within about one fluid step.
The DEM carries the potential-flow added mass ``C_perp rho_f V`` through it
(``wall_added_mass``, 0.803 at contact: Kharlamov et al. 2007) and the held
force returns ``C_perp rho_f V dU/dt`` once, so what the sphere loses after
the contact is the resolved reaction beyond that added mass. Part ``wall`` reads,
from the scenes' default (axisymmetric, 8 D cylinder, ``cfl`` 0.3), the
impulse of the dynamic surface force ``F_s`` (``force`` in the series) from
the fluid step in which the first upward substep falls through the T/dt steps
after it (whether that step's fluid solve already sees the reversal depends
on where in the step the contact falls; if not, that step's ``F_s`` is the
approach drag: ``first_step`` in the rows gives its share),

    C_res(T) = -int_0^T F_s dt / (rho_f V dU),   dU = v_out + v_in,

with v_in and v_out the contact-scale speeds (the substep extrema around the
reversal), and the sphere speed v(T), at D/dx in :data:`RESOLUTION`.

Beside it, ``estimate(T)``: C_perp at contact plus the impulsive-start
history and Stokes terms of unsteady Stokes flow in an unbounded fluid,
``(12 R^2 sqrt(pi rho mu T) + 6 pi mu R T) / (rho V)`` (Basset 1888; e.g.
Kim & Karrila 1991, ch. 6). It is an order of magnitude, not a reference:
it leaves out the wall's effect on the history force, the finite Reynolds
number and the steady drag. The runs measure how far D/dx 16 lies from the
finer grids, which is what the estimate cannot say.

Part ``free``: the same reversal away from the walls. The St 152 sphere
falls at u_in through a prescribed approach of 3 D in a cylinder 16 D tall
(centre 9.5 D above the floor, 4 D from the side), is released, and its
velocity is flipped to +u_in, a reversal with e = 1 that carries no
inertia. The held force then returns C_M = 1/2 of rho_f V dU once, as after
a contact. C_res(T) and v(T) are read as above with dU = 2 u_in, at the same
D/dx.

Part ``shell`` (needs ``free``): the least-squares line C_res(2 ms) = c +
k dx/D through the free reversals at D/dx >= 16 reads the excess as a fluid
shell dragged with the sphere. The DEM then carries it: both Gondret cases
at D/dx 16 and 20 with ``added_mass`` = 1/2 + k dx/D (the held force
returns the same C_M), everything else the default.

Part ``indicator``: three readings for each indicator half-width
``indicator_width`` and penalisation ``penalty_c0`` in :data:`INDICATORS`
(``ibm.volume``, ``ibm.forcing``): the free reversal at D/dx 16, 24 and 32;
the Stokes drag of the periodic array the forcing was calibrated on, at D/dx
8 and 16; and both Gondret cases at D/dx 16 (axisymmetric, the default
collision model). At C0 = 0.3 a narrower indicator drags a thinner shell
but its steady drag falls short; the next pairs lower C0 (a stiffer
forcing) until the steady drag at D/dx 16 is back, which tells whether the
reaction's excess belongs to the width or to the drag; the last keeps the
default but drops the rate that follows the particle's speed (``a`` = 0),
which leaves the Stokes calibration (a sphere at rest) unchanged.

Part ``approach``: the drag at the Reynolds number of the rebound. The St
152 sphere is driven at u_in (Re 164) through 10 D of fluid at rest in the
8 D cylinder, and C_d = F_s / (rho_f u_in^2 pi D^2 / 8) is read at each D of
travel, at the D/dx and (width, C0) of :data:`APPROACH_RUNS`. It is not yet
steady at 10 D (the wake still grows), so the runs compare with each other,
not with a steady correlation; ``cd_spread_last_2D`` is the jitter as the
sphere crosses cells.

Results: ``benchmarks/results/reversal_reaction.json``; parts ``indicator``
and ``approach``, which run only when named (``--parts indicator,approach
--json benchmarks/results/reversal_reaction_indicator.json``), in
``reversal_reaction_indicator.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from benchmarks.common import RESULTS, machine, write_json

RESOLUTION = (12, 16, 20, 24, 32)
#: the times after the reversal at which the impulse and the speed are read [s]
TIMES = (0.2e-3, 0.5e-3, 1e-3, 2e-3)
#: (indicator half-width [cells], penalisation C0, advective weight a) of part
#: ``indicator``: C0 = 0.3 at four widths ((1.25, 0.3, 1) is the scenes'
#: default); the narrower widths with C0 lowered until the steady drag at
#: D/dx 16 is back within about 1%; and the default without the rate that
#: follows the particle's speed (module doc)
INDICATORS = (
    (0.5, 0.3, 1.0),
    (0.75, 0.3, 1.0),
    (1.0, 0.3, 1.0),
    (1.25, 0.3, 1.0),
    (1.0, 0.15, 1.0),
    (0.5, 0.03, 1.0),
    (1.25, 0.3, 0.0),
)
#: D of travel of part ``approach``
APPROACH = 10.0
#: (D/dx, indicator half-width [cells], C0, a) of part ``approach``
APPROACH_RUNS = tuple(
    (r, w, 0.3, a) for w, a in ((1.25, 1.0), (1.25, 0.0)) for r in (12, 16, 20, 24, 32)
) + tuple((r, w, c0, 1.0) for w, c0 in ((1.0, 0.15), (0.5, 0.03)) for r in (16, 24, 32))
#: C_perp at contact (``coupling.added_mass``: 1/2 plus the wall's increment at R/d = 1)
C_CONTACT = 0.803


def estimate(T: float, radius: float, rho_f: float, mu: float) -> float:
    """C_perp at contact plus the unbounded impulsive-start history and Stokes
    impulse over ``T`` [s], in units of rho_f V dU (module doc)."""
    vol = 4.0 / 3.0 * math.pi * radius**3
    history = 12 * radius**2 * math.sqrt(math.pi * rho_f * mu * T)
    stokes = 6 * math.pi * mu * radius * T
    return C_CONTACT + (history + stokes) / (rho_f * vol)


def _case(st: int, res: int, **overrides):
    """``(spec, p)``: the rebound scene and the Gondret case ``st`` at D/dx
    ``res`` (axisymmetric, the scenes' default) with ``overrides`` applied to
    the case's values (callables of those values)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from ibmdem_jax.jobs.rebound_sweep import case_params
    from ibmdem_jax.scenes import registry

    spec = registry.get("rebound")
    c = case_params(st, res, "axisymmetric")
    c.update({k: f(c) for k, f in overrides.items()})
    return spec, spec.resolve(**c)


#: the forcing model's scene parameters a part may set
FORCING_KEYS = ("indicator_width", "penalty_c0", "penalty_advective")


def _forcing(width=None, c0=None, a=None) -> dict:
    """``_case`` overrides for the forcing values that are not None."""
    given = zip(FORCING_KEYS, (width, c0, a))
    return {k: (lambda c, v=v: v) for k, v in given if v is not None}


def _read(row: dict, force, vz, start: int, lag: int, dt: float, scale: float) -> None:
    """Add C_res(T) and v(T) to ``row`` for each T in :data:`TIMES` that the
    series holds: the impulse of ``force`` over ``round(T/dt) + lag``
    samples from ``start`` (``lag`` = 1 when the reversal falls inside step
    ``start``, 0 when it precedes sample ``start``) over ``scale`` =
    rho_f V dU [kg m/s], and the speed at the last of them."""
    for T in TIMES:
        count = int(round(T / dt)) + lag
        if start + count > len(vz):
            continue
        key = f"{T * 1e3:g}ms"
        row[f"C_res_{key}"] = float(-np.sum(force[start : start + count]) * dt / scale)
        row[f"v_{key}"] = float(vz[start + count - 1])


def _fluid_mass(p: dict) -> float:
    """rho_f V [kg] of the case's sphere."""
    return p["rho_f"] * 4.0 / 3.0 * math.pi * (p["diameter"] / 2) ** 3


def reaction(st: int, res: int) -> dict:
    """One default rebound up to 3 ms after its first contact; the impulse and
    speeds of the module doc."""

    def t_end(c):
        drop = c["release_height"] - c["diameter"] / 2
        return 1.15 * drop / c["release_velocity"] + 3e-3

    spec, p = _case(st, res, t_end=t_end)
    t0 = time.perf_counter()
    r = spec.run(spec.build(p), p, progress=False)
    wall = time.perf_counter() - t0
    s = r.series
    t = np.asarray(s["t"])
    vz = np.asarray(s["velocity"])[:, -1]
    vmin, vmax = np.asarray(s["vz_min"]), np.asarray(s["vz_max"])
    force = np.asarray(s["force"])[:, -1]
    up = np.nonzero(vmax > 0)[0]
    if not up.size:
        raise RuntimeError(f"St {st}, D/dx {res}: no reversal by t_end = {p['t_end']:g} s")
    i = int(up[0])
    dt = float(t[1] - t[0])
    v_in = float(-vmin[max(i - 2, 0) : i + 1].min())
    v_out = float(vmax[i : i + 3].max())
    scale = _fluid_mass(p) * (v_in + v_out)
    row = {"st": st, "resolution": res, "dt": dt, "v_in": v_in, "v_out": v_out, "wall_s": wall}
    row["first_step"] = float(-force[i] * dt / scale)
    _read(row, force, vz, i, 1, dt, scale)
    for T in TIMES:
        if f"C_res_{T * 1e3:g}ms" in row:
            row[f"estimate_{T * 1e3:g}ms"] = estimate(T, p["diameter"] / 2, p["rho_f"], p["mu"])
    read = [f"{T * 1e3:g}ms" for T in TIMES if f"C_res_{T * 1e3:g}ms" in row]
    print(
        f"St {st} D/dx {res}: v_in {v_in:.4f} v_out {v_out:.4f}, "
        + ", ".join(f"C_res({k}) {row['C_res_' + k]:.3f} v {row['v_' + k]:.4f}" for k in read),
        flush=True,
    )
    return row


def free_reversal(
    st: int, res: int, width: float | None = None, c0: float | None = None, a: float | None = None
) -> dict:
    """Part ``free`` (module doc): the reversal 4 D from every wall, with the
    indicator half-width ``width`` [cells], the penalisation ``c0`` and its
    advective weight ``a`` (defaults the scenes')."""
    import equinox as eqx
    import jax

    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.coupling.rollout import prescribed_state, release

    spec, p = _case(
        st,
        res,
        box=lambda c: (8 * c["diameter"], 8 * c["diameter"], 16 * c["diameter"]),
        release_height=lambda c: 12.5 * c["diameter"],
        approach_length=lambda c: 3 * c["diameter"],
        t_end=lambda c: 3 * c["diameter"] / c["release_velocity"] + 2.5 * max(TIMES),
        **_forcing(width, c0, a),
    )
    D = p["diameter"]
    sim = make_simulation(spec.build(p))
    prm = sim.params
    t0 = time.perf_counter()

    def pre(s, _):
        return sim.pre_step(s, prm), None

    ps, _ = jax.lax.scan(pre, prescribed_state(sim.state), None, length=sim.n_pre)
    state = release(sim.state, ps)
    v0 = float(-state.dem.particles.vel[0, -1])
    state = eqx.tree_at(lambda s: s.dem.particles.vel, state, -state.dem.particles.vel)

    def step(s, _):
        s = sim.step(s, prm)
        return s, (s.particles.vel[0, -1], s.force[0, -1])

    n = int(round(max(TIMES) / sim.dt))
    _, (vz, force) = jax.lax.scan(step, state, None, length=n)
    vz, force = np.asarray(vz), np.asarray(force)
    wall = time.perf_counter() - t0
    row = {"st": st, "resolution": res, "dt": sim.dt, "v_in": v0, "wall_s": wall}
    row.update({k: p[k] for k in FORCING_KEYS})
    row["height_over_D"] = float(ps.dem.pos[0, -1]) / D
    _read(row, force, vz, 0, 0, sim.dt, _fluid_mass(p) * 2 * v0)
    print(f"free reversal St {st} D/dx {res}: " + json.dumps(row), flush=True)
    return row


def shell_fit(rows: list[dict]) -> dict:
    """Least-squares ``C_res(2 ms) = c + k dx/D`` over the free rows at D/dx >= 16."""
    pts = [(1.0 / r["resolution"], r["C_res_2ms"]) for r in rows if r["resolution"] >= 16]
    x, y = np.array(pts).T
    k, c = np.polyfit(x, y, 1)
    return {"k": float(k), "c": float(c), "max_residual": float(np.abs(c + k * x - y).max())}


def shell(k: float) -> list[dict]:
    """Part ``shell`` (module doc)."""
    from benchmarks.collision_models import gondret_run, walled

    rows = []
    for st in (27, 152):
        for res in (16, 20):
            model = dict(walled(0.24), added_mass=min(0.5 + k / res, 1.0))
            rows.append(gondret_run(st, model, "axisymmetric", res))
    return rows


def steady_drag(width: float, res: int, c0: float, a: float = 1.0) -> dict:
    """Part ``indicator``: Stokes drag of the simple cubic array (scene
    ``drag-periodic``, L/D = 3, the forcing's calibration case) over
    Hasimoto's, at two positions of the centre in its cell."""
    from ibmdem_jax.scenes import registry
    from ibmdem_jax.scenes.drag_periodic import hasimoto

    spec = registry.get("drag-periodic")
    ks = []
    for off in ((0.0, 0.0, 0.0), (0.5, 0.5, 0.5)):
        p = spec.resolve(
            resolution=res,
            box_over_d=3.0,
            offset=off,
            indicator_width=width,
            penalty_c0=c0,
            penalty_advective=a,
        )
        ks.append(spec.run(spec.build(p), p, progress=False).metrics["drag_over_stokes"])
    ref = hasimoto(math.pi / 6 / 27)
    row = {"indicator_width": width, "penalty_c0": c0, "penalty_advective": a, "resolution": res}
    row["drag_ratio"] = [k / ref for k in ks]
    print(f"steady drag w {width} c0 {c0} D/dx {res}: {row['drag_ratio']}", flush=True)
    return row


def approach_drag(
    res: int, width: float | None = None, c0: float | None = None, a: float | None = None
) -> dict:
    """Part ``approach`` (module doc): C_d of the St 152 sphere driven at
    u_in through :data:`APPROACH` D of fluid at rest, read at each D of
    travel from 2 D on, and its spread over the last 2 D."""
    import jax

    from ibmdem_jax.coupling.assemble import make_simulation
    from ibmdem_jax.coupling.rollout import prescribed_state

    L = APPROACH
    spec, p = _case(
        152,
        res,
        box=lambda c: (8 * c["diameter"], 8 * c["diameter"], (L + 6) * c["diameter"]),
        release_height=lambda c: (L + 3.5) * c["diameter"],
        approach_length=lambda c: L * c["diameter"],
        t_end=lambda c: 1.01 * L * c["diameter"] / c["release_velocity"],
        **_forcing(width, c0, a),
    )
    sim = make_simulation(spec.build(p))
    prm = sim.params

    def pre(s, _):
        s = sim.pre_step(s, prm)
        return s, s.force[0, -1]

    t0 = time.perf_counter()
    _, force = jax.lax.scan(pre, prescribed_state(sim.state), None, length=sim.n_pre)
    force = np.asarray(force)
    wall = time.perf_counter() - t0
    U, D = p["release_velocity"], p["diameter"]
    cd = force / (0.5 * p["rho_f"] * U**2 * math.pi * D**2 / 4)
    travel = np.arange(1, len(cd) + 1) * sim.dt * U / D
    row = {"resolution": res, "dt": sim.dt, "wall_s": wall, **{k: p[k] for k in FORCING_KEYS}}
    row["reynolds"] = p["rho_f"] * U * D / p["mu"]
    row["cd_at"] = {f"{x:g}D": float(np.interp(x, travel, cd)) for x in range(2, int(L) + 1)}
    last = cd[travel >= L - 2]
    row["cd_spread_last_2D"] = float((last.max() - last.min()) / last.mean())
    print(
        f"approach drag D/dx {res} w {row['indicator_width']} c0 {row['penalty_c0']} "
        f"a {row['penalty_advective']}: "
        f"C_d(10 D) {row['cd_at']['10D']:.4f}, spread {row['cd_spread_last_2D']:.3f}",
        flush=True,
    )
    return row


def indicator() -> dict:
    """Part ``indicator`` (module doc): the free reversal, the steady drag and
    both Gondret cases at D/dx 16 for each (width, C0, a) in :data:`INDICATORS`."""
    from benchmarks.collision_models import DEFAULT, gondret_run

    out: dict = {"free": [], "drag": [], "gondret": []}
    for w, c0, a in INDICATORS:
        out["free"] += [free_reversal(152, r, w, c0, a) for r in (16, 24, 32)]
        out["drag"] += [steady_drag(w, r, c0, a) for r in (8, 16)]
        model = dict(DEFAULT, indicator_width=w, penalty_c0=c0, penalty_advective=a)
        out["gondret"] += [gondret_run(st, model, "axisymmetric", 16) for st in (152, 27)]
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="run.py reversal_reaction")
    ap.add_argument("--quick", action="store_true", help="St 152 at D/dx 16 and 20 only")
    ap.add_argument("--json", default=str(RESULTS / "reversal_reaction.json"))
    ap.add_argument(
        "--parts",
        default="wall,free,shell",
        help="wall, free, shell; indicator, approach (module doc)",
    )
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    out: dict = {"machine": machine(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    cases = (152,) if args.quick else (152, 27)
    res = (16, 20) if args.quick else RESOLUTION
    if "wall" in parts:
        out["rows"] = [reaction(st, r) for st in cases for r in res]
    if "free" in parts:
        out["free"] = [free_reversal(152, r) for r in res]
    if "shell" in parts:
        if "free" not in out:
            raise SystemExit("part shell needs part free")
        out["shell_fit"] = shell_fit(out["free"])
        out["shell"] = shell(out["shell_fit"]["k"])
    if "indicator" in parts:
        out["indicator"] = indicator()
    if "approach" in parts:
        out["approach"] = [approach_drag(*run) for run in APPROACH_RUNS]
    write_json(out, args.json)
    return out


if __name__ == "__main__":
    main()

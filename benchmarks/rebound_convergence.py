"""The Gondret rebounds under time-step and grid refinement.

    python benchmarks/run.py rebound_convergence [--quick] [--json FILE]
        [--parts dt,dx,tc,inside|film|instant|contact|within_m]

A contact lasts t_c = 1e-4 s; the fluid step at the advective Courant number
``cfl`` = 0.3 is 172 us (St 27) and 77 us (St 152) at D/dx = 20, so the
default couples a contact shorter than, or close to, one fluid step. This
benchmark asks whether the rebound it gives is converged, i.e. whether the
first apex and the second impact time stay put when dt and dx shrink with the
contact parameters fixed (the paper's: e_max 0.97, t_c 1e-4 s, eta/R 4e-4).

Parts (each scene run in a fresh process, axisymmetric tier, 8 D cylinder,
:func:`benchmarks.collision_models.gondret_run`):

1. ``dt``: D/dx = 20, ``cfl`` in :data:`CFL`, for the default coupling
   (wall added mass, eq. (6) x 0.24 on separation) and for the resolved
   reference :data:`RESOLVED` (the same film, no carried added mass and no
   compensation): once the fluid step resolves the contact the two should
   agree;
2. ``dx``: the default at ``cfl`` = 0.3, D/dx in :data:`RESOLUTION` (dt
   shrinks with dx), and at D/dx 32 with ``cfl`` = 0.6 (the dt of D/dx 16);
3. ``tc``: the default at D/dx = 20 with t_c scaled with dt (dt/t_c held at
   its ``cfl`` = 0.3 value, 1.72 at St 27 and 0.77 at St 152): how much of
   the dt dependence is dt/t_c;
4. ``inside``: the default at D/dx = 20 with t_c = dt/5, a contact that
   always ends inside one fluid step (the added-mass model's premise; a
   steel-glass contact of these spheres lasts 15-32 us by Hertz, under the
   77-172 us step at cfl 0.3), refined in dt;
5. ``film`` (``--json`` to keep it apart): the default at D/dx = 20 and
   ``cfl`` = 0.0375 (time-converged) with the separation factor s in
   :data:`FILM_S` at St 27 and s = 0 at St 152: whether any admissible s
   meets 5 % once dt is converged;
6. ``instant`` (``--json`` to keep it apart): no tuned film parameter and a
   contact inside the step, :data:`INSTANT`: s = 0 (the film cavitates on
   separation) with ``collision = 'within_step'`` (t_c_eff = min(t_c, dt/5)),
   ``cfl`` in :data:`CFL` at D/dx = 20, then D/dx in :data:`INSTANT_RES` at
   ``cfl`` = 0.0375; its figure is ``rebound_convergence_instant.png``;
7. ``contact`` (``--json`` to keep it apart): s = 0 at D/dx 20 with t_c in
   :data:`CONTACT_TC` at ``cfl`` 0.0375 and 0.01875 (dt = 21 and 11 us at
   St 27, 9.6 and 4.8 us at St 152): whether a time-converged rebound
   depends on t_c itself or on how many fluid steps resolve the contact;
   then the paper's t_c at ``cfl`` 0.009375, and :data:`INSTANT` at ``cfl``
   0.0375 with the wall's added-mass increment left out (C_M = 1/2);
8. ``within_m`` (``--json`` to keep it apart): :data:`INSTANT` at D/dx 20 and
   ``cfl`` 0.0375 with M = ``within_step`` in :data:`WITHIN_M`: whether the
   within-step result depends on how short the contact is made.

Results: ``benchmarks/results/rebound_convergence.json`` (parts 1-4),
``rebound_convergence_film.json`` (part 5), ``rebound_convergence_instant.json``
(part 6), ``rebound_convergence_contact.json`` (part 7),
``rebound_convergence_within_m.json`` (part 8) and
``rebound_convergence.png`` (apex and second-impact errors against dt).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

from benchmarks.collision_models import ADDED_MASS, gondret_run
from benchmarks.common import RESULTS, machine, write_json

#: advective Courant numbers of part ``dt`` (0.3 is the scenes' default)
CFL = (0.3, 0.15, 0.075, 0.0375, 0.01875)
RESOLUTION = (12, 16, 20, 24, 28, 32)
#: the resolved reference: the default's film, no carried added mass, no compensation
RESOLVED = dict(ADDED_MASS, added_mass=0.0, lub_separation=0.24)
ST = (27, 152)
#: part ``instant``: the contact ends within dt / 5 (``Contact.within_step``), no film on separation
INSTANT = dict(collision="within_step", within_step=5, lub_separation=0.0)
#: M of part ``within_m`` (:data:`INSTANT` has 5)
WITHIN_M = (2, 10)
#: contact times [s] of part ``contact`` (1e-4 is the paper's)
CONTACT_TC = (1e-4, 5e-5, 2.5e-5, 1.25e-5)
#: D/dx of part ``instant``'s grid refinement at cfl 0.0375 (D/dx 20 is in its dt refinement)
INSTANT_RES = (12, 16, 24, 28, 32)
#: separation factors of part ``film`` (the default is 0.24; s >= 0)
FILM_S = (0.0, 0.05, 0.1)
#: the series the figure draws, and their markers
MARKS = {"dt/default": "o", "dt/resolved": "s", "tc/default": "^", "inside/default": "v"}


def _dt(st: int, cfl: float, res: int) -> float:
    """The scene's own fluid step [s] for St ``st`` at ``cfl`` and D/dx ``res``
    (``coupling.assemble.natural_dt`` of the case :func:`gondret_run` builds)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from benchmarks.accuracy_cases import rebound_params
    from ibmdem_jax.coupling.assemble import natural_dt
    from ibmdem_jax.scenes import registry

    spec = registry.get("rebound")
    p = spec.resolve(**rebound_params(st, res, "axisymmetric", 8.0, cfl=cfl))
    return natural_dt(spec.build(p))


def _jobs(parts: set[str], quick: bool) -> list[tuple[str, int, dict, int]]:
    cfl = CFL[:2] if quick else CFL
    res = (16, 20) if quick else RESOLUTION
    jobs = []
    if "dt" in parts:
        for c in cfl:
            for name, model in (("default", {}), ("resolved", RESOLVED)):
                jobs += [(f"dt/{name}", st, dict(model, cfl=c), 20) for st in ST]
    if "dx" in parts:
        jobs += [("dx/default", st, {"cfl": 0.3}, r) for r in res for st in ST]
        if not quick:
            jobs += [("dx/default_cfl0.6", st, {"cfl": 0.6}, 32) for st in ST]
    if "tc" in parts:
        for c in cfl[1:3]:
            jobs += [("tc/default", st, {"cfl": c, "t_c": 1e-4 * c / 0.3}, 20) for st in ST]
    if "inside" in parts:
        for c in cfl[:3]:
            jobs += [("inside/default", st, {"cfl": c, "t_c": _dt(st, c, 20) / 5}, 20) for st in ST]
    if "film" in parts:
        jobs += [("film/default", 27, {"cfl": 0.0375, "lub_separation": s}, 20) for s in FILM_S]
        jobs.append(("film/default", 152, {"cfl": 0.0375, "lub_separation": 0.0}, 20))
    if "contact" in parts:
        for c in cfl[3:]:
            jobs += [
                ("contact/s0", st, {"cfl": c, "lub_separation": 0.0, "t_c": t_c}, 20)
                for t_c in CONTACT_TC
                for st in ST
            ]
        # the paper's t_c over 19 (St 27) and 42 (St 152) fluid steps; and the
        # within-step contact carrying the isolated sphere's C_M = 1/2 only
        jobs += [("contact/s0", st, {"cfl": cfl[-1] / 2, "lub_separation": 0.0}, 20) for st in ST]
        no_wall = dict(INSTANT, cfl=0.0375, wall_added_mass=False)
        jobs += [("contact/within_step_no_wall_mass", st, no_wall, 20) for st in ST]
    if "within_m" in parts:
        jobs += [
            ("within_m/s0", st, dict(INSTANT, cfl=0.0375, within_step=m), 20)
            for m in WITHIN_M
            for st in ST
        ]
    if "instant" in parts:
        runs = [(c, 20) for c in cfl] + [(0.0375, r) for r in INSTANT_RES if not quick]
        for c, r in runs:
            jobs += [("instant/s0", st, dict(INSTANT, cfl=c), r) for st in ST]
    return jobs


def _run(job) -> dict:
    series, st, model, res = job
    row = gondret_run(st, model, res=res)
    row["series"] = series
    return row


def plot(rows: list[dict], path) -> None:
    """Apex and second-impact errors [%] against dt [1e-4 s], one panel per St."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, st in zip(axes, ST, strict=True):
        for (series, mark), color in zip(MARKS.items(), ("C0", "C1", "C2", "C3"), strict=True):
            sel = sorted(
                (r for r in rows if r["series"] == series and r["st"] == st),
                key=lambda r: r["dt"],
            )
            if not sel:
                continue
            x = [r["dt"] / 1e-4 for r in sel]
            kw = dict(color=color, marker=mark)
            ax.plot(x, [100 * r["apex_error"] for r in sel], "-", label=f"{series} apex", **kw)
            t2 = [(xi, r["second_impact_error"]) for xi, r in zip(x, sel, strict=True)]
            t2 = [(xi, 100 * e) for xi, e in t2 if e is not None]
            if t2:
                lab = f"{series} 2nd impact"
                ax.plot(*zip(*t2, strict=True), "--", mfc="none", label=lab, **kw)
        ax.axhspan(-5, 5, color="0.9")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("fluid step dt / 1e-4 s (D/dx = 20)")
        ax.set_title(f"Gondret St {st}, axisymmetric")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("error against the experiment [%]")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_instant(rows: list[dict], path) -> None:
    """Part ``instant``: errors [%] against dt at D/dx 20 and against D/dx at cfl 0.0375."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sel = [r for r in rows if r["series"] == "instant/s0"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    panels = (
        (lambda r: r["resolution"] == 20, lambda r: r["dt"] / 1e-4, "dt / 1e-4 s (D/dx = 20)"),
        (lambda r: r["model"]["cfl"] == 0.0375, lambda r: r["resolution"], "D/dx (cfl = 0.0375)"),
    )
    for ax, (keep, x_of, xlabel) in zip(axes, panels, strict=True):
        for st, color in zip(ST, ("C0", "C3"), strict=True):
            pts = sorted((x_of(r), r) for r in sel if r["st"] == st and keep(r))
            x = [p[0] for p in pts]
            ax.plot(
                x, [100 * p[1]["apex_error"] for p in pts], "o-", color=color, label=f"St {st} apex"
            )
            t2 = [(xi, p[1]["second_impact_error"]) for xi, p in zip(x, pts, strict=True)]
            t2 = [(xi, 100 * e) for xi, e in t2 if e is not None]
            if t2:
                ax.plot(
                    *zip(*t2, strict=True),
                    "s--",
                    mfc="none",
                    color=color,
                    label=f"St {st} 2nd impact",
                )
        ax.axhspan(-5, 5, color="0.9")
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[0].set_xscale("log")
    axes[0].set_ylabel("error against the experiment [%]")
    axes[0].set_title("within-step contact, s = 0: dt")
    axes[1].set_title("the same: grid")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="rebound_convergence")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=None, help="output file (default: results/)")
    ap.add_argument("--parts", default="dt,dx,tc,inside")
    ap.add_argument("--workers", type=int, default=2, help="scene processes at once")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with ThreadPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_run, _jobs(set(args.parts.split(",")), args.quick)))
    out = {
        "machine": machine(),
        "workers": args.workers,
        "quick": args.quick,
        "rows": rows,
        "wall_s": time.perf_counter() - t0,
    }
    sfx = "_quick" if args.quick else ""
    path = write_json(out, args.json or RESULTS / f"rebound_convergence{sfx}.json")
    if any(r["series"] in MARKS for r in rows):
        plot(rows, path.with_suffix(".png"))
    if any(r["series"] == "instant/s0" for r in rows):
        plot_instant(rows, path.with_name("rebound_convergence_instant.png"))
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()

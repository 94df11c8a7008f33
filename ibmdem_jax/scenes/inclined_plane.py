"""``inclined-plane``: a granular bed flowing down a slope in a viscous fluid (paper, sec. 4).

Izard, Bonometti & Lacaze 2013, section 4: 250 mobile grains (mean diameter
D = 5 mm, sizes uniform within +-20 % so that the bed does not crystallise;
rho_p = 8000 kg/m^3, mu_c = 0.25, e_max = 0.87, t_c = 1e-4 s, eta/R = 4e-4)
over a bottom layer of fixed grains of the same mean size, in a fluid of
rho = 1000 kg/m^3, mu = 1 Pa s, on a 22 degree slope. Domain 10 D along the
slope (x, periodic), 3 D across (y, periodic), 10 D along the bed normal (z:
no-slip bed at z = 0, free-slip top), D/dx = 10 in every direction. The
paper calls the bed normal y; here it is z, the last axis.

Gravity ``g = 9.81 (sin th, 0, -cos th)``: its bed-normal part is balanced by
a hydrostatic pressure, its along-slope part drives the fluid as a body
force (derivation in docs/coupling.md). The bed is a seeded, reproducible
dry deposition (:func:`.bed.deposit_bed`) under gravity normal to the bed.
Switches: ``fluid`` (off: the dry bed, DEM only) and ``grains`` (off: the
grain-free film, fluid only).

Time step: ``u_ref`` is the grain-free film's surface speed
``g sin th H^2 / (2 nu)``; ``dt = min(cfl h / u_ref, diffusion_number
h^2/nu)``, rounded so that the run is a whole number of records of
``record_every`` steps.

Series (one record every ``record_every`` steps; z at the cell centres):

- ``t`` [s];
- ``fluid_velocity`` (nz,) [m/s]: the fluid-phase mean of u_x over each
  plane z, ``(<u> - phi u_s) / (1 - phi)``, where ``<u>`` is the plane mean
  of the grid velocity (inside grains the IBM velocity is the grains'),
  ``phi(z)`` the solid area fraction of the plane (all grains) and ``u_s``
  the area-weighted grain velocity of that plane (fixed grains at rest);
- ``grain_velocity`` (nz,) [m/s]: the area-weighted mean u_x of the mobile
  grains cut by each plane (NaN where none is);
- ``solid_fraction`` (nz,): phi(z);
- ``fluid_flux`` [m^2/s]: ``int (1 - phi) u_f dz`` per unit width;
- ``grain_flux`` [m^2/s]: ``int phi_mobile u_s dz`` per unit width;
- ``bed_height`` [m]: the top of the highest plane whose solid fraction is
  at least ``BED_FRACTION`` = 0.25 (the packed bed holds ~0.55; one grain
  alone cuts at most 0.026 of a 10 D x 3 D plane, so saltating grains do not
  count);
- ``mean_grain_speed`` [m/s]: mean |U| of the mobile grains;
- ``max_overlap`` [m]: the largest grain-grain or grain-wall overlap.

Metrics: time averages over the last ``average_fraction`` of the run of the
fluxes, bed height and profiles; ``grain_free_flux`` (``g sin th H^3/(3 nu)``,
the analytic film); ``quasi_steady_time`` (the first record after which the
fluid flux, or the grain flux in a dry run, stays within 5 % of its window
mean); in the bed (planes below ``bed_height`` with phi > 0.2), the window
means of the fluid and grain velocities (``bed_fluid_velocity``,
``bed_grain_velocity``), their difference ``bed_velocity_difference`` and
the scatters ``bed_grain_velocity_scatter`` and
``bed_velocity_difference_scatter`` (standard deviations over the window's
records of the in-bed grain velocity and of the difference);
``max_overlap_ratio`` (largest
overlap over the records / mean R); ``reallocations`` (pair-list growths,
each step that overflowed re-run: none lost). Figure ``profiles``: the
paper's figure 3b, fluid and grain velocity profiles with the grain-free
half-Poiseuille profile.
"""

from __future__ import annotations

import math

import numpy as np

from ..coupling.assemble import make_simulation, natural_dt
from ..coupling.rollout import run_simulation
from ..scene import (
    Domain,
    Effects,
    Fluid,
    Gravity,
    Particles,
    Scene,
    TimeControl,
    Wall,
)
from .common import contact_part, numerics_part
from .inclined_observables import _gravity, _lengths, make_observe, metrics
from .registry import DTYPE, FORCING_PARAMS, LUB_FORM, SOLVER, Param, RunResult, SceneSpec, register

PARAMS = (
    Param("n_grains", 250, "-", "mobile grains", int, 1, 100000),
    Param("diameter", 5e-3, "m", "mean grain diameter D", float, 0.0, None, lo_open=True),
    Param("spread", 0.2, "-", "diameters uniform in D (1 +- spread)", float, 0.0, 0.5),
    Param("rho_p", 8000.0, "kg/m^3", "grain density", float, 0.0, None, lo_open=True),
    Param("rho_f", 1000.0, "kg/m^3", "fluid density", float, 0.0, None, lo_open=True),
    Param("mu", 1.0, "Pa s", "fluid dynamic viscosity", float, 0.0, None, lo_open=True),
    Param("slope", 22.0, "deg", "slope angle theta", float, 0.0, 90.0, hi_open=True),
    Param("length", 10.0, "D", "domain along the slope (periodic)", float, 0.0, None, True),
    Param("width", 3.0, "D", "domain across the slope (periodic)", float, 0.0, None, True),
    Param("height", 10.0, "D", "domain along the bed normal", float, 0.0, None, True),
    Param("resolution", 10, "-", "cells per mean diameter D/dx", int, 5, 64),
    Param("fluid", True, "-", "fluid on (off: the dry bed)", bool),
    Param("grains", True, "-", "grains on (off: the grain-free film)", bool),
    Param("seed", 0, "-", "seed of the bed deposition", int, 0, None),
    Param("e_max", 0.87, "-", "dry restitution", float, 0.0, 1.0, lo_open=True),
    Param("t_c", 1e-4, "s", "contact time", float, 0.0, None, lo_open=True),
    Param("mu_c", 0.25, "-", "Coulomb friction coefficient", float, 0.0, None),
    Param("eta", 4e-4, "-", "roughness eta / R of eq. (6)", float, 0.0, None, lo_open=True),
    Param("lub_cutoff", 0.5, "-", "lubrication cut-off / R", float, 0.0, None, lo_open=True),
    Param("lub_separation", 0.0, "-", "eq. (6) factor while a gap opens", float, 0.0, 1.0),
    LUB_FORM,
    Param("lubrication", True, "-", "eq. (6) lubrication (with the fluid)", bool),
    Param("steps_per_tc", 20, "-", "DEM substeps per contact time", int, 1, 1000),
    Param("t_end", 1.0, "s", "simulated time", float, 0.0, None, lo_open=True),
    Param("cfl", 0.5, "-", "Courant number on the film speed", float, 0.0, 1.0, lo_open=True),
    Param("diffusion_number", 1.0, "-", "cap on nu dt / dx^2", float, 0.0, 2.0, lo_open=True),
    Param("dry_dt", 1e-3, "s", "record interval of a dry run", float, 0.0, None, lo_open=True),
    Param("record_every", 20, "-", "steps per record", int, 1, 100000),
    Param("average_fraction", 0.25, "-", "final fraction averaged", float, 0.0, 1.0, True),
    Param(
        "inertia", "explicit", "-", "internal-fluid inertia", str, choices=("implicit", "explicit")
    ),
    Param("added_mass", 0.5, "-", "C_M carried through collisions", float, 0.0, 1.0),
    *FORCING_PARAMS,
    Param("advection", "central", "-", "advection scheme", str, choices=("central", "van_leer")),
    DTYPE,
    SOLVER,
)


def effect_names(p: dict) -> frozenset:
    """The effects a parameter set calls for (without building the bed)."""
    fx = {"gravity"}
    if p["fluid"]:
        fx |= {"fluid", "advection", "body_force"}
    if p["grains"]:
        fx |= {"wall_contact", "pair_contact", "friction", "rotation"}
        if p["fluid"]:
            fx.add("ibm")
            if p["lubrication"]:
                fx.add("lubrication")
    if not (p["fluid"] or p["grains"]):
        raise ValueError("fluid = False and grains = False leave nothing to simulate")
    return frozenset(fx)


def film_speed(p: dict) -> float:
    """Surface speed of the grain-free film, ``g sin th H^2 / (2 nu)`` [m/s]."""
    H = _lengths(p)[0][2]
    return _gravity(p)[0] * H * H / (2 * p["mu"] / p["rho_f"])


def build(p: dict) -> Scene:
    from .bed import deposit_bed

    fx = effect_names(p)
    lengths, cells = _lengths(p)
    domain = Domain(
        lengths, cells, (("periodic",) * 2, ("periodic",) * 2, ("no-slip", "free-slip"))
    )
    parts = walls = contact = None
    if p["grains"]:
        contact = contact_part(p)  # validated before the deposition uses t_c, e_max
        bed = deposit_bed(
            n_grains=p["n_grains"],
            diameter=p["diameter"],
            spread=p["spread"],
            box_d=(p["length"], p["width"], p["height"]),
            rho_p=p["rho_p"],
            e_max=p["e_max"],
            t_c=p["t_c"],
            mu_c=p["mu_c"],
            seed=p["seed"],
            steps_per_tc=p["steps_per_tc"],
        )
        n = len(bed.radius)
        parts = Particles(
            position=np.asarray(bed.position),
            velocity=np.zeros((n, 3)),
            omega=np.zeros((n, 3)),
            radius=np.asarray(bed.radius),
            density=np.full(n, p["rho_p"]),
            fixed=tuple(bool(f) for f in bed.fixed),
        )
        ez = np.array([0.0, 0.0, 1.0])
        walls = (Wall(np.zeros(3), ez), Wall(lengths[2] * ez, -ez))
    numerics = numerics_part(p, coupled="ibm" in fx)
    time = TimeControl(
        t_end=p["t_end"],
        dt=None if p["fluid"] else p["dry_dt"],
        cfl=p["cfl"],
        u_ref=film_speed(p),
        diffusion_number=p["diffusion_number"],
    )
    return Scene(
        name="inclined-plane",
        effects=Effects(fx),
        time=time,
        domain=domain,
        fluid=Fluid(rho=p["rho_f"], mu=p["mu"]) if p["fluid"] else None,
        particles=parts,
        walls=walls or (),
        gravity=Gravity(_gravity(p)),
        contact=contact,
        numerics=numerics,
    )


def record_dt(scene: Scene, k: int) -> float:
    """The outer step [s]: the scene's own, shortened so that ``t_end`` is a whole
    number of records of ``k`` steps."""
    n = math.ceil(scene.time.t_end / natural_dt(scene) - 1e-9)
    return scene.time.t_end / (math.ceil(n / k) * k)


def profiles_figure(series: dict, p: dict, path) -> None:
    """The paper's figure 3b (:func:`ibmdem_jax.plots.profiles_figure`)."""
    from ..plots.profiles import profiles_figure as draw

    draw(series, p, path)


def simulate(scene: Scene, p: dict, progress: bool = True):
    """Assemble and run: ``(state, series, sim, events)``."""
    k = p["record_every"]
    sim = make_simulation(scene, dt=record_dt(scene, k))
    events: list = []
    state, series = run_simulation(
        sim,
        make_observe(sim, p),
        progress=progress,
        desc="inclined-plane",
        every=k,
        events=events,
        walls=scene.walls,
    )
    return state, series, sim, events


def run(scene: Scene, p: dict, progress: bool = True) -> RunResult:
    state, series, sim, events = simulate(scene, p, progress)
    m = metrics(series, p, sim, events)
    fields = {}
    if sim.kind != "dem":
        fl = state.fluid if sim.kind == "coupled" else state
        fields = {f"u{a}": np.asarray(c) for a, c in enumerate(fl.u)}
    attrs = {"dt": sim.dt, "substeps": sim.n_sub, "record_every": p["record_every"]}
    if sim.grid is not None:
        attrs.update({"spacing": sim.grid.spacing, "bc": str(sim.grid.bc)})
    if sim.kind != "fluid":
        part = state.particles if sim.kind == "dem" else state.dem.particles
        fields.update(
            {
                "particle_position": np.asarray(part.pos),
                "particle_velocity": np.asarray(part.vel),
                "particle_radius": np.asarray(part.radius),
            }
        )
    figures = {"profiles": lambda path: profiles_figure(series, p, path)}
    return RunResult(
        metrics=m,
        steps=sim.n_steps,
        series=series,
        fields=fields,
        attrs=attrs,
        figures=figures,
        state=state,
    )


SPEC = register(
    SceneSpec(
        "inclined-plane",
        __doc__.splitlines()[0].split(": ", 1)[1],
        PARAMS,
        build,
        run,
        effects=effect_names,
    )
)

__all__ = ["PARAMS", "SPEC", "build", "effect_names", "film_speed", "metrics", "run", "simulate"]

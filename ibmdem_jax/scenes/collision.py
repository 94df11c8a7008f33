"""``collision``: one dry sphere hits a wall or another sphere (DEM only, no fluid).

Izard, Bonometti & Lacaze 2013, sec. 2.2: linear spring-dashpot normal force
from (t_c, e_max), tangential spring k_t = 0.2 k_n with Coulomb limit mu_c.
The projectile (radius R, density rho) approaches at speed ``v_in`` with
impact angle ``angle_deg`` from the contact normal (z) and spin ``spin_in``
about y. For ``target = particle`` the target has the same radius and mass
``mass_ratio`` times the projectile's, and the projectile is aimed so that
the line of centres is along z at first touch.

Metrics (centre-of-mass frame, normal n = z, tangent t = x):

- ``restitution`` = |v_n out| / |v_n in| of the relative velocity
- ``contact_time`` [s], from the overlap's zero crossings (linear interpolation)
- ``tangential_restitution`` = -v_c,t out / v_c,t in of the contact-point slip
  velocity v_c = v_1 - v_2 - (R_1 w_1 + R_2 w_2) x n (None when v_c,t in = 0)
- ``spin_out`` [rad/s] projectile's w_y after the impact
- ``max_overlap_ratio`` = max overlap / R
- ``impulse_ratio`` = |J_t| / |J_n| on the projectile (<= mu_c by Coulomb)
- ``angular_momentum_change``: change of m R v_t + I w_y (projectile, about
  the contact point) divided by m R v_in
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from ..coupling.assemble import make_simulation
from ..coupling.rollout import run_simulation
from ..scene import Contact, Effects, Numerics, Particles, Scene, TimeControl, Wall
from .registry import DTYPE, Param, RunResult, SceneSpec, register

PARAMS = (
    Param("e_max", 0.87, "-", "dry restitution coefficient", float, 0.0, 1.0, lo_open=True),
    Param("t_c", 1e-4, "s", "binary contact time", float, 0.0, None, lo_open=True),
    Param("mu_c", 0.0, "-", "Coulomb friction coefficient", float, 0.0, None),
    Param("target", "wall", "-", "what the sphere hits", str, choices=("wall", "particle")),
    Param("mass_ratio", 1.0, "-", "target mass / projectile mass", float, 0.0, None, lo_open=True),
    Param("radius", 1e-3, "m", "sphere radius R", float, 0.0, None, lo_open=True),
    Param("density", 7800.0, "kg/m^3", "projectile density", float, 0.0, None, lo_open=True),
    Param("v_in", 1.0, "m/s", "impact speed", float, 0.0, None, lo_open=True),
    Param("angle_deg", 0.0, "deg", "impact angle from the normal", float, 0.0, 90.0, hi_open=True),
    Param("spin_in", 0.0, "rad/s", "initial spin about y", float),
    Param("substeps", 20, "-", "DEM steps per contact time t_c", int, 4, 100000),
    Param(
        "coefficients",
        "paper",
        "-",
        "gamma_n, k_n as in the paper or exact for the clipped law",
        str,
        choices=("paper", "exact"),
    ),
    DTYPE,
)

START_GAP_STEPS = 2.37  # normal gap at start, in steps of approach (an arbitrary phase)


def build(p: dict) -> Scene:
    r, rho, v = p["radius"], p["density"], p["v_in"]
    th = math.radians(p["angle_deg"])
    vel = np.array([v * math.sin(th), 0.0, -v * math.cos(th)])
    dt = p["t_c"] / p["substeps"]
    back = START_GAP_STEPS * dt / math.cos(th)  # time of flight to first touch
    fx = {"wall_contact" if p["target"] == "wall" else "pair_contact"}
    if p["mu_c"] > 0:
        fx |= {"friction", "rotation"}
    if p["target"] == "wall":
        touch = np.array([0.0, 0.0, r])
        parts = Particles(
            (touch - vel * back)[None],
            vel[None],
            np.array([[0.0, p["spin_in"], 0.0]]),
            np.array([r]),
            np.array([rho]),
            (False,),
        )
        walls = (Wall(np.zeros(3), np.array([0.0, 0.0, 1.0])),)
    else:
        touch = np.array([0.0, 0.0, 2 * r])
        parts = Particles(
            np.stack([touch - vel * back, np.zeros(3)]),
            np.stack([vel, np.zeros(3)]),
            np.array([[0.0, p["spin_in"], 0.0], [0.0, 0.0, 0.0]]),
            np.array([r, r]),
            np.array([rho, rho * p["mass_ratio"]]),
            (False, False),
        )
        walls = ()
    n_steps = math.ceil(START_GAP_STEPS + 3 * p["substeps"])
    return Scene(
        name="collision",
        effects=Effects(frozenset(fx)),
        time=TimeControl(t_end=n_steps * dt, dt=dt),
        particles=parts,
        walls=walls,
        contact=Contact(
            e_max=p["e_max"],
            t_c=p["t_c"],
            mu_c=p["mu_c"],
            steps_per_tc=p["substeps"],
            coefficients=p["coefficients"],
        ),
        numerics=Numerics(dtype=p["dtype"]),
    )


def _crossings(t, x):
    """Linear-interpolated first up-crossing and last down-crossing of x = 0."""
    pos = x > 0
    if not pos.any():
        return math.nan, math.nan
    a = int(np.argmax(pos))
    b = len(x) - 1 - int(np.argmax(pos[::-1]))
    t_on = t[a - 1] + (t[a] - t[a - 1]) * (-x[a - 1]) / (x[a] - x[a - 1]) if a > 0 else t[0]
    if b + 1 < len(x):
        t_off = t[b] + (t[b + 1] - t[b]) * x[b] / (x[b] - x[b + 1])
    else:
        t_off = math.nan
    return t_on, t_off


def run(scene: Scene, p: dict, progress: bool = True) -> RunResult:
    sim = make_simulation(scene)
    particles = sim.state.particles
    r = p["radius"]
    wall = p["target"] == "wall"

    def observe(s):
        q = s.particles
        if wall:
            overlap = q.radius[0] - q.pos[0, 2]
            vrel, spin = q.vel[0], q.radius[0] * q.omega[0, 1]
        else:
            overlap = 2 * r - jnp.linalg.norm(q.pos[0] - q.pos[1])
            vrel = q.vel[0] - q.vel[1]
            spin = q.radius[0] * q.omega[0, 1] + q.radius[1] * q.omega[1, 1]
        return {
            "t": s.time,
            "overlap": overlap,
            "v_n": vrel[2],
            "v_t": vrel[0],
            "slip": vrel[0] - spin,
            "v1": q.vel[0],
            "omega1": q.omega[0],
        }

    n_steps = sim.n_steps
    obs0 = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], observe(sim.state))
    state, series = run_simulation(
        sim, observe, progress=progress, desc="collision", walls=scene.walls
    )
    series = {k: np.concatenate([obs0[k], series[k]]) for k in series}
    t, ov = series["t"], series["overlap"]
    t_on, t_off = _crossings(t, ov)
    slip_in, slip_out = float(series["slip"][0]), float(series["slip"][-1])
    m1 = float(particles.mass[0])
    i1 = float(particles.inertia[0])
    v1_in, v1_out = series["v1"][0], series["v1"][-1]
    w_in, w_out = series["omega1"][0], series["omega1"][-1]
    jn = m1 * abs(v1_out[2] - v1_in[2])
    jt = m1 * abs(v1_out[0] - v1_in[0])
    dl = (m1 * r * (v1_out[0] - v1_in[0]) + i1 * (w_out[1] - w_in[1])) / (m1 * r * p["v_in"])
    metrics = {
        "restitution": abs(float(series["v_n"][-1])) / abs(float(series["v_n"][0])),
        "contact_time": t_off - t_on,
        "tangential_restitution": (-slip_out / slip_in) if slip_in != 0 else None,
        "spin_out": float(w_out[1]),
        "max_overlap_ratio": float(ov.max()) / r,
        "impulse_ratio": jt / jn,
        "angular_momentum_change": float(dl),
        "dt": float(scene.time.dt),
    }
    return RunResult(metrics=metrics, steps=n_steps, series=series, state=state)


SPEC = register(
    SceneSpec("collision", __doc__.splitlines()[0].split(": ", 1)[1], PARAMS, build, run)
)


def simulate(progress: bool = False, **values) -> RunResult:
    """Resolve parameters (defaults + ``values``), build and run; for tests and notebooks."""
    p = SPEC.resolve(**values)
    return run(build(p), p, progress=progress)

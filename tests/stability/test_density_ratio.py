"""Density ratios from light to heavy: the inertia models' stability limits
and the acceptance cases of light, neutral and slightly heavy spheres.

The limits (derived in :mod:`ibmdem_jax.coupling.step`, enforced by
:meth:`~ibmdem_jax.coupling.models.InertiaModel.check`) are tested on both
sides: below the measured onset the lag amplifies every step and the run
guard stops the run; just above the enforced limit the run stays bounded.
The refusal is bypassed (``monkeypatch``) to run below the limit.

Physics cases (axisymmetric tier, the sphere on the axis of a closed
cylinder of radius ``R_t = sqrt(Lx Ly / pi)``):

- a light sphere (rho_p/rho_f = 0.5) rises to a steady speed that converges
  with resolution (D/dx 10, 15, 20);
- a slightly heavy sphere (1.2) settles through the closed box onto its floor
  and comes to rest; its terminal velocity converges to within 5 % of the
  confined-drag estimate: Schiller-Naumann drag times the Haberman & Sayre
  (1958) wall factor of the tube, ``K = 1.80`` at ``a / R_t = 0.22``.
"""

import dataclasses
import math

import equinox as eqx
import jax
import numpy as np
import pytest

from ibmdem_jax.core.results import SimulationError
from ibmdem_jax.correlations import confined_schiller_naumann_velocity, tube_factor
from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.coupling.models import MeasuredInternal
from ibmdem_jax.coupling.rollout import run_simulation
from ibmdem_jax.scenes import registry
from ibmdem_jax.scenes.settling import observe

D, RHO_F, MU = 4e-3, 1000.0, 0.05


def _params(ratio, resolution, geometry="axisymmetric", box=(6 * D, 6 * D, 16 * D), **kw):
    spec = registry.get("settling")
    base = dict(
        diameter=D,
        rho_p=ratio * RHO_F,
        rho_f=RHO_F,
        mu=MU,
        box=box,
        release_height=3 * D,
        resolution=resolution,
        t_end=0.5,
        geometry=geometry,
        lubrication=kw.pop("lubrication", False),
        dtype="float64",
    )
    base.update(kw)
    base["mu"] = kw.get("mu", MU)
    return spec, spec.resolve(**base)


def _unlimited(monkeypatch):
    monkeypatch.setattr(MeasuredInternal, "TRANSLATION_LAG", 0.0)
    monkeypatch.setattr(MeasuredInternal, "MIN_TRANSLATION", ((0.0, 0.0), (1.0, 0.0)))
    monkeypatch.setattr(MeasuredInternal, "ROTATION_LAG", 0.0)


def _rise(ratio, resolution, steps, **kw):
    spec, p = _params(ratio, resolution, t_end=10.0, **kw)
    sim = make_simulation(spec.build(p))
    sim = dataclasses.replace(sim, n_steps=steps)
    _, series = run_simulation(sim, observe, progress=False)
    return np.asarray(series["velocity"])[:, -1]


@pytest.mark.slow
def test_translational_limit_brackets_the_onset(monkeypatch):
    """C_M = 0, axisymmetric D/dx 10: enforced limit c_t = 5/10 = 0.5. At
    0.3 (below the measured onset 0.35-0.4) the lagged added mass amplifies
    the acceleration by |G| ~ c_t / ratio > 1 per step and the guard stops
    the run (measured: speed bound passed at step 9); at 0.55 the sphere
    rises steadily (200 steps, speed within 1 % of its final value)."""
    _unlimited(monkeypatch)
    with pytest.raises(SimulationError, match="velocity|non-finite"):
        _rise(0.3, 10, 200, added_mass=0.0)
    monkeypatch.undo()
    v = _rise(0.55, 10, 200, added_mass=0.0)
    assert np.all(np.isfinite(v))
    assert abs(v[-20:].mean() / v[-1] - 1) < 0.01
    # a bounded residual oscillation, |G| ~ 0.5/0.55 of the shape-function
    # noise: step-to-step change 0.18 % of the speed (measured), not growing
    osc = [np.max(np.abs(np.diff(v[k : k + 20]))) for k in (100, 180)]
    assert osc[1] < 5e-3 * v[-1] and osc[1] < 1.5 * osc[0]


def _spin_growth(ratio, virtual_inertia, steps=30):
    """Growth factor per step of a 1e-6 rad/s spin seed, 3D, D/dx 8."""
    spec, p = _params(
        ratio,
        8,
        geometry="3d",
        box=(4 * D, 4 * D, 8 * D),
        release_height=4 * D,
        virtual_inertia=virtual_inertia,
    )
    sim = make_simulation(spec.build(p))
    st = sim.state
    st = eqx.tree_at(lambda s: s.dem.particles.omega, st, st.dem.particles.omega.at[0, 1].set(1e-6))
    step = jax.jit(sim.step)
    om = []
    for _ in range(steps):
        st = step(st, sim.params)
        om.append(abs(float(st.particles.omega[0, 1])))
    return (om[-1] / om[steps // 2]) ** (1.0 / (steps - 1 - steps // 2))


@pytest.mark.slow
def test_rotational_limit_and_virtual_inertia(monkeypatch):
    """3D D/dx 8, C_R = 0: the lagged spin c_r ~ 0.73 gives |G| = c_r/ratio:
    measured growth 1.46 per step at ratio 0.5 (below the enforced 7/8), 0.93
    at 1.0 (above it, viscous decay); the virtual inertia C_R = 1 brings 0.5
    back to decay (measured 0.92 at 0.3, 0.92 at 0.15)."""
    _unlimited(monkeypatch)
    assert _spin_growth(0.5, 0.0) > 1.2
    assert _spin_growth(1.0, 0.0) < 0.98
    assert _spin_growth(0.5, 1.0) < 0.98


def _axisym_run(ratio, resolution, t_end, release_height, box, **kw):
    spec, p = _params(ratio, resolution, t_end=t_end, release_height=release_height, box=box, **kw)
    res = spec.run(spec.build(p), p, progress=False)
    s = res.series
    return np.asarray(s["t"]), np.asarray(s["velocity"])[:, -1], np.asarray(s["gap"])


@pytest.mark.slow
def test_light_sphere_rises_to_a_converged_steady_speed():
    """rho_p/rho_f = 0.5 (rises; Re ~ 4): steady over the last fifth of the
    run (mean of the last two tenths within 0.5 %), and the steady speed
    converges with D/dx 10, 15, 20 (successive changes shrink, the last
    below 2 %). Measured speeds in benchmarks/results are not needed: the
    assertion is the convergence itself."""
    v = {}
    for res in (10, 15, 20):
        t, vz, _ = _axisym_run(0.5, res, 0.5, 3 * D, (6 * D, 6 * D, 16 * D))
        assert np.all(np.isfinite(vz)) and np.all(vz[5:] > 0)  # it rises
        n = len(t)
        a, b = vz[int(0.8 * n) : int(0.9 * n)].mean(), vz[int(0.9 * n) :].mean()
        assert abs(b / a - 1) < 5e-3
        v[res] = b
    assert abs(v[20] - v[15]) < abs(v[15] - v[10])
    assert abs(v[20] / v[15] - 1) < 0.02


@pytest.mark.slow
def test_slightly_heavy_sphere_settles_onto_the_floor():
    """rho_p/rho_f = 1.2, mu = 0.15 Pa s (Re ~ 0.17, Stokes regime: the
    Oseen length nu/U = 11 a exceeds the tube radius 4.5 a, so the Stokes
    wall factor applies), in a closed cylinder with no-slip walls all round
    and eq. (6) lubrication. The terminal velocity (max downward speed,
    released 9 D above the floor, where the tube screens the floor) converges
    with D/dx 10, 15, 20 and the finest is within 5 % of Schiller-Naumann x
    Haberman-Sayre (K = 1.80; measured +6.1 % at D/dx 10). Released 2.5 D
    above the floor at D/dx 10, the sphere reaches the floor and rests there
    without rebounding: speed below 2 % of terminal at the end, gap closing
    monotonically, overlap below 5 % of R (measured: gap 0.0044 R, speed
    0.8 % of terminal after 2.5 s)."""
    box, mu = (4 * D, 4 * D, 12 * D), 0.15
    r_t = math.sqrt(box[0] * box[1] / math.pi)
    u_ref = confined_schiller_naumann_velocity(D, 1.2 * RHO_F, RHO_F, mu, tube_factor(D / 2 / r_t))
    v = {}
    for res in (10, 15, 20):
        _, vz, _ = _axisym_run(1.2, res, 0.4, 9 * D, box, lubrication=True, mu=mu)
        assert np.all(np.isfinite(vz))
        v[res] = -vz.min()
    assert abs(v[20] - v[15]) < abs(v[15] - v[10])
    assert abs(v[20] / u_ref - 1) < 0.05
    _, vz, gap = _axisym_run(1.2, 10, 2.5, 2.5 * D, box, lubrication=True, mu=mu)
    assert np.all(np.isfinite(vz)) and gap.min() > -0.05 * D / 2
    assert gap[-1] < 0.01 * D / 2
    assert np.all(np.diff(gap) <= 1e-12 * D)  # no rebound
    assert abs(vz[-1]) < 0.02 * v[10]

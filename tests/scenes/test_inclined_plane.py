"""The inclined-plane scene (Izard et al. 2013, sec. 4): film, dry bed, immersed bed."""

import math

import equinox as eqx
import numpy as np
import pytest

from ibmdem_jax.correlations import half_poiseuille
from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.coupling.rollout import run_simulation
from ibmdem_jax.dem.pairs import reallocate
from ibmdem_jax.scenes import registry
from ibmdem_jax.scenes.inclined_observables import make_observe
from ibmdem_jax.scenes.inclined_plane import record_dt

SPEC = registry.get("inclined-plane")
SMALL = dict(n_grains=12, resolution=5, length=4.0, width=3.0, height=5.0)


@pytest.mark.slow
def test_grain_free_film_matches_half_poiseuille():
    """No grains: the along-slope gravity drives a film of depth H = 10 D on a
    no-slip bed under a free-slip top to u = g sin(th) (H z - z^2/2) / nu.
    D/dx = 5 (50 cells over H); mu = 10 Pa s makes the slowest mode's decay
    time 4 H^2 / (pi^2 nu) = 0.10 s, and 10 of them leave e^-10 of the start.
    The MAC discretisation error is O((h/H)^2) = 4e-4 (tests/fluid/
    test_poiseuille.py: exactly (h/H)^2 at a no-slip wall), so 1 % is a bound
    with margin on both. The film is uniform along and across the slope, so a
    periodic column 1 D x 1 D wide holds it (measured error 1e-4)."""
    p = SPEC.resolve(
        grains=False, resolution=5, mu=10.0, t_end=1.0, record_every=50, length=1.0, width=1.0
    )
    res = SPEC.run(SPEC.build(p), p, progress=False)
    H = 10 * p["diameter"]
    u = np.asarray(res.series["fluid_velocity"][-1])
    z = (np.arange(u.shape[0]) + 0.5) * H / u.shape[0]
    g_along = 9.81 * math.sin(math.radians(22.0))
    exact = half_poiseuille(z, H, g_along, 10.0 / 1000.0)
    err = np.max(np.abs(u - exact)) / np.max(exact)
    assert err < 0.01, err
    flux = res.metrics["fluid_flux"] / res.metrics["grain_free_flux"]
    assert abs(flux - 1) < 0.01
    assert res.metrics["quasi_steady_time"] < 0.6


@pytest.mark.slow
def test_immersed_bed_runs_on_a_cell_list_and_reports_its_metrics(tmp_path):
    """A few grains on the fixed layer, coupled, a few records: finite, the
    cell list in use, every metric and series present, the figure written."""
    p = SPEC.resolve(t_end=0.004, record_every=5, **SMALL)
    res = SPEC.run(SPEC.build(p), p, progress=False)
    m = res.metrics
    for k in ("fluid_flux", "grain_flux", "bed_height", "max_overlap_ratio", "reallocations"):
        assert np.isfinite(m[k]), k
    assert m["max_overlap_ratio"] < 0.05
    for k in ("fluid_velocity", "grain_velocity", "solid_fraction", "fluid_flux", "grain_flux"):
        assert k in res.series
    path = tmp_path / "profiles.png"
    res.figures["profiles"](path)
    assert path.stat().st_size > 1000


@pytest.mark.slow
def test_overflowing_pair_list_is_grown_and_the_step_rerun():
    """A coupled run started with a pair list too small for its bed: the
    driver rejects each overflowing step, grows the list and re-runs the
    step, so the trajectory equals the one with an ample list (the same
    arithmetic; the list order may differ, so up to round-off)."""
    p = SPEC.resolve(t_end=0.002, record_every=2, **SMALL)
    scene = SPEC.build(p)
    sim = make_simulation(scene, dt=record_dt(scene, 2))
    obs = make_observe(sim, p)
    _, ref = run_simulation(sim, obs, progress=False, every=2)
    pl = sim.state.dem.pairs
    part = sim.state.dem.particles
    small, hist = reallocate(
        pl, part.pos, part.radius, sim.space, 4, pl.cell_capacity, sim.state.dem.pair_hist
    )
    start = eqx.tree_at(lambda s: (s.dem.pairs, s.dem.pair_hist), sim.state, (small, hist))
    events = []
    _, got = run_simulation(sim, obs, progress=False, every=2, state=start, events=events)
    assert events and all("overflow" in e[1] for e in events)
    for k in ("grain_flux", "fluid_flux", "bed_height"):
        np.testing.assert_allclose(got[k], ref[k], rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("kw", [dict(slope=60.0), dict(slope=5.0)])
def test_dry_bed_moves_on_a_steep_slope_and_not_on_a_gentle_one(kw):
    """Dry (DEM only) bed of a few grains after deposition: at 5 degrees it
    stays at rest, at 60 degrees (far above any friction angle of mu_c =
    0.25 spheres) it flows."""
    p = SPEC.resolve(fluid=False, t_end=0.05, dry_dt=1e-3, record_every=1, **SMALL, **kw)
    res = SPEC.run(SPEC.build(p), p, progress=False)
    v = res.metrics["final_mean_grain_speed"] / math.sqrt(9.81 * p["diameter"])
    if kw["slope"] > 30:
        assert v > 0.05
    else:
        assert v < 1e-3


@pytest.mark.stress
def test_immersed_bed_findings_of_the_paper_on_a_smaller_bed():
    """The paper's three findings (sec. 4), on a smaller bed: 60 grains on a
    6 D x 3 D fixed layer, 6 D deep, D/dx = 5, 0.4 s (the film's viscous time
    4 H^2/(pi^2 nu) over the bed is 0.04 s): the grains move; in the bed the
    fluid and grain mean velocities agree within the scatter of the grain
    velocity over the averaging window (its standard deviation over the
    records); the fluid flux is below the grain-free film's."""
    p = SPEC.resolve(
        n_grains=60, resolution=5, length=6.0, width=3.0, height=6.0, t_end=0.4, record_every=20
    )
    m = SPEC.run(SPEC.build(p), p, progress=False).metrics
    assert m["grain_flux"] > 0 and m["mean_grain_speed"] > 1e-2 * math.sqrt(9.81 * 5e-3)
    assert abs(m["bed_velocity_difference"]) < m["bed_grain_velocity_scatter"]
    assert m["fluid_flux"] < m["grain_free_flux"]
    assert m["max_overlap_ratio"] < 0.05

"""Runs made to diverge stop at the first bad step and name it.

Each set-up is unstable on purpose: an injected NaN, a DEM pair approaching
so fast (50 m/s, 1.25 R per substep of t_c / 4) that one substep overshoots
from a gap into an overlap past R/2, a contact
so soft that the overlap passes R/2, a coupled settling run at eight times
its CFL step. Each test asserts the named step, time, quantity and place,
recomputes the offending value from the rejected state, and checks that the
kept state is finite and equals the state after the previous step of an
unguarded run (the same jitted step applied ``step - 1`` times: equal to
rounding, 1e-12 relative, the driver's scan and a Python loop of the same
jitted step may fuse differently).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.core.bounds import Bounds
from ibmdem_jax.core.driver import make_chunk, rollout
from ibmdem_jax.core.results import RESULTS, SimulationError
from ibmdem_jax.coupling.assemble import make_simulation, natural_dt
from ibmdem_jax.coupling.rollout import run_simulation, simulation_bounds
from ibmdem_jax.scenes import registry

RTOL = 1e-12


def _unguarded(f, state, n, *args):
    """``n`` applications of the jitted step ``f(state, *args)`` (no guard)."""
    for _ in range(n):
        state = f(state, *args)
    return state


def _assert_same(a, b):
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
        x, y = np.asarray(x), np.asarray(y)
        if np.issubdtype(x.dtype, np.inexact):
            assert np.all(np.isfinite(x))
            np.testing.assert_allclose(x, y, rtol=RTOL, atol=0)
        else:
            np.testing.assert_array_equal(x, y)


def test_injected_nan_names_path_index_step_and_time():
    """A NaN put into ``vel[2]`` at t = 0.5 s: step 6 (dt = 0.1 s, t = 0.6 s)."""
    dt = 0.1

    def step(s):
        t = s["t"] + dt
        vel = s["vel"] + 1.0
        vel = vel.at[2].set(jnp.where(t > 0.55, jnp.nan, vel[2]))
        return {"t": t, "vel": vel}

    s0 = {"t": jnp.float64(0.0), "vel": jnp.zeros(4)}
    with pytest.raises(SimulationError, match="step 6 .t = 0.6 s.") as err:
        rollout(step, s0, 20, chunk=4, progress=False)
    e = err.value
    assert (e.step, e.quantity, e.index, e.code) == (6, "['vel']", (2,), "nonfinite")
    assert e.time == pytest.approx(0.6, rel=1e-12)
    _assert_same(e.last_good_state, _unguarded(jax.jit(step), s0, 5))


def _collision(**over):
    spec = registry.get("collision")
    scene = spec.build(spec.resolve(over))
    return scene, make_simulation(scene)


def _stopped(sim, scene, **kw):
    with pytest.raises(SimulationError) as err:
        run_simulation(sim, None, progress=False, walls=scene.walls, **kw)
    return err.value


def test_substep_overshoots_from_a_gap_into_a_pair_overlap_past_half_R():
    """v_in = 50 m/s, substep t_c / 4 = 25 us: 1.25 R per substep (below the
    speed bound 2 R per substep); the first contact step lands past R/2."""
    scene, sim = _collision(target="particle", substeps=4, v_in=50.0)
    e = _stopped(sim, scene)
    assert (e.code, e.quantity, e.index) == ("overlap_bound", "pair overlap", (0, 1))
    good = e.last_good_state
    f = jax.jit(sim.step)
    _assert_same(good, _unguarded(f, sim.state, e.step - 1, sim.params))
    bad = f(good, sim.params)
    r = float(bad.particles.radius[0])
    delta = 2 * r - float(jnp.linalg.norm(bad.particles.pos[0] - bad.particles.pos[1]))
    assert delta / r > 0.5 and e.value == pytest.approx(delta / r, rel=1e-9)
    prev = 2 * r - float(jnp.linalg.norm(good.particles.pos[0] - good.particles.pos[1]))
    assert prev / r <= 0.5
    assert e.time == pytest.approx(e.step * sim.dt, rel=1e-9)


def test_soft_wall_contact_stops_on_the_wall_overlap():
    """t_c = 3 ms at 1 m/s on R = 1 mm: the overlap v t_c / pi ~ R passes R/2."""
    scene, sim = _collision(t_c=3e-3)
    e = _stopped(sim, scene)
    assert (e.code, e.quantity, e.index) == ("overlap_bound", "wall overlap", (0, 0))
    assert f"at step {e.step} (t = " in str(e) and "particle 0 / wall 0" in str(e)
    f = jax.jit(sim.step)
    _assert_same(e.last_good_state, _unguarded(f, sim.state, e.step - 1, sim.params))
    z = float(f(e.last_good_state, sim.params).particles.pos[0, 2])
    assert (1e-3 - z) / 1e-3 == pytest.approx(e.value, rel=1e-9) and e.value > 0.5


def test_coupled_run_far_above_its_cfl_step_stops_on_a_speed():
    """A settling sphere at 8x its CFL step (2D, 20 x 40 cells): the sphere
    or the flow passes 2 h / dt a few steps after release."""
    spec = registry.get("settling")
    p = spec.resolve(
        {
            "box": (8e-3, 16e-3),
            "resolution": 5,
            "t_end": 0.1,
            "lubrication": False,
            "mu_c": 0.0,
            "t_c": 2e-3,
            "steps_per_tc": 4,
            "rho_p": 8000.0,
        }
    )
    scene = spec.build(p)
    sim = make_simulation(scene, dt=8 * natural_dt(scene))
    e = _stopped(sim, scene)
    assert e.code == "velocity_bound" and e.step > 1
    lim = 2 * min(sim.grid.spacing) / sim.dt
    assert e.limit == pytest.approx(lim, rel=1e-12) and e.value > lim
    good = e.last_good_state
    f = jax.jit(sim.step)
    _assert_same(good, _unguarded(f, sim.state, e.step - 1, sim.params))
    bad = f(good, sim.params)
    if e.quantity == "particle velocity":
        (i,) = e.index
        v = float(jnp.linalg.norm(bad.particles.vel[i]))
    else:
        a = "xyz".index(e.quantity[-1])
        assert e.quantity == f"fluid velocity u_{'xyz'[a]}" and len(e.index) == 2
        v = abs(float(bad.fluid.u[a][e.index]))
    assert v == pytest.approx(e.value, rel=1e-9)
    assert e.time == pytest.approx(float(bad.fluid.t), rel=1e-12)


def _stack(trees):
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *trees)


def test_batched_bad_member_freezes_and_the_others_match_their_single_runs():
    """Three collisions at t_c = 1 ms, v_in = 0.5, 3, 1 m/s: the 3 m/s member's
    overlap ~ v t_c / pi passes R/2; the others run to the end. Single runs:
    the same jitted step per member, unguarded (a guarded run that never
    fails accepts exactly these states)."""
    runs = [_collision(t_c=1e-3, v_in=v) for v in (0.5, 3.0, 1.0)]
    sims = [s for _, s in runs]
    scene, sim = runs[0]

    def observe(s):
        return {"z": s.particles.pos[..., 0, 2]}

    failures = []
    state, series = run_simulation(
        sim,
        jax.vmap(observe),
        progress=False,
        params=_stack([s.params for s in sims]),
        state=_stack([s.state for s in sims]),
        batched=True,
        walls=scene.walls,
        failures=failures,
    )
    assert [f.member for f in failures] == [1]
    bad = failures[0]
    assert bad.code == "overlap_bound" and (bad.quantity, bad.index) == ("wall overlap", (0, 0))
    assert f"at step {bad.step} (t = " in str(bad) and "in member 1" in str(bad)
    f = jax.jit(sim.step)
    bounds = simulation_bounds(sim, scene.walls)
    good = _unguarded(f, sims[1].state, bad.step - 1, sims[1].params)
    rejected = f(good, sims[1].params)
    assert bool(bounds(good) == RESULTS.successful)
    assert bounds.locate(rejected).value == pytest.approx(bad.value, rel=1e-12)
    assert bad.time == pytest.approx(float(rejected.time), rel=1e-12)
    _assert_same(bad.last_good_state, good)
    _assert_same(jax.tree_util.tree_map(lambda x: x[1], state), good)  # frozen there
    np.testing.assert_allclose(series["z"][bad.step - 1 :, 1], float(good.particles.pos[0, 2]))
    for m in (0, 2):
        s, zs = sims[m].state, []
        for _ in range(sim.n_steps):
            s = f(s, sims[m].params)
            zs.append(float(s.particles.pos[0, 2]))
        np.testing.assert_allclose(series["z"][:, m], zs, rtol=RTOL, atol=0)
        _assert_same(jax.tree_util.tree_map(lambda x, m=m: x[m], state), s)


@pytest.mark.parametrize("batched", [False, True])
def test_guarded_chunk_compiles_once_whatever_the_step_count(batched):
    """The bounded chunk is one program for 1, 3 or all 8 active steps."""
    _, sim = _collision()
    bounds = simulation_bounds(sim)
    assert isinstance(bounds, Bounds)
    state = sim.state
    step = lambda s: sim.step(s, sim.params)  # noqa: E731
    status = bounds
    if batched:
        state = _stack([sim.state, sim.state])
        step, status = jax.vmap(step), jax.vmap(bounds)
    run = make_chunk(step, None, 8, True, status, batched)
    for n in (1, 3, 8):
        if batched:
            out = run(state, jnp.int32(n), jnp.zeros(2, jnp.int32))
            assert np.all(np.asarray(out[1]) == n)
        else:
            out = run(state, jnp.int32(n))
            assert int(out[1]) == n and bool(out[2] == RESULTS.successful)
    assert run._cache_size() == 1


def test_a_batch_names_the_failed_member_by_its_varied_parameters():
    """simulate_batch adds the member's parameter set to its error, and to the
    message the values of the keys in which the members differ."""
    from ibmdem_jax.scenes.batch import _name_member

    sets = [{"mu": 0.1, "rho_p": 4000.0}, {"mu": 0.01, "rho_p": 4000.0}]
    err = SimulationError(
        "pair overlap at pair (0, 1) = 0.7 R above its bound 0.5 R at step 9 (t = 0.009 s) "
        "in member 1; the last good state (after step 8) is kept",
        step=9,
        quantity="pair overlap",
        index=(0, 1),
        last_good_state=None,
        member=1,
    )
    _name_member(err, sets)
    assert err.params == sets[1]
    assert "in member 1 (mu=0.01); the last good state" in str(err)

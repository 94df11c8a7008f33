"""Neighbour (cell) list vs all pairs; overflow detection, reallocation and replay."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.dem import DEMParams, Effects, make_dem_step, make_particles, rollout_dem
from ibmdem_jax.dem.pairs import (
    PairList,
    all_pairs_list,
    build_cell_list,
    carry_history,
    neighbor_list_spec,
)
from ibmdem_jax.dem.space import make_space
from ibmdem_jax.dem.walls import make_walls

F64 = jnp.float64
N = 500


def _packing():
    """500 polydisperse spheres on a jittered 8^3 lattice (spacing 2, R in [0.85, 1.05])."""
    rng = np.random.default_rng(42)
    g = np.arange(8) * 2.0 + 1.0
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)[:N]
    pos = pos + rng.uniform(-0.05, 0.05, pos.shape)
    radius = rng.uniform(0.85, 1.05, N)
    vel = rng.normal(scale=0.05, size=(N, 3))
    omega = rng.normal(scale=0.05, size=(N, 3))
    space = make_space([16.0] * 3, (True,) * 3, dtype=F64)
    p = make_particles(pos, radius, 1.0, vel=vel, omega=omega, dtype=F64)
    return p, space


EFF = Effects(wall_contacts=False, lubrication=True)  # full model: normal, friction, rotation, lub
# mu sets the lubrication stiffness 6 pi mu R*^2 dt/(m_eff eta) ~ 0.6 here. With a
# much stiffer film (e.g. mu = 0.05, stiffness 30) the dynamics amplify round-off
# by ~30x per step for pairs at gap ~eta (the physical sensitivity dv/dh =
# 6 pi mu R^2/(m (h + eta))), so two runs whose sums differ in the last bit
# part by ~1e-5 after 200 steps; comparing trajectories then tests round-off.
PARAMS = DEMParams(e_max=0.8, t_c=1.0, mu_c=0.4, mu=1e-3, dtype=F64)
DT = 0.05  # t_c / 20


def _run(strategy, n_steps=200, **kw):
    p, space = _packing()
    init_fn, step_fn = make_dem_step(EFF, space)
    lub_cut = 0.5 * 1.05 / 2  # cut-off ratio x largest reduced radius
    pl = neighbor_list_spec(p.pos, p.radius, space, strategy=strategy, lub_cut=lub_cut, **kw)
    st = init_fn(p, PARAMS, pl)

    def obs(s):
        return s.force, s.torque, s.particles.pos, s.pairs.ref_pos[0, 0]

    return st, step_fn, space, obs, n_steps


@pytest.fixture(scope="module")
def trajectories():
    out = {}
    for strategy in ("all", "cell"):
        st, step_fn, space, obs, n = _run(strategy)
        out[strategy] = rollout_dem(step_fn, st, PARAMS, n, DT, space=space, observe=obs, chunk=n)
    return out


@pytest.mark.slow
def test_trajectories_agree(trajectories):
    (_, (_, _, xa, _)), (sc, (_, _, xc, ref)) = trajectories["all"], trajectories["cell"]
    # separately integrated: round-off differences (summation order) grow slowly
    assert np.max(np.abs(xc - xa)) < 1e-8  # [m], radii ~ 1; measured ~4e-11
    assert len(np.unique(ref)) > 3  # the list was rebuilt (histories carried across)
    # friction contacts still open after 8 rebuilds (the unconfined packing dilates)
    assert np.count_nonzero(np.linalg.norm(sc.pair_hist, axis=0)) > 5


@pytest.mark.slow
def test_forces_agree_every_step():
    """At every step of the cell-list run, step the same state with all pairs too."""
    st, step_fn, space, _, n = _run("cell")
    all_idx = all_pairs_list(st.particles.pos).idx

    def to_all(s):
        al = PairList(all_idx, s.particles.pos, s.pairs.overflow, s.pairs.needed, "all")
        return eqx.tree_at(
            lambda q: (q.pairs, q.pair_hist),
            s,
            (al, carry_history(s.pairs.idx, all_idx, s.pair_hist)),
        )

    def body(s, _):
        nxt = step_fn(s, PARAMS, None, None, DT)
        alt = step_fn(to_all(s), PARAMS, None, None, DT)
        df = jnp.max(jnp.abs(nxt.force - alt.force)) / jnp.max(jnp.abs(nxt.force))
        dt_ = jnp.max(jnp.abs(nxt.torque - alt.torque)) / jnp.max(jnp.abs(nxt.torque))
        return nxt, (df, dt_)

    _, (df, dtq) = jax.jit(lambda s: jax.lax.scan(body, s, None, length=n))(st)
    # identical configuration and histories: only summation order differs
    assert np.max(np.asarray(df)) < 1e-12
    assert np.max(np.asarray(dtq)) < 1e-12


@pytest.mark.slow
def test_overflow_reallocates_and_replays(trajectories):
    st0, *_ = _run("cell")
    need = int(st0.pairs.needed[0])  # rows needed at t = 0: no slack for later builds
    st, step_fn, space, obs, n = _run("cell", capacity=need)
    calls = []
    final, (f, _, x, _) = rollout_dem(
        step_fn,
        st,
        PARAMS,
        n,
        DT,
        space=space,
        observe=obs,
        chunk=50,
        on_realloc=lambda old, new: calls.append((old, new)),
    )
    assert calls and calls[0][0][0] == need  # overflow detected and reallocated
    assert not bool(final.pairs.overflow)
    _, (f_ref, _, x_ref, _) = trajectories["cell"]
    assert np.max(np.abs(x - x_ref)) < 1e-12  # replay gives the same trajectory
    assert np.max(np.abs(f - f_ref)) / np.max(np.abs(f_ref)) < 1e-12


def test_cell_overflow_detected():
    p, space = _packing()
    good = neighbor_list_spec(p.pos, p.radius, space, strategy="cell")
    g = good
    tight = PairList(g.idx, g.ref_pos, g.overflow, g.needed, "cell", g.grid, 1, g.pad, g.skin)
    rebuilt = jax.jit(lambda pl: build_cell_list(p.pos, p.radius, space, pl))(tight)
    assert bool(rebuilt.overflow) and int(rebuilt.needed[1]) > 1  # flagged, never dropped silently
    assert not bool(build_cell_list(p.pos, p.radius, space, good).overflow)


def test_overflow_at_init_rejected():
    p, space = _packing()
    pl = neighbor_list_spec(p.pos, p.radius, space, strategy="cell", capacity=2)
    init_fn, _ = make_dem_step(EFF, space)
    with pytest.raises(ValueError, match="overflow"):
        init_fn(p, PARAMS, pl)


def test_small_periodic_box_rejected():
    p, _ = _packing()
    small = make_space([4.0] * 3, (True,) * 3, dtype=F64)
    with pytest.raises(ValueError, match="space.box"):
        neighbor_list_spec(p.pos[:8], p.radius[:8], small, strategy="cell")


# Thin periodic box: 3 x 2.6 x 10 diameters (D ~ 2), periodic in x and y, walls in z.
# Cells are >= 2 R_max + skin + lub_cut = 2.68 wide: 2 cells on x, 1 on y, 7 on z,
# so the cell list scans the full stencil of distinct cells with the j > i filter.
THIN_BOX = (6.0, 5.2, 20.0)
THIN_EFF = Effects(lubrication=True)
LUB_CUT = 0.5 * 1.05 / 2  # cut-off ratio x largest reduced radius


def _thin_packing():
    """54 polydisperse spheres (R in [0.85, 1.05]) on a jittered 3 x 2 x 9 lattice,
    drifting at (0.4, 0.25, 0) with thermal scatter 0.2 so that they cross the
    periodic faces; every fifth starts one box length below x = 0 (unwrapped)."""
    rng = np.random.default_rng(7)
    gx, gy, gz = np.array([1.0, 3.0, 5.0]), np.array([1.3, 3.9]), 1.5 + 2.0 * np.arange(9)
    pos = np.stack(np.meshgrid(gx, gy, gz, indexing="ij"), -1).reshape(-1, 3)
    n = len(pos)
    pos = pos + rng.uniform(-0.05, 0.05, pos.shape)
    pos[::5, 0] -= THIN_BOX[0]
    radius = rng.uniform(0.85, 1.05, n)
    vel = np.array([0.4, 0.25, 0.0]) + rng.normal(scale=0.2, size=(n, 3))
    omega = rng.normal(scale=0.05, size=(n, 3))
    space = make_space(THIN_BOX, (True, True, False), dtype=F64)
    walls = make_walls([[0, 0, 0], [0, 0, THIN_BOX[2]]], [[0, 0, 1], [0, 0, -1]], dtype=F64)
    p = make_particles(pos, radius, 1.0, vel=vel, omega=omega, dtype=F64)
    gravity = jnp.zeros((n, 3), F64).at[:, 2].set(-0.02) * p.mass[:, None]  # settles the column
    return p, space, walls, gravity


def _thin_run(strategy, **kw):
    p, space, walls, gravity = _thin_packing()
    init_fn, step_fn = make_dem_step(THIN_EFF, space, walls)
    pl = neighbor_list_spec(p.pos, p.radius, space, strategy=strategy, lub_cut=LUB_CUT, **kw)
    return init_fn(p, PARAMS, pl), step_fn, space, gravity


def _brute_pairs(pos, radius, space, pad):
    """Set of pairs i < j with minimum-image distance < R_i + R_j + pad (NumPy)."""
    box, per = np.asarray(space.box), np.array(space.periodic)
    dr = pos[:, None] - pos[None]
    dr = dr - np.where(per, box * np.round(dr / box), 0.0)
    near = np.linalg.norm(dr, axis=-1) < radius[:, None] + radius[None] + pad
    i, j = np.nonzero(np.triu(near, 1))
    return set(zip(i.tolist(), j.tolist()))


def test_thin_periodic_cell_list_finds_each_pair_once():
    """1 and 2 cells on periodic axes: the list is exactly the brute-force pair set, each
    pair once with owner < partner, columns grouped by ascending owner."""
    p, space, _, _ = _thin_packing()
    pl = neighbor_list_spec(p.pos, p.radius, space, lub_cut=LUB_CUT, margin=3.0)
    assert pl.grid == (2, 1, 7)
    rng = np.random.default_rng(3)
    build = jax.jit(lambda x, q: build_cell_list(x, p.radius, space, q))
    radius = np.asarray(p.radius)
    for _ in range(5):  # random positions over three box lengths per periodic axis
        x = rng.uniform(-1.0, 2.0, (p.n, 3)) * np.asarray(THIN_BOX)
        x[:, 2] = rng.uniform(0.0, THIN_BOX[2], p.n)
        new = build(jnp.asarray(x), pl)
        assert not bool(new.overflow)
        i, j = (np.asarray(a) for a in new.idx)
        real = j < p.n
        got = list(zip(i[real].tolist(), j[real].tolist()))
        assert len(got) == len(set(got)) and set(got) == _brute_pairs(x, radius, space, pl.pad)
        assert np.all(i[real] < j[real]) and np.all(np.diff(i[real]) >= 0)
        assert np.all(~real[np.argmax(~real) :])  # used slots first


@pytest.fixture(scope="module")
def thin_trajectories():
    out = {}
    for strategy in ("all", "cell"):
        st, step_fn, space, gravity = _thin_run(strategy)
        out[strategy] = rollout_dem(
            step_fn, st, PARAMS, 200, DT, space=space, external_force=gravity, observe=_obs
        )
    return out


def _obs(s):
    return s.force, s.torque, s.particles.pos, s.pairs.ref_pos[0, 0]


@pytest.mark.slow
def test_thin_periodic_trajectories_agree(thin_trajectories):
    (_, (_, _, xa, _)), (_, (_, _, xc, ref)) = thin_trajectories["all"], thin_trajectories["cell"]
    # separately integrated: only summation order differs; measured ~5e-14 [m], radii ~ 1
    assert np.max(np.abs(xc - xa)) < 1e-12
    assert len(np.unique(ref)) > 3  # the list was rebuilt (histories carried across)
    box = np.asarray(THIN_BOX)
    crossed = (xc[..., :2] < 0.0) | (xc[..., :2] >= box[:2])
    assert np.any(crossed[0, :, 0]) and np.any(crossed[-1, :, 0]) and np.any(crossed[-1, :, 1])


@pytest.mark.slow
def test_thin_periodic_forces_agree_every_step():
    """At every step of the thin-box cell-list run, step the same state with all pairs too."""
    st, step_fn, _, gravity = _thin_run("cell")
    all_idx = all_pairs_list(st.particles.pos).idx

    def to_all(s):
        al = PairList(all_idx, s.particles.pos, s.pairs.overflow, s.pairs.needed, "all")
        return eqx.tree_at(
            lambda q: (q.pairs, q.pair_hist),
            s,
            (al, carry_history(s.pairs.idx, all_idx, s.pair_hist)),
        )

    def body(s, _):
        nxt = step_fn(s, PARAMS, gravity, None, DT)
        alt = step_fn(to_all(s), PARAMS, gravity, None, DT)
        df = jnp.max(jnp.abs(nxt.force - alt.force)) / jnp.max(jnp.abs(nxt.force))
        dt_ = jnp.max(jnp.abs(nxt.torque - alt.torque)) / jnp.max(jnp.abs(nxt.torque))
        return nxt, (df, dt_)

    _, (df, dtq) = jax.jit(lambda s: jax.lax.scan(body, s, None, length=200))(st)
    # identical configuration and histories: only summation order differs
    assert np.max(np.asarray(df)) < 1e-12
    assert np.max(np.asarray(dtq)) < 1e-12


@pytest.mark.slow
def test_thin_periodic_overflow_reallocates_and_replays(thin_trajectories):
    st0, *_ = _thin_run("cell")
    need = int(st0.pairs.needed[0])  # pairs at t = 0; the settling column gains more
    st, step_fn, space, gravity = _thin_run("cell", capacity=need)
    calls = []
    final, (f, _, x, _) = rollout_dem(
        step_fn,
        st,
        PARAMS,
        200,
        DT,
        space=space,
        external_force=gravity,
        observe=_obs,
        chunk=50,
        on_realloc=lambda old, new: calls.append((old, new)),
    )
    assert calls and calls[0][0][0] == need  # overflow detected and reallocated
    assert not bool(final.pairs.overflow)
    _, (f_ref, _, x_ref, _) = thin_trajectories["cell"]
    assert np.max(np.abs(x - x_ref)) < 1e-12  # replay gives the same trajectory
    assert np.max(np.abs(f - f_ref)) / np.max(np.abs(f_ref)) < 1e-12


def test_thin_periodic_cell_overflow_detected():
    p, space, _, _ = _thin_packing()
    g = neighbor_list_spec(p.pos, p.radius, space, lub_cut=LUB_CUT)
    tight = PairList(g.idx, g.ref_pos, g.overflow, g.needed, "cell", g.grid, 1, g.pad, g.skin)
    rebuilt = jax.jit(lambda pl: build_cell_list(p.pos, p.radius, space, pl))(tight)
    assert bool(rebuilt.overflow) and int(rebuilt.needed[1]) > 1  # flagged, never dropped
    assert not bool(build_cell_list(p.pos, p.radius, space, g).overflow)


@pytest.mark.parametrize("strategy", ["all", "cell"])
def test_periodic_box_below_twice_the_reach_rejected(strategy):
    """L_y = 5.2 >= 2 (2 R_max + lub_cut) = 4.725 is accepted; lub_cut = 0.6 gives 5.4: refused."""
    p, space, _, _ = _thin_packing()
    neighbor_list_spec(p.pos, p.radius, space, strategy=strategy, lub_cut=LUB_CUT)
    with pytest.raises(ValueError, match=r"space.box\[1\] = 5.2"):
        neighbor_list_spec(p.pos, p.radius, space, strategy=strategy, lub_cut=0.6)

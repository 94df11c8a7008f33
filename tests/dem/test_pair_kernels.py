"""Pair-term kernels: materialised accumulation and the shared step geometry.

Both are rearrangements of the same arithmetic. A materialised component is
c + 0 = c, so it is asked to be bitwise equal. The shared geometry is the same
expressions evaluated once instead of twice, but XLA fuses the two programs
differently (contracted multiply-adds, evaluation order), so the forces are
asked to agree to 1e-12 of their largest value (float64 round-off ~1e-16 per
operation, times the ~100 operations and 8 Newton iterations of a pair).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ibmdem_jax.dem import DEMParams, Effects, make_dem_step, make_particles
from ibmdem_jax.dem.contact import normal_coeffs
from ibmdem_jax.dem.pair_terms import _accumulate, make_pair_terms, pair_geometry, pair_load
from ibmdem_jax.dem.pairs import neighbor_list_spec
from ibmdem_jax.dem.space import make_space
from ibmdem_jax.dem.terms import StepContext

F64 = jnp.float64
PARAMS = DEMParams(e_max=0.8, t_c=1.0, mu_c=0.4, mu=1e-3, dtype=F64)
EFF = Effects(wall_contacts=False, lubrication=True)
DT = 0.05


def _state():
    """216 polydisperse spheres on a jittered 6^3 lattice (spacing 2, R in [0.9, 1.05]),
    periodic box of 12: many contacts and lubricated gaps."""
    rng = np.random.default_rng(3)
    g = np.arange(6) * 2.0 + 1.0
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos = pos + rng.uniform(-0.1, 0.1, pos.shape)
    radius = rng.uniform(0.9, 1.05, len(pos))
    vel = rng.normal(scale=0.1, size=pos.shape)
    omega = rng.normal(scale=0.1, size=pos.shape)
    space = make_space([12.0] * 3, (True,) * 3, dtype=F64)
    p = make_particles(pos, radius, 1.0, vel=vel, omega=omega, dtype=F64)
    pl = neighbor_list_spec(p.pos, p.radius, space, lub_cut=0.3)
    init_fn, step_fn = make_dem_step(EFF, space)
    return init_fn(p, PARAMS, pl), step_fn, space


def test_materialised_accumulation_is_exact():
    st, _, _ = _state()
    idx = st.pairs.idx
    rng = np.random.default_rng(0)
    comps = tuple(jnp.asarray(rng.normal(size=idx.shape[1])) for _ in range(6))
    neg = tuple(-c for c in comps)
    plain = _accumulate(comps, neg, idx, st.particles.n)
    mat = jax.jit(lambda a, b: _accumulate(a, b, idx, st.particles.n, True))(comps, neg)
    np.testing.assert_array_equal(np.asarray(mat), np.asarray(plain))
    assert np.count_nonzero(np.asarray(plain)) > 0  # not a vacuous comparison


def test_shared_geometry_gives_the_same_dissipation():
    """The dissipation term with the step's shared geometry equals its own computation."""
    st, _, space = _state()
    diss, _ = make_pair_terms(space, EFF)
    kh, gh = normal_coeffs(PARAMS.e_max, PARAMS.t_c)
    p = st.particles
    load = pair_load(st, PARAMS, space)
    ctx = StepContext(jnp.asarray(DT, F64), jnp.zeros_like(p.vel), jnp.zeros_like(p.omega), kh, gh)
    ctx = eqx.tree_at(lambda c: c.lub_load, ctx, load, is_leaf=lambda x: x is None)
    own = jax.jit(lambda s, c: diss(s, PARAMS, c))(st, ctx)
    geom = pair_geometry(st, space)
    shared_ctx = eqx.tree_at(lambda c: c.pair_geom, ctx, geom, is_leaf=lambda x: x is None)
    shared = jax.jit(lambda s, c: diss(s, PARAMS, c))(st, shared_ctx)
    for a, b in ((shared.force, own.force), (shared.aux, own.aux)):
        a, b = np.asarray(a), np.asarray(b)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.max(np.abs(b)))
    reuse = np.asarray(pair_load(st, PARAMS, space, geom))
    np.testing.assert_allclose(reuse, load, rtol=0, atol=1e-12 * np.max(np.abs(load)))
    assert np.max(np.abs(np.asarray(own.force))) > 0  # lubrication and dashpots act


def test_step_conserves_momentum():
    """Every pair force acts on both ends with opposite signs: total momentum is
    conserved to round-off (float64, 216 grains of mass ~4: |sum m v| ~ 1e-13)."""
    st, step_fn, _ = _state()
    p0 = np.asarray(jnp.sum(st.particles.mass[:, None] * st.particles.vel, 0))

    def roll(s):
        return jax.lax.scan(lambda q, _: (step_fn(q, PARAMS, None, None, DT), None), s, None, 20)[0]

    out = jax.jit(roll)(st)
    p1 = np.asarray(jnp.sum(out.particles.mass[:, None] * out.particles.vel, 0))
    assert np.max(np.abs(p1 - p0)) < 1e-12
    assert np.max(np.abs(np.asarray(out.force))) > 0

"""The window forcing (whole W^d blocks of a padded field, or flat node
indices, built once per step) equals the per-node formula it replaces.

``reference_forcing`` below is the per-node form: every window node indexed
on its own (``volume.local_fraction``: wrapped on periodic axes, clipped and
masked at walls), read with ``gather_window`` and added with
``scatter_windows``. Both compute the same sums in a different order, so
they agree to rounding: rtol 1e-12 (float64) on the forced field and the
integrals, relative to their largest entry.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.ibm import direct_forcing, local_fraction, rigid_velocity, window_size
from ibmdem_jax.ibm.forcing import _torque_of, particle_windows, penalised_weight, penalty_kappa
from ibmdem_jax.ibm.volume import (
    fold_padded,
    gather_window,
    node_volumes,
    pad_field,
    scatter_windows,
)

PER = ("periodic", "periodic")
WALLS = ("no-slip", "no-slip")


def reference_forcing(grid, u_star, dt, pos, vel, omega, radius, W, u_pred, kappa, limit):
    d = grid.ndim
    axi = grid.axisymmetric
    act = jnp.ones_like(radius)
    out, i_f, i_t = [], [], 0.0
    for a in range(d):
        ua = u_pred[a]

        def weight(c, r, k, a=a):
            idx, _, alpha = local_fraction(grid, a, c, r, W)
            return idx, alpha if kappa is None else penalised_weight(alpha, k)

        kap = jnp.zeros_like(radius) if kappa is None else kappa
        if limit:
            idx, beta = jax.vmap(weight)(pos, radius, kap)
            total = scatter_windows(jnp.zeros(grid.shape, beta.dtype), idx, beta)
            cover = jax.vmap(gather_window, in_axes=(None, 0))(total, idx)
            scale = 1.0 / jnp.maximum(cover, 1.0)
        else:
            scale = jnp.ones((pos.shape[0],) + (W,) * d)

        def one(c, v, w, r, k, sc, a=a, ua=ua):
            idx, rel, alpha = local_fraction(grid, a, c, r, W)
            up = rigid_velocity(a, rel, v, jnp.zeros_like(w) if axi else w)
            beta = (alpha if kappa is None else penalised_weight(alpha, k)) * sc
            du = beta * (up - gather_window(ua, idx))
            dvol = du * node_volumes(grid, rel, c, r)
            fx = []
            for b in range(d):
                shape = [1] * d
                shape[b] = W
                fx.append(jnp.sum(dvol * rel[b].reshape(shape)) / dt)
            return idx, du, jnp.sum(dvol) / dt, _torque_of(a, rel, fx)

        idx, du, fsum, tq = jax.vmap(one)(pos, vel, omega, radius, kap, scale)
        out.append(scatter_windows(u_star[a], idx, du))
        i_f.append(fsum * act * (0.0 if axi and a == 0 else 1.0))
        i_t = i_t + tq * act[:, None] * (0.0 if axi else 1.0)
    return tuple(out), jnp.stack(i_f, axis=-1), i_t


def _close(new, old):
    for x, y in zip(jax.tree_util.tree_leaves(new), jax.tree_util.tree_leaves(old)):
        x, y = np.asarray(x), np.asarray(y)
        scale = max(np.max(np.abs(y)), 1e-300)
        np.testing.assert_allclose(x / scale, y / scale, rtol=0, atol=1e-12)


def _case(kind):
    rng = np.random.default_rng(3)
    if kind == "3d":  # periodic x, y; walls in z (the inclined plane's box); W > n_y
        g = StaggeredGrid(
            (20, 8, 16),
            (2.0, 0.8, 1.6),
            (("periodic",) * 2, ("periodic",) * 2, ("no-slip", "free-slip")),
        )
        pos = np.array([[0.05, 0.4, 0.3], [0.3, 0.75, 0.32], [1.97, 0.02, 1.45], [1.0, 0.4, 0.8]])
        r = np.array([0.25, 0.22, 0.2, 0.3])
    elif kind == "2d":
        g = StaggeredGrid((24, 20), (2.4, 2.0), (PER, WALLS))
        pos = np.array([[0.1, 0.35], [0.55, 0.4], [2.3, 1.7]])
        r = np.array([0.3, 0.25, 0.3])
    else:  # axisymmetric: one sphere on the axis
        g = StaggeredGrid(
            (12, 30), (1.2, 3.0), (("axis", "no-slip"), ("no-slip", "no-slip")), "axisymmetric"
        )
        pos = np.array([[0.0, 0.62]])
        r = np.array([0.4])
    d = g.ndim
    n = len(r)
    vel = rng.normal(size=(n, d))
    omega = rng.normal(size=(n, 3)) if kind != "axi" else np.zeros((n, 3))
    u = tuple(jnp.asarray(rng.normal(size=g.shape)) for _ in range(d))
    up = tuple(jnp.asarray(rng.normal(size=g.shape)) for _ in range(d))
    return g, jnp.asarray(pos), jnp.asarray(vel), jnp.asarray(omega), jnp.asarray(r), u, up


@pytest.mark.parametrize("kind", ["3d", "2d", "axi"])
@pytest.mark.parametrize("penalised", [False, True])
@pytest.mark.parametrize("limit", [False, True])
@pytest.mark.parametrize("blocks", [True, False])
def test_block_forcing_equals_per_node_reference(kind, penalised, limit, blocks):
    """Both window accesses (whole blocks, flat indices) against the reference."""
    g, pos, vel, omega, r, u, up = _case(kind)
    W = window_size(g, float(r.max()))
    win = particle_windows(g, pos, r, W, blocks=blocks)
    assert (win.flat is None) == blocks
    dt = 0.01
    kappa = penalty_kappa(g, dt, 0.5, vel, omega, r) if penalised else None
    lim = limit and pos.shape[0] > 1
    new = direct_forcing(
        g, u, dt, pos, vel, omega, r, W=W, u_pred=up, kappa=kappa, limit_overlap=lim
    )
    old = reference_forcing(g, u, dt, pos, vel, omega, r, W, up, kappa, lim)
    _close(new, old)


def test_pad_and_fold_are_adjoint():
    """``<fold(q), f> = <q, pad(f)>`` for random q, f (the fold sums each padded
    node onto the node it copies): pad and fold are transposes, so the block
    scatter adds every value to the node the block gather reads it from.
    Grid with W larger than a periodic axis; exact to rounding (rtol 1e-12)."""
    g = StaggeredGrid(
        (6, 5, 7), (0.6, 0.5, 0.7), (("periodic",) * 2, ("periodic",) * 2, ("no-slip", "no-slip"))
    )
    W = 9
    rng = np.random.default_rng(0)
    f = jnp.asarray(rng.normal(size=g.shape))
    pf = pad_field(f, g, W)
    assert pf.shape == (6 + 9, 5 + 9, 7 + 18)
    q = jnp.asarray(rng.normal(size=pf.shape))
    lhs = float(jnp.sum(fold_padded(q, g, W) * f))
    rhs = float(jnp.sum(q * pf))
    assert abs(lhs - rhs) <= 1e-12 * float(jnp.sum(jnp.abs(q * pf)))


@pytest.mark.parametrize("blocks", [True, False])
def test_gradients_equal_the_reference(blocks):
    """d/d(pos, vel, radius, u) of a scalar of the forced field and the
    integrals: the same as the per-node formula's, to rounding (the window
    indices carry no gradient in either; rtol 1e-10 relative to the largest
    entry, the differentiated sums having more terms)."""
    g, pos, vel, omega, r, u, up = _case("3d")
    W = window_size(g, float(r.max()))
    dt = 0.01
    wts = [jnp.asarray(np.random.default_rng(k).normal(size=g.shape)) for k in range(3)]

    def scalar(out):
        u_new, i_f, i_t = out
        return sum(jnp.sum(c * w) for c, w in zip(u_new, wts)) + jnp.sum(i_f**2) + jnp.sum(i_t**2)

    def new(pos, vel, r, u):
        kap = penalty_kappa(g, dt, 0.5, vel, omega, r)
        win = particle_windows(g, pos, r, W, blocks=blocks)
        kw = dict(W=W, kappa=kap, windows=win)
        return scalar(direct_forcing(g, u, dt, pos, vel, omega, r, **kw))

    def old(pos, vel, r, u):
        kap = penalty_kappa(g, dt, 0.5, vel, omega, r)
        return scalar(reference_forcing(g, u, dt, pos, vel, omega, r, W, u, kap, True))

    gn = jax.grad(new, argnums=(0, 1, 2, 3))(pos, vel, r, u)
    go = jax.grad(old, argnums=(0, 1, 2, 3))(pos, vel, r, u)
    for x, y in zip(jax.tree_util.tree_leaves(gn), jax.tree_util.tree_leaves(go)):
        x, y = np.asarray(x), np.asarray(y)
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * np.max(np.abs(y)))

"""Restitution curves of the ODE tier: first-rebound measures over a batch.

Each member is released at gap ``z0`` with the approach speed ``u_in`` and
run until its first apex (``until='apex'`` of :func:`.solve.ode_solve`). The
measures follow the resolved scene's definitions (``scenes.rebound``):

- ``v_impact``: the largest approach speed before the first contact;
- ``v_rebound``: the largest upward speed after it (the lift-off speed: the
  film of ``lub_separation > 0`` and gravity only slow the sphere after);
- ``restitution`` e = v_rebound / v_impact, 0 unless ``rebounded``
  (v_rebound > 1 % of v_impact); ``apex``: the largest gap after lift-off;
- ``stokes``: St = rho_p u_in D / (9 mu) of the nominal approach speed
  (Gondret et al. 2002; the St of the fit e/e_dry = exp(-35/St) of Legendre
  et al. 2006), ``stokes_impact`` the same with ``v_impact``.

All are differentiable functions of the members' parameters (a max over the
extrema candidates of :mod:`.extrema`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .params import OdeParams
from .solve import OdeSolution, ode_solve


class ReboundCurve(eqx.Module):
    """Batched first-rebound measures (module doc); B members, T output times.

    ``stokes``, ``stokes_impact``, ``v_impact`` [m/s], ``v_rebound`` [m/s],
    ``restitution``, ``apex`` [m], ``rebounded`` (B,); ``ts`` (T,) [s];
    ``gap`` [m], ``w`` [m/s] (B, T) (NaN after the apex); ``n_steps`` (B,)."""

    stokes: jax.Array
    stokes_impact: jax.Array
    v_impact: jax.Array
    v_rebound: jax.Array
    restitution: jax.Array
    apex: jax.Array
    rebounded: jax.Array
    restitution_film: jax.Array
    ts: jax.Array
    gap: jax.Array
    w: jax.Array
    n_steps: jax.Array


def first_rebound(sol: OdeSolution):
    """``(v_impact, v_rebound, restitution, apex, rebounded)`` of a run that starts
    in free flight and was solved with ``extrema=True`` (module doc)."""
    ov, used = sol.phase_overlap, sol.phase_t1 > sol.phase_t0
    prev = jnp.concatenate([jnp.zeros((1,), bool), ov[:-1]])
    seg = jnp.cumsum(ov & ~prev & used)  # 0: approach, 1: first contact and flight
    approach, bounce = used & (seg == 0), used & (seg == 1)
    v_imp = -jnp.min(jnp.where(approach, sol.phase_w_min, jnp.inf))
    v_reb = jnp.max(jnp.where(bounce, sol.phase_w_max, -jnp.inf))
    rebounded = v_reb > 0.01 * v_imp
    e = jnp.where(rebounded, v_reb / jnp.where(rebounded, v_imp, 1.0), 0.0)
    apex = jnp.max(jnp.where(bounce & ~ov, sol.phase_gap_max, -jnp.inf))
    apex = jnp.where(rebounded, apex, 0.0)
    exits = bounce & ~ov & ~sol.phase_film
    k = jnp.argmax(exits)
    v_exit = jnp.where(exits[k], sol.phase_w0[k], 0.0)
    return v_imp, jnp.maximum(v_reb, 0.0), e, apex, rebounded, v_exit


def members_from_stokes(stokes, base: OdeParams, u_in) -> OdeParams:
    """A batch of ``base`` with the viscosity of each Stokes number (St = rho_p u_in D / (9 mu))."""
    stokes = jnp.asarray(stokes, dtype=jnp.result_type(float))
    mu = base.rho_p * u_in * base.diameter / (9.0 * stokes)
    batch = eqx.tree_at(lambda q: q.mu, base, mu)
    return jax.tree.map(lambda x: jnp.broadcast_to(x, stokes.shape), batch)


@eqx.filter_jit
def _curve(members, u_in, z0_over_d, ts, opts):
    def one(prm, u):
        sol = ode_solve(prm, z0_over_d * prm.diameter, -u, ts, extrema=True, until="apex", **opts)
        v_imp, v_reb, e, apex, reb, v_exit = first_rebound(sol)
        st = (prm.stokes(u), prm.stokes(v_imp))
        return (*st, v_imp, v_reb, e, apex, reb, v_exit / v_imp, sol.gap, sol.w, sol.n_steps)

    out = jax.vmap(one)(members, u_in)
    return ReboundCurve(*out[:8], ts, *out[8:])


def restitution_curve(
    members,
    *,
    base: OdeParams | None = None,
    u_in=0.5,
    z0_over_d: float = 0.5,
    t_end: float = 0.25,
    n_out: int = 251,
    solver=None,
    adjoint=None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    max_steps: int = 1024,
    n_phases: int = 8,
) -> ReboundCurve:
    """First rebounds of a batch, vmapped: a :class:`ReboundCurve`.

    ``members``: Stokes numbers (B,) (``base``, default :class:`OdeParams`(),
    with mu = rho_p u_in D / (9 St)) or an :class:`OdeParams` whose leaves
    carry a leading batch axis (scalars broadcast). ``u_in`` [m/s] (scalar or
    (B,)): release speed at the gap ``z0_over_d`` D; outputs at ``n_out``
    times over [0, ``t_end``] [s] (a run stops at its apex or at ``t_end``).
    Solver options as :func:`.solve.ode_solve` (``max_steps`` per phase: the
    extrema buffers' size, which sets the cost under vmap). Runs in float64
    whatever the global setting.
    """
    opts = dict(
        solver=solver, adjoint=adjoint, rtol=rtol, atol=atol, max_steps=max_steps, n_phases=n_phases
    )
    with jax.enable_x64(True):  # the solve needs float64 (:func:`.solve.ode_solve`)
        f64 = jnp.float64
        if not isinstance(members, OdeParams):
            members = members_from_stokes(members, OdeParams() if base is None else base, u_in)
        B = max([jnp.shape(x)[0] for x in jax.tree.leaves(members) if jnp.ndim(x)] or [1])
        members = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, f64), (B,)), members)
        u = jnp.broadcast_to(jnp.asarray(u_in, f64), (B,))
        ts = jnp.linspace(0.0, t_end, n_out, dtype=f64)
        return _curve(members, u, jnp.asarray(z0_over_d, f64), ts, opts)

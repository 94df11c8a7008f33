"""DEM step factory: ``make_dem_step(effects, space, walls) -> (init_fn, step_fn)``.

Scheme (velocity Verlet with the dissipative normal forces implicit):

1. half kick   v+ = v_n + dt/2 (F_c(x_n) + F_ext)/m,  w+ likewise with torques
2. implicit    v* = v+ + J/m: dashpot and lubrication impulses J, each the
               exact path integral of the force over the coming drift, solved
               backward (``contact.implicit_normal_speed``)
3. drift       x_{n+1} = x_n + dt v*
4. forces      F_c(x_{n+1}): springs k delta n, tangential springs (history)
5. half kick   v_{n+1} = v* + dt/2 (F_c(x_{n+1}) + F_ext)/m, w likewise

With no dissipation this is velocity Verlet (symplectic, second order). The
implicit stage keeps stiff lubrication (6 pi mu R^2 dt/(m eta) >> 1) and
strong damping stable. Accuracy: with ``s`` steps per t_c the restitution
error is first order, about 0.18/s for e_max = 0.5, 0.05/s for 0.87 and
0.015/s for 0.97 (measured in tests/dem/test_collision.py; 20 steps per t_c
gives < 1 %). The error comes from the step in which F_n reaches zero.

Every physics term has one signature ``term(state, params, ctx) -> TermOut``
(``terms.py``); the factory composes only the terms the effects call for
(absent = never traced).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ..core.validate import is_concrete
from .contact import normal_coeffs
from .pair_terms import make_pair_terms, pair_geometry, pair_load
from .pairs import PairList, all_pairs_list, update_pairs
from .particles import DEMParams, Effects, Particles
from .space import Space
from .terms import StepContext, external_term, sum_terms
from .walls import Walls, make_wall_terms, wall_load


class DEMState(eqx.Module):
    """DEM state: particles, cached contact force/torque at ``particles.pos``
    (N, d)/(N, 3), the pair list (or None), tangential histories [m] (pairs
    (d, P) in the slots of the flat pair list, walls (N, W, d); None when
    friction is off or the contact kind absent), and the time [s]."""

    particles: Particles
    force: jax.Array
    torque: jax.Array
    pairs: PairList | None
    pair_hist: jax.Array | None
    wall_hist: jax.Array | None
    time: jax.Array


def _none(x):
    return x is None


def make_dem_step(effects: Effects, space: Space, walls: Walls | None = None):
    """Build ``(init_fn, step_fn)`` for the given static effects, space and walls.

    ``init_fn(particles, params, pairs=None) -> DEMState`` (``pairs``: a
    :class:`PairList` from ``neighbor_list_spec``; default all pairs).
    With lubrication, ``params.mu`` must be set (not None; see
    ``DEMParams.with_viscosity``).
    ``step_fn(state, params, external_force, external_torque, dt) -> DEMState``
    advances one DEM step; external force (N, d) / torque (N, 3) may be None.
    Changing ``effects``, ``space.periodic`` or the number of walls recompiles.
    """
    has_walls = walls is not None and walls.n > 0
    pair_diss, pair_contact = make_pair_terms(space, effects)
    wall_diss, wall_contact = make_wall_terms(walls, effects) if has_walls else (None, None)
    uses_pairs = pair_diss is not None
    diss_terms = {k: t for k, t in (("pair", pair_diss), ("wall", wall_diss)) if t is not None}
    rot = effects.rotation
    contacts_on = pair_contact is not None or wall_contact is not None

    def contact_forces(state, params, ctx):
        p = state.particles
        outs = {}
        if pair_contact is not None:
            outs["pair"] = jax.named_call(pair_contact, name="pair_contact")(state, params, ctx)
        if wall_contact is not None:
            outs["wall"] = jax.named_call(wall_contact, name="wall_contact")(state, params, ctx)
        f = sum_terms([o.force for o in outs.values()], p.vel.shape, p.vel.dtype)
        t = sum_terms(
            [o.torque for o in outs.values() if o.torque is not None], p.omega.shape, p.vel.dtype
        )
        hist = {k: o.history for k, o in outs.items()}
        return f, t, hist.get("pair"), hist.get("wall")

    def require_viscosity(params):
        if effects.lubrication and params.mu is None:
            raise ValueError(
                "params.mu = None (viscosity supplied by the fluid) with effects.lubrication; "
                "allowed mu >= 0 [Pa s] (use params.with_viscosity(mu))"
            )

    def context(params, p, dt, f_ext, t_ext):
        khat, ghat = normal_coeffs(params.e_max, params.t_c, effects.coefficients)
        f_ext = jnp.zeros_like(p.vel) if f_ext is None else f_ext
        t_ext = jnp.zeros_like(p.omega) if t_ext is None else t_ext
        return StepContext(jnp.asarray(dt, p.vel.dtype), f_ext, t_ext, khat, ghat, None)

    def init_fn(particles: Particles, params: DEMParams, pairs: PairList | None = None) -> DEMState:
        n, d = particles.pos.shape
        require_viscosity(params)
        if uses_pairs and pairs is None:
            pairs = all_pairs_list(particles.pos)
        if not uses_pairs:
            pairs = None
        if pairs is not None and pairs.ref_pos.shape[0] != n:
            m = pairs.ref_pos.shape[0]
            raise ValueError(f"pairs was built for {m} particles; expected N = {n}")
        if pairs is not None and is_concrete(pairs.overflow) and bool(pairs.overflow):
            k, c = (int(x) for x in pairs.needed)
            raise ValueError(
                f"pairs overflowed at init: capacity = {pairs.capacity}, cell_capacity = "
                f"{pairs.cell_capacity}; allowed >= {k}, >= {c} (use neighbor_list_spec defaults)"
            )
        dt = particles.vel.dtype
        ph = wh = None
        if effects.friction and pair_contact is not None:
            ph = jnp.zeros((d, pairs.capacity), dt)
        if effects.friction and wall_contact is not None:
            wh = jnp.zeros((n, walls.n, d), dt)
        state = DEMState(
            particles,
            jnp.zeros((n, d), dt),
            jnp.zeros((n, 3), dt),
            pairs,
            ph,
            wh,
            jnp.zeros((), dt),
        )
        ctx = context(params, particles, 0.0, None, None)
        # one compiled evaluation (op-by-op dispatch of the contact kernels
        # compiles every primitive separately: seconds on the host)
        f, t, ph, wh = eqx.filter_jit(contact_forces)(state, params, ctx)
        return eqx.tree_at(lambda s: (s.force, s.torque), state, (f, t))

    def step_fn(
        state: DEMState, params: DEMParams, external_force, external_torque, dt
    ) -> DEMState:
        require_viscosity(params)
        p = state.particles
        ctx = context(params, p, dt, external_force, external_torque)
        bad = ctx.dt <= 0
        if contacts_on:  # velocity Verlet on the spring: resolve the contact
            bad = bad | (ctx.dt * jnp.sqrt(ctx.khat) > 1.0)
        dtv = eqx.error_if(ctx.dt, bad, "DEM dt must be in (0, 1/omega_n] (about t_c/pi)")
        ctx = eqx.tree_at(lambda c: c.dt, ctx, dtv)
        dt = ctx.dt
        ext = external_term(state, params, ctx)
        inv_m, inv_i = p.inv_mass[:, None], p.inv_inertia[:, None]
        v_h = p.vel + 0.5 * dt * (state.force + ext.force) * inv_m
        w_h = p.omega + 0.5 * dt * (state.torque + ext.torque) * inv_i if rot else p.omega
        pairs, ph = state.pairs, state.pair_hist
        if uses_pairs:
            pairs, ph = jax.named_call(update_pairs, name="pair_list")(
                pairs, p.pos, p.radius, space, dt * v_h, ph
            )
        st = eqx.tree_at(
            lambda s: (s.particles.vel, s.particles.omega, s.pairs, s.pair_hist),
            state,
            (v_h, w_h, pairs, ph),
            is_leaf=lambda x: x is None,
        )
        if diss_terms:
            if effects.lubrication:
                load = jnp.zeros(p.n, p.vel.dtype)
                if uses_pairs:  # one pair geometry for the load and the dissipation term
                    geom = pair_geometry(st, space)
                    load = load + pair_load(st, params, space, geom)
                    ctx = eqx.tree_at(lambda c: c.pair_geom, ctx, geom, is_leaf=_none)
                if has_walls:
                    load = load + wall_load(st, params, walls)
                ctx = eqx.tree_at(lambda c: c.lub_load, ctx, load, is_leaf=lambda x: x is None)
            outs = {
                k: jax.named_call(t, name=f"implicit_{k}")(st, params, ctx)
                for k, t in diss_terms.items()
            }
            f_d = sum_terms([o.force for o in outs.values()], p.vel.shape, p.vel.dtype)
            v_h = v_h + dt * f_d * inv_m
            if "pair" in outs:
                ctx = eqx.tree_at(lambda c: c.pair_dashpot, ctx, outs["pair"].aux, is_leaf=_none)
            if "wall" in outs:
                ctx = eqx.tree_at(lambda c: c.wall_dashpot, ctx, outs["wall"].aux, is_leaf=_none)
        pos = p.pos + dt * v_h
        st = eqx.tree_at(lambda s: (s.particles.pos, s.particles.vel), st, (pos, v_h))
        f, t, ph_new, wh_new = contact_forces(st, params, ctx)
        vel = v_h + 0.5 * dt * (f + ext.force) * inv_m
        omega = w_h + 0.5 * dt * (t + ext.torque) * inv_i if rot else w_h
        return DEMState(
            eqx.tree_at(lambda q: (q.vel, q.omega), st.particles, (vel, omega)),
            f,
            t,
            st.pairs,
            ph_new if ph_new is not None else st.pair_hist,
            wh_new if wh_new is not None else st.wall_hist,
            state.time + dt,
        )

    return init_fn, step_fn

"""Adaptive solution of the ODE tier (:mod:`.model`) with diffrax, phase by phase.

The vector field is smooth only on each :class:`~.model.Branch` (module doc
of :mod:`.model`), so a trajectory is integrated as a sequence of phases,
each a ``diffeqsolve`` on a frozen branch that ends where the state first
crosses one of the branch's surfaces, or at ``ts[-1]``; the crossed flag is
flipped for the next phase. The crossing is one ``diffrax.Event``: the
largest of the signed (dimensionless) distances to the tracked surfaces
turns positive; its time is located by bisection on the step's dense
interpolant (a bracketing root find cannot settle on the phase's start,
where the surface just crossed reads ~0) and is differentiable by the
implicit function theorem. A bounce takes five phases (film entry, contact,
clip of the dashpot force, lift-off, film exit). The phases run in a
``lax.scan`` (one compiled solve whatever their number, ``n_phases``
static). With ``until = 'end'`` a last phase without events follows the
state's own branch, so a trajectory with more crossings than ``n_phases``
(e.g. the sub-nanometre chatter of a sphere coming to rest) is still
completed, less accurately and with gradients that miss the jumps'
contribution. With ``until = 'apex'`` w = 0 is tracked after the first
contact (one more phase at the largest compression) and the run stops at
the first w = 0 downwards: the apex of the first rebound, or the start of
the fall-back of a sphere that did not leave the wall; the outputs after
the stop are NaN. Within a phase the steps and their gradients
(``RecursiveCheckpointAdjoint`` by default) converge with the tolerances.

Dense output: every phase saves the state at the caller's ``ts`` (clipped to
its time span) and the phases are merged. With ``extrema=True`` each phase
also saves its accepted steps; the extrema of w and of the gap between steps
come from the cubic Hermite interpolant of the step values and exact
derivatives (:mod:`.extrema`), per output interval and per phase.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from ..core.validate import check_choice
from .events import EVENT, next_branch
from .extrema import hermite_candidates, interval_extrema, masked_extrema
from .model import accel, branch_of, vector_field
from .params import OdeParams


class OdeSolution(eqx.Module):
    """Result of :func:`ode_solve` (shapes without a batch axis; SI units).

    - ``ts`` (T,) [s]; ``gap`` (T,) [m]; ``w`` (T,) [m/s]: state at ``ts``
    - ``w_min``, ``w_max`` (T,) [m/s]: extrema of w over ``[ts[i-1], ts[i]]``
      (entry 0: from the start ``t0`` to ``ts[0]``); None without ``extrema``
    - ``phase_t0``, ``phase_t1`` (P,) [s]: span of each phase (unused phases
      have ``phase_t0 = phase_t1``)
    - ``phase_overlap``, ``phase_film`` (P,) bool: the phase's branch flags
      (contact or free flight; gap below the cut-off or not)
    - ``phase_z0``, ``phase_w0`` (P,): state at each phase's start
    - ``phase_w_min``, ``phase_w_max``, ``phase_gap_max`` (P,): extrema over
      each phase (+-inf for an unused one); None without ``extrema``
    - ``t_final``, ``z_final``, ``w_final`` (): where the run ended (``ts[-1]``,
      or the located apex / fall-back of ``until='apex'``)
    - ``n_steps`` (): accepted solver steps, all phases
    """

    ts: jax.Array
    gap: jax.Array
    w: jax.Array
    w_min: jax.Array | None
    w_max: jax.Array | None
    phase_t0: jax.Array
    phase_t1: jax.Array
    phase_overlap: jax.Array
    phase_film: jax.Array
    phase_z0: jax.Array
    phase_w0: jax.Array
    phase_w_min: jax.Array | None
    phase_w_max: jax.Array | None
    phase_gap_max: jax.Array | None
    t_final: jax.Array
    z_final: jax.Array
    w_final: jax.Array
    n_steps: jax.Array


def _phase_extrema(prm, t_s, y_s, br, auto, t_fin, y_fin, ts):
    """Step samples of one phase -> (interval min/max of w, phase w min/max, gap max)."""
    valid = jnp.isfinite(t_s)
    t = jnp.where(valid, t_s, t_fin)
    z = jnp.where(valid, y_s[0], y_fin[0])
    w = jnp.where(valid, y_s[1], y_fin[1])
    now = branch_of(prm, z, w)
    bb = jax.tree.map(lambda f, g: jnp.where(auto, g, f), br, now)
    a = accel(prm, z, w, bb)
    tc, wc, okw = hermite_candidates(t, w, a, valid)
    _, zc, okz = hermite_candidates(t, z, w, valid)
    lo, hi = interval_extrema(ts, tc, wc, okw)
    pw_lo, pw_hi = masked_extrema(wc, okw)
    _, pz_hi = masked_extrema(zc, okz)
    return lo, hi, pw_lo, pw_hi, pz_hi


@eqx.filter_jit
def _solve(prm, z0, w0, t0, ts, solver, adjoint, rtol, atol, max_steps, n_phases, extrema, until):
    t1 = ts[-1]
    apex = until == "apex"
    term = diffrax.ODETerm(vector_field)
    ctrl = diffrax.PIDController(rtol=rtol, atol=atol)
    dtype = jnp.result_type(ts)
    T = ts.shape[0]

    def phase(carry, k):
        t_start, y, br, touched, stopped, out = carry
        t_start = jnp.where(stopped, t1, t_start)
        auto = jnp.asarray((k == n_phases) & (not apex))
        touched = touched | br.overlap
        subs = [diffrax.SubSaveAt(ts=jnp.clip(ts, t_start, t1)), diffrax.SubSaveAt(t1=True)]
        if extrema:
            subs.append(diffrax.SubSaveAt(t0=True, steps=True))
        sol = diffrax.diffeqsolve(
            term,
            solver,
            t_start,
            t1,
            None,
            y,
            (prm, br, auto, t_start, jnp.asarray(apex), touched),
            saveat=diffrax.SaveAt(subs=subs),
            stepsize_controller=ctrl,
            adjoint=adjoint,
            event=EVENT,
            max_steps=max_steps,
        )
        t_fin = sol.ts[1][-1]
        y_fin = (sol.ys[1][0][-1], sol.ys[1][1][-1])
        used = (t_fin > t_start) & ~stopped
        inside = (ts >= t_start) & (ts <= t_fin) & ~stopped
        new = dict(
            out,
            gap=jnp.where(inside, sol.ys[0][0], out["gap"]),
            w=jnp.where(inside, sol.ys[0][1], out["w"]),
            n=out["n"] + sol.stats["num_accepted_steps"],
        )
        info = dict(t0=t_start, t1=t_fin, overlap=br.overlap, film=br.film, z0=y[0], w0=y[1])
        if extrema:
            lo, hi, pw_lo, pw_hi, pz_hi = _phase_extrema(
                prm, sol.ts[2], sol.ys[2], br, auto, t_fin, y_fin, ts
            )
            new["lo"] = jnp.where(stopped, out["lo"], jnp.minimum(out["lo"], lo))
            new["hi"] = jnp.where(stopped, out["hi"], jnp.maximum(out["hi"], hi))
            info.update(
                w_min=jnp.where(used, pw_lo, jnp.inf),
                w_max=jnp.where(used, pw_hi, -jnp.inf),
                gap_max=jnp.where(used, pz_hi, -jnp.inf),
            )
        nxt, stop = next_branch(prm, br, y_fin, sol.event_mask, apex, touched)
        # a stopped run keeps its state (the later phases are empty)
        y_next = tuple(jnp.where(stopped, a, b) for a, b in zip(y, y_fin))
        new["final"] = (jnp.where(stopped, out["final"][0], t_fin), *y_next)
        return (t_fin, y_next, nxt, touched, stopped | stop, new), info

    nan = jnp.full(T, jnp.nan, dtype)
    out = dict(gap=nan, w=nan, n=jnp.zeros((), int), final=(t0, z0, w0))
    if extrema:
        out.update(lo=jnp.full(T, jnp.inf, dtype), hi=jnp.full(T, -jnp.inf, dtype))
    false = jnp.zeros((), bool)
    init = (t0, (z0, w0), branch_of(prm, z0, w0), false, false, out)
    n_total = n_phases if apex else n_phases + 1
    (*_, out), info = jax.lax.scan(phase, init, jnp.arange(n_total))
    w_min = w_max = None
    if extrema:
        w = out["w"]
        prev = jnp.concatenate([w[:1], w[:-1]])
        w_min = jnp.minimum(out["lo"], jnp.minimum(w, prev))
        w_max = jnp.maximum(out["hi"], jnp.maximum(w, prev))
    return OdeSolution(
        ts=ts,
        gap=out["gap"],
        w=out["w"],
        w_min=w_min,
        w_max=w_max,
        phase_t0=info["t0"],
        phase_t1=info["t1"],
        phase_overlap=info["overlap"],
        phase_film=info["film"],
        phase_z0=info["z0"],
        phase_w0=info["w0"],
        phase_w_min=info.get("w_min"),
        phase_w_max=info.get("w_max"),
        phase_gap_max=info.get("gap_max"),
        t_final=out["final"][0],
        z_final=out["final"][1],
        w_final=out["final"][2],
        n_steps=out["n"],
    )


def ode_solve(
    params: OdeParams,
    z0,
    w0,
    ts,
    *,
    t0=0.0,
    solver=None,
    adjoint=None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    max_steps: int = 4096,
    n_phases: int = 40,
    extrema: bool = False,
    until: str = "end",
) -> OdeSolution:
    """Integrate eq. (1) of :mod:`.model` from ``(z0 [m], w0 [m/s])`` at ``t0`` [s]
    to ``ts[-1]``, saving at ``ts`` (T,) (sorted, ``>= t0``): an :class:`OdeSolution`.

    ``z0 < 0`` starts in overlap (``z0 = 0`` too when ``w0 < 0``).

    ``solver``: any diffrax ODE solver (default ``diffrax.Tsit5()``; e.g.
    ``diffrax.Kvaerno5()``); ``adjoint`` default
    ``diffrax.RecursiveCheckpointAdjoint()``; ``rtol``/``atol`` of the
    ``PIDController`` (atol in m and m/s); ``max_steps`` per phase (the
    steps buffer of ``extrema``: its cost grows with it under ``vmap``);
    ``n_phases`` phases with located crossings (five per bounce; module doc);
    ``extrema`` also returns the extrema of w and of the gap (saves every
    step); ``until`` = ``'end'`` (``ts[-1]``) or ``'apex'`` (module doc).
    jit/vmap/grad-able in ``params``, ``z0``, ``w0``, ``t0`` and ``ts``; the
    keyword options are static (changing them recompiles). Needs float64
    (``jax_enable_x64``); refused otherwise.
    """
    dtype = jnp.result_type(float)
    if dtype != jnp.float64:
        raise ValueError(
            "ode_solve needs float64 (its tolerances and crossing location are below float32 "
            "resolution); enable it: jax.config.update('jax_enable_x64', True) or run inside "
            "`with jax.enable_x64(True):`"
        )
    return _solve(
        params,
        jnp.asarray(z0, dtype),
        jnp.asarray(w0, dtype),
        jnp.asarray(t0, dtype),
        jnp.asarray(ts, dtype),
        diffrax.Tsit5() if solver is None else solver,
        diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint,
        float(rtol),
        float(atol),
        int(max_steps),
        int(n_phases),
        bool(extrema),
        check_choice("until", until, ("end", "apex")),
    )


def ode_trajectory(params: OdeParams, z0, w0, ts, **kwargs):
    """``(gap(ts) [m], w(ts) [m/s])`` of :func:`ode_solve` (same arguments)."""
    sol = ode_solve(params, z0, w0, ts, **kwargs)
    return sol.gap, sol.w

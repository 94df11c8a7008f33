"""Extrema of a sampled trajectory from its values and derivatives.

Between two accepted solver steps ``t_j < t_{j+1}`` a quantity ``f`` with
known derivative ``m = df/dt`` at both ends is represented by its cubic
Hermite interpolant (error O(h^4) in the step size h, which the error
controller keeps small). Its interior extrema are the roots in (0, 1) of

    dp/ds = A s^2 + B s + C,   A = 6 (f0 - f1) + 3 h (m0 + m1),
    B = -6 (f0 - f1) - 4 h m0 - 2 h m1,   C = h m0,

evaluated in closed form. Together with the step points themselves they are
the candidate extrema that :func:`interval_extrema` reduces over the output
intervals ``(ts[i-1], ts[i]]``.
"""

from __future__ import annotations

import jax.numpy as jnp


def _hermite(f0, f1, m0, m1, h, s):
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * f0
        + (s3 - 2 * s2 + s) * h * m0
        + (-2 * s3 + 3 * s2) * f1
        + (s3 - s2) * h * m1
    )


def hermite_candidates(t, f, m, valid):
    """Candidate extrema of ``f`` from step samples.

    ``t``, ``f``, ``m``, ``valid`` have shape (S,) (time [s], value, derivative,
    whether the sample exists). Returns ``(tc, fc, ok)`` of shape (3 S,): the
    samples and, per step interval, the two interior roots of dp/ds (``ok``
    False where a candidate does not exist). Invalid samples must hold finite
    values (padding is replaced by the caller)."""
    dt = t[1:] - t[:-1]
    pair = valid[:-1] & valid[1:] & (dt > 0)
    h = jnp.where(pair, dt, 1.0)
    f0, f1, m0, m1 = f[:-1], f[1:], m[:-1], m[1:]
    A = 6.0 * (f0 - f1) + 3.0 * h * (m0 + m1)
    B = -6.0 * (f0 - f1) - 4.0 * h * m0 - 2.0 * h * m1
    C = h * m0
    disc = B * B - 4.0 * A * C
    real = disc >= 0
    pos = disc > 0  # sqrt is evaluated on a safe argument (finite gradients at 0)
    sq = jnp.where(pos, jnp.sqrt(jnp.where(pos, disc, 1.0)), 0.0)
    q = -0.5 * (B + jnp.where(B >= 0, sq, -sq))
    q_ok = q != 0
    a_ok = A != 0
    r1 = jnp.where(a_ok, q / jnp.where(a_ok, A, 1.0), -C / jnp.where(B != 0, B, 1.0))
    r2 = jnp.where(q_ok, C / jnp.where(q_ok, q, 1.0), -1.0)
    outs_t, outs_f, outs_ok = [t], [f], [valid]
    for r in (r1, r2):
        inside = pair & real & (r > 0) & (r < 1)
        s = jnp.where(inside, r, 0.5)
        outs_t.append(t[:-1] + s * h)
        outs_f.append(_hermite(f0, f1, m0, m1, h, s))
        outs_ok.append(inside)
    pad = jnp.zeros((1,), bool)
    outs_ok[1] = jnp.concatenate([outs_ok[1], pad])
    outs_ok[2] = jnp.concatenate([outs_ok[2], pad])
    outs_t[1] = jnp.concatenate([outs_t[1], t[-1:]])
    outs_t[2] = jnp.concatenate([outs_t[2], t[-1:]])
    outs_f[1] = jnp.concatenate([outs_f[1], f[-1:]])
    outs_f[2] = jnp.concatenate([outs_f[2], f[-1:]])
    return jnp.concatenate(outs_t), jnp.concatenate(outs_f), jnp.concatenate(outs_ok)


def interval_extrema(ts, tc, fc, ok):
    """Per-interval (min, max) of candidates: entry i covers ``(ts[i-1], ts[i]]``
    (entry 0 everything up to ``ts[0]``); ``ts`` (T,) increasing. Intervals
    without a candidate give (+inf, -inf)."""
    idx = jnp.searchsorted(ts, tc, side="left")
    idx = jnp.where(ok & (tc <= ts[-1]), idx, ts.shape[0])
    lo = jnp.full(ts.shape, jnp.inf, fc.dtype).at[idx].min(fc, mode="drop")
    hi = jnp.full(ts.shape, -jnp.inf, fc.dtype).at[idx].max(fc, mode="drop")
    return lo, hi


def masked_extrema(fc, ok):
    """(min, max) of the candidates ``fc`` where ``ok`` ((+inf, -inf) if none)."""
    return jnp.min(jnp.where(ok, fc, jnp.inf)), jnp.max(jnp.where(ok, fc, -jnp.inf))

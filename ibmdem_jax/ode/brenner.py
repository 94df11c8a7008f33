"""Brenner's (1961) wall factor for a sphere moving normally towards a plane wall.

A sphere of radius ``a`` moving at speed ``U`` towards a plane wall at gap
``delta`` (sphere bottom to wall) in Stokes flow feels ``F = kappa 6 pi mu a U``
(Brenner 1961, Chem. Eng. Sci. 16, 242), with
``d = delta/a`` and ``alpha = arccosh(1 + d)``:

    kappa = (4/3) sinh(alpha) sum_{n>=1} n(n+1)/((2n-1)(2n+3)) (T_n - 1),
    T_n   = (2 sinh((2n+1) alpha) + (2n+1) sinh(2 alpha))
            / (4 sinh^2((n+1/2) alpha) - (2n+1)^2 sinh^2(alpha)).

Overflow-free form used here: with ``m = 2n+1`` and ``x = exp(-m alpha)``,
``T_n - 1 = x (2 (1 - x) + m sinh 2alpha + m^2 sinh^2 alpha) / ((1 - x)^2 -
m^2 sinh^2(alpha) x)``, so every term is a product of bounded factors for any
``alpha`` (far from the wall the terms decay like ``x``).

Truncation: the terms decay like ``exp(-2 n alpha)``; ``N_TERMS = 80`` terms
give a relative truncation error below 1e-13 for ``d >= D_SWITCH = 0.02``
(measured against 4000 terms). Below ``D_SWITCH`` the series converges slowly
and the near-contact asymptote of Cooley & O'Neill (1969, Mathematika 16, 37)
is used,

    kappa ~ 1/d - (1/5) ln d + 0.97128 + b1 d + b2 d^2,

where ``b1``, ``b2`` match the series' value and slope at ``D_SWITCH`` (its
defect there is 0.00705): the two branches join with a continuous first
derivative (so that an adaptive solver crossing the switch sees no kink),
and the polynomial carries the asymptote's O(d ln d) remainder (relative
error < 1e-6 at d = 0.01, < 1e-7 at d = 0.001).

:func:`brenner_regular` returns ``kappa - 1/d`` without cancellation near
contact: ``1/d`` is the lubrication singularity ``6 pi mu a^2 U / delta`` of
eq. (6) of Izard et al. 2013, which the ODE model regularises separately.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

#: Series terms (static; the truncation is < 1e-13 relative for d >= D_SWITCH).
N_TERMS = 80
#: gap / a below which the near-contact asymptote replaces the series.
D_SWITCH = 0.02
#: Constant of the Cooley & O'Neill (1969) near-contact expansion.
COOLEY_ONEILL = 0.97128


def _series(d, xp, n_terms: int):
    """Brenner's series at ``d = gap/a`` (broadcasting), in namespace ``xp``."""
    alpha = xp.arccosh(1.0 + d)[..., None]
    n = xp.arange(1, n_terms + 1, dtype=alpha.dtype)
    m = 2.0 * n + 1.0
    x = xp.exp(-m * alpha)
    omx = -xp.expm1(-m * alpha)
    s1 = xp.sinh(alpha)
    s2 = xp.sinh(2.0 * alpha)
    t_minus_1 = x * (2.0 * omx + m * s2 + m * m * s1 * s1) / (omx * omx - m * m * s1 * s1 * x)
    c = n * (n + 1.0) / ((2.0 * n - 1.0) * (2.0 * n + 3.0))
    return (4.0 / 3.0) * s1[..., 0] * xp.sum(c * t_minus_1, axis=-1)


def _asymptote_regular(d):
    """Near-contact kappa - 1/d without the linear correction."""
    return -0.2 * jnp.log(d) + COOLEY_ONEILL


def _defect(d):
    """Series minus asymptote (numpy, 400 terms)."""
    return float(_series(np.float64(d), np, 400) - (1.0 / d - 0.2 * math.log(d) + COOLEY_ONEILL))


def _blend_coeffs():
    """(b1, b2) of the module doc: value and slope of the defect at D_SWITCH."""
    ds, h = D_SWITCH, 1e-6 * D_SWITCH
    e0 = _defect(ds)
    e1 = (_defect(ds + h) - _defect(ds - h)) / (2.0 * h)
    b2 = (e1 * ds - e0) / ds**2
    return (e0 - b2 * ds**2) / ds, b2


B1, B2 = _blend_coeffs()


def brenner_regular(d):
    """``kappa(d) - 1/d`` [-] for ``d = gap/a > 0`` (any shape; module doc).

    Series for ``d >= D_SWITCH``, near-contact asymptote below; each branch is
    evaluated on a clipped argument, so that neither produces non-finite
    values (or gradients) where it is not selected."""
    d = jnp.asarray(d)
    far = d >= D_SWITCH
    d_far = jnp.where(far, d, D_SWITCH)
    d_near = jnp.where(far, D_SWITCH, d)
    series = _series(d_far, jnp, N_TERMS) - 1.0 / d_far
    near = _asymptote_regular(d_near) + d_near * (B1 + B2 * d_near)
    return jnp.where(far, series, near)


def brenner_kappa(d):
    """Brenner's wall factor ``kappa(d)`` [-] at ``d = gap/a > 0`` (module doc)."""
    d = jnp.asarray(d)
    return brenner_regular(d) + 1.0 / d

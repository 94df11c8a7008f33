"""Classic single-sphere correlations (SI units) used to choose time steps and as references.

- Schiller & Naumann (1933) drag, ``C_d = 24/Re (1 + 0.15 Re^0.687)`` for
  ``Re <= 1000`` (Schiller & Naumann 1933, Z. Ver. Dtsch. Ing. 77, 318).
- Wall factors of a sphere on the axis of a tube or a square duct (Stokes
  flow): :func:`tube_factor`, :func:`duct_factor`.
"""

from __future__ import annotations

#: Standard gravity [m/s^2].
G = 9.81


def schiller_naumann_velocity(D, rho_p, rho_f, mu, g=G):
    """Unbounded terminal velocity [m/s]: (rho_p - rho_f) V g = C_d (pi D^2/8) rho_f U^2,
    C_d = 24/Re (1 + 0.15 Re^0.687) (Re <= 1000); fixed-point on U. A light sphere
    (rho_p < rho_f) rises at the returned (positive) speed."""
    drho = abs(rho_p - rho_f)
    u = drho * g * D * D / (18 * mu)
    for _ in range(200):
        re = max(rho_f * u * D / mu, 1e-12)
        u = drho * g * D * D / (18 * mu * (1 + 0.15 * re**0.687))
    return u


def half_poiseuille(z, H, g_along, nu):
    """Film of depth H on a no-slip bed (z = 0) under a free-slip top, driven by
    the body force ``g_along`` [m/s^2]: ``u(z) = g_along (H z - z^2/2) / nu`` [m/s]."""
    return g_along * (H * z - 0.5 * z * z) / nu


def tube_factor(q):
    """Drag increase K of a sphere of radius a on the axis of a tube of radius
    R_t, q = a / R_t, in Stokes flow (Haberman & Sayre 1958; Bohlin 1960):
    ``K = 1 / (1 - 2.10444 q + 2.08877 q^3 - 0.94813 q^5 - 1.372 q^6 + 3.87 q^8
    - 4.19 q^10)``; the settling speed is the unbounded one divided by K."""
    den = 1 - 2.10444 * q + 2.08877 * q**3 - 0.94813 * q**5 - 1.372 * q**6
    return 1.0 / (den + 3.87 * q**8 - 4.19 * q**10)


#: First-order wall coefficient of a sphere on the axis of a square duct of
#: half-side l, K = 1 + k a / l + ... (Happel & Brenner 1965, table 7-4.2).
DUCT_K1 = 1.903


def duct_factor(a, half_side):
    """Drag increase K of a sphere of radius a [m] on the axis of a square duct
    of half-side ``half_side`` [m] (Stokes flow): :func:`tube_factor` at the
    equivalent radius R_t = (2.10444 / 1.903) l that reproduces the duct's
    first-order coefficient 1.903 (Happel & Brenner 1965); the higher-order
    terms of this equivalence are uncertain by ~2 % (at L/D = 5, K = 1.58)."""
    return tube_factor(a / (2.10444 / DUCT_K1 * half_side))


def confined_schiller_naumann_velocity(D, rho_p, rho_f, mu, wall_factor, g=G):
    """Terminal velocity [m/s] with Schiller-Naumann drag times a confinement
    factor K (e.g. :func:`tube_factor`, :func:`duct_factor`):
    ``|rho_p - rho_f| V g = 3 pi mu D U (1 + 0.15 Re^0.687) K``, fixed-point on U."""
    drho = abs(rho_p - rho_f)
    u = drho * g * D * D / (18 * mu * wall_factor)
    for _ in range(200):
        re = max(rho_f * u * D / mu, 1e-12)
        u = drho * g * D * D / (18 * mu * (1 + 0.15 * re**0.687) * wall_factor)
    return u

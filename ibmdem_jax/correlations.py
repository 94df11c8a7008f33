"""Classic single-sphere correlations (SI units) used to choose time steps and as references.

- Schiller & Naumann (1933) drag, ``C_d = 24/Re (1 + 0.15 Re^0.687)`` for
  ``Re <= 1000`` (Schiller & Naumann 1933, Z. Ver. Dtsch. Ing. 77, 318).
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


def tube_wall_factor(a, r_tube):
    """Drag factor K of a sphere of radius ``a`` on the axis of a circular tube
    of radius ``r_tube`` in Stokes flow (Haberman & Sayre 1958, Bohlin 1960):
    ``K = 1 / (1 - 2.10444 q + 2.08877 q^3 - 0.94813 q^5 - 1.372 q^6
    + 3.87 q^8 - 4.19 q^10)``, ``q = a / r_tube`` (valid for q <~ 0.6)."""
    q = a / r_tube
    return 1.0 / (
        1
        - 2.10444 * q
        + 2.08877 * q**3
        - 0.94813 * q**5
        - 1.372 * q**6
        + 3.87 * q**8
        - 4.19 * q**10
    )


def confined_terminal_velocity(D, rho_p, rho_f, mu, k_wall, g=G):
    """Terminal speed [m/s] of a sphere with the Schiller-Naumann drag times the
    wall factor ``k_wall``: ``|rho_p - rho_f| V g = 3 pi mu D U (1 + 0.15
    Re^0.687) k_wall`` (fixed point on U)."""
    drho = abs(rho_p - rho_f)
    u = drho * g * D * D / (18 * mu * k_wall)
    for _ in range(200):
        re = rho_f * u * D / mu
        u = drho * g * D * D / (18 * mu * (1 + 0.15 * re**0.687) * k_wall)
    return u

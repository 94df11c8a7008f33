"""Settling sphere (scene ``settling``): resolution convergence and Schiller-Naumann.

Set-up: D = 2 mm, rho_p/rho_f = 4, mu = 0.2 Pa s (Re ~ 0.2), in a square duct
of side L = 5 D with no-slip walls, height 2.5 L, the sphere released at mid
height and run for 3 D^2/nu (it falls ~0.6 D; the disturbance of the top and
bottom walls is screened by the duct, decaying like exp(-~4 z / (L/2))).

Reference: Schiller-Naumann drag (shared/data/README.md) times the wall factor
of a sphere on the axis of a square duct. Happel & Brenner (1965, table 7-4.2)
give the first-order coefficient k = 1.903 for a square duct of half-side l
(K = 1 + k a/l + ...), against 2.10444 for a circular tube of radius R_t. We
use the full Haberman & Sayre (1958) / Bohlin (1960) tube series with the
equivalent radius R_t = (2.10444 / 1.903) l that reproduces the square duct's
first-order term:
    K = 1 / (1 - 2.10444 q + 2.08877 q^3 - 0.94813 q^5 - 1.372 q^6
             + 3.87 q^8 - 4.19 q^10),   q = a / R_t.
At L/D = 5 (q = 0.181) K = 1.58; the higher-order terms of this equivalence
are uncertain by ~2 %.
"""

import math

import pytest

from ibmdem_jax.correlations import confined_schiller_naumann_velocity, duct_factor
from ibmdem_jax.scenes import registry

D, RHO_P, RHO_F, MU, G = 2e-3, 4000.0, 1000.0, 0.2, 9.81
L = 5 * D


def predicted_velocity() -> float:
    """Solve (rho_p - rho_f) V g = 3 pi mu D U (1 + 0.15 Re^0.687) K_duct."""
    return confined_schiller_naumann_velocity(D, RHO_P, RHO_F, MU, duct_factor(D / 2, L / 2))


def test_duct_factor_limits():
    # tube series -> 1 as q -> 0 and reproduces the first-order coefficient 1.903
    assert abs(duct_factor(1e-4, 1.0) - 1) < 1e-3
    eps = 1e-4
    assert abs((duct_factor(eps, 1.0) - 1) / eps - 1.903) < 1e-2


@pytest.mark.stress
def test_terminal_velocity_converges_and_matches_schiller_naumann():
    spec = registry.get("settling")
    v = {}
    for res in (6, 8, 12):
        p = spec.resolve(
            diameter=D,
            rho_p=RHO_P,
            rho_f=RHO_F,
            mu=MU,
            box=(L, L, 2.5 * L),
            lateral="wall",
            top="wall",
            release_height=1.25 * L + 0.3 * D,
            resolution=res,
            t_end=3 * D * D * RHO_F / MU,
            diffusion_number=0.5,
        )
        v[res] = spec.run(spec.build(p), p, progress=False).metrics["terminal_velocity"]
    # convergence: successive changes shrink (measured 6->8: -1.3 %, 8->12: -0.7 %)
    assert abs(v[12] - v[8]) < abs(v[8] - v[6])
    # the finest agrees with Schiller-Naumann x duct factor within 5 % (measured +4.5 %;
    # without the Schiller-Naumann inertial factor, +4.9 % at Re = 0.2, it is -0.4 %)
    u_ref = predicted_velocity()
    assert abs(v[12] / u_ref - 1) < 5e-2
    assert RHO_F * v[12] * D / MU < 1.0
    assert math.isfinite(v[12])

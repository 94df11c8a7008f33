"""ODE tier of the rebound problem: a sphere's normal motion towards a wall.

A cheap, differentiable surrogate of the resolved IBM/DEM rebound
(``scenes.rebound``): eq. (1) of :mod:`.model` (gravity, buoyancy, added
mass, Schiller-Naumann drag times Brenner's wall factor with the eq. (6)
film regularised by the roughness, the DEM's spring-dashpot contact),
integrated adaptively by diffrax (:mod:`.solve`): single trajectories
(:func:`ode_solve`, :func:`ode_trajectory`), vmapped restitution curves
(:func:`restitution_curve`) and the ``rebound`` scene's series
(:func:`simulate_ode`).
"""

from .brenner import brenner_kappa, brenner_regular
from .curve import ReboundCurve, first_rebound, members_from_stokes, restitution_curve
from .params import OdeParams, ode_params_from_scene
from .scene import simulate_ode
from .solve import OdeSolution, ode_solve, ode_trajectory

__all__ = [
    "OdeParams",
    "OdeSolution",
    "ReboundCurve",
    "brenner_kappa",
    "brenner_regular",
    "first_rebound",
    "members_from_stokes",
    "ode_params_from_scene",
    "ode_solve",
    "ode_trajectory",
    "restitution_curve",
    "simulate_ode",
]

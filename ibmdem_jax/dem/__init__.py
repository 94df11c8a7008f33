"""Discrete-element method (DEM) for spheres: contacts, lubrication, walls, pair lists.

Reference: Izard, Bonometti & Lacaze 2013, section 2.2 (linear spring-dashpot,
Coulomb friction with a tangential spring, k_t = 0.2 k_n) and eq. (6)
(lubrication with roughness). Units are SI throughout.

Architecture (one file per concern):

- ``space.py``        periodic box, minimum image, safe norms
- ``particles.py``    particle state, parameters, effect switches
- ``contact.py``      per-contact kernels: coefficients, implicit normal impulse, friction
- ``lubrication.py``  eq. (6) coefficients and its path integral
- ``walls.py``        plane walls and particle-wall terms
- ``pairs.py``        all-pairs and cell-list neighbour lists (fixed capacity + overflow)
- ``terms.py``        the common term interface: ``TermOut``, ``StepContext``
- ``pair_terms.py``   particle-particle terms
- ``integrate.py``    the DEM step factory ``make_dem_step -> (init_fn, step_fn)``
- ``simulate.py``     substep scans and the host loop that reallocates on overflow
- ``diagnostics.py``  energies, momenta, overlaps
- ``from_scene.py``   DEM objects from a validated scene
"""

from .integrate import DEMState, make_dem_step
from .pairs import PairList, all_pairs_list, neighbor_list_spec
from .particles import DEMParams, Effects, Particles, make_particles
from .simulate import rollout_dem, run_substeps, substep_count
from .space import Space
from .terms import StepContext, TermOut
from .walls import Walls

__all__ = [
    "DEMParams",
    "DEMState",
    "Effects",
    "PairList",
    "Particles",
    "Space",
    "StepContext",
    "TermOut",
    "Walls",
    "all_pairs_list",
    "make_dem_step",
    "make_particles",
    "neighbor_list_spec",
    "rollout_dem",
    "run_substeps",
    "substep_count",
]

"""Validated, immutable scene descriptions (:mod:`.parts`, :mod:`.scene`)."""

from .parts import (
    BOUNDARY_TYPES,
    EFFECTS,
    Contact,
    Domain,
    Effects,
    Fluid,
    Gravity,
    Numerics,
    Particles,
    TimeControl,
    Wall,
)
from .scene import Scene

__all__ = [
    "BOUNDARY_TYPES",
    "EFFECTS",
    "Contact",
    "Domain",
    "Effects",
    "Fluid",
    "Gravity",
    "Numerics",
    "Particles",
    "Scene",
    "TimeControl",
    "Wall",
]

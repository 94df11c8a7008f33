"""Validated, immutable scene descriptions (see :mod:`.parts`)."""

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
    Scene,
    TimeControl,
    Wall,
)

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

"""Coupled IBM/DEM time stepping (Izard, Bonometti & Lacaze 2013, sec. 2.3)."""

from .rollout import make_trajectory
from .step import (
    MIN_DENSITY_RATIO,
    CoupledParams,
    CoupledState,
    make_coupled_step,
    sphere_volume,
)

__all__ = [
    "MIN_DENSITY_RATIO",
    "CoupledParams",
    "CoupledState",
    "make_coupled_step",
    "make_trajectory",
    "sphere_volume",
]

"""Fitting contact parameters to rebound data by gradient.

- :mod:`.transforms`: unconstrained parametrisations (``Positive``, ``Box``, ``LogBox``);
- :mod:`.optimize`: :func:`fit` (optax L-BFGS or Adam) and :class:`FitResult`;
- :mod:`.errors`: Gauss-Newton standard errors and correlations;
- :mod:`.data`: :func:`load_fit_data` (restitution points, trajectories, run files);
- :mod:`.tiers`: the registry of forward models that give the residuals;
- :mod:`.predict`: restitutions and misfits through a tier;
- :mod:`.residuals`: the residuals every tier shares;
- :mod:`.resolved`: the resolved IBM/DEM rebound as a tier;
- :mod:`.cli`: the ``ibmdem fit`` command.
"""

from .data import FitData, load_fit_data
from .optimize import FitResult, fit
from .predict import predict_misfit, predict_restitution
from .tiers import FIT_PARAMETERS, get_tier, register_tier
from .transforms import DEFAULT_TRANSFORMS, Box, LogBox, Positive

__all__ = [
    "DEFAULT_TRANSFORMS",
    "FIT_PARAMETERS",
    "Box",
    "LogBox",
    "FitData",
    "FitResult",
    "Positive",
    "fit",
    "get_tier",
    "load_fit_data",
    "predict_misfit",
    "predict_restitution",
    "register_tier",
]

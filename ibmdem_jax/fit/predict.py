"""Model predictions through the tiers, with the residuals' own definitions.

``predict_restitution(tier, p, stokes, theta)`` gives the experiment-defined
restitution (:mod:`ibmdem_jax.observables`) of case ``p`` at each Stokes
number St = rho_p u D / (9 mu) (u = ``release_velocity``; one member per
viscosity), the quantity a points fit matches. ``predict_misfit(tier, p,
data, theta)`` gives the trajectory residuals ``(gap_model - gap) / D``.
"""

from __future__ import annotations

import jax
import numpy as np

from .data import FitData
from .tiers import get_tier


def predict_restitution(tier: str, p: dict, stokes, theta: dict | None = None) -> np.ndarray:
    """(n,) restitutions at ``stokes`` with the fit parameters ``theta`` set."""
    st = np.asarray(stokes, float)
    blank = FitData("points", {"St": st, "e": np.zeros(st.shape)}, "prediction", "memory")
    theta = dict(theta or {})
    residuals, initial = get_tier(tier)(p, blank, tuple(theta) or ("e_max",))
    return np.asarray(jax.jit(residuals)({**initial, **theta}))


def predict_misfit(tier: str, p: dict, data, theta: dict | None = None) -> np.ndarray:
    """(n,) trajectory residuals of ``data`` with the fit parameters ``theta`` set."""
    theta = dict(theta or {})
    residuals, initial = get_tier(tier)(p, data, tuple(theta) or ("e_max",))
    return np.asarray(jax.jit(residuals)({**initial, **theta}))

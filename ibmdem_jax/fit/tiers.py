"""Registry of forward models ("tiers") that a fit can compare with data.

A tier is a factory

    factory(p: dict, data: FitData, names: tuple) -> (residuals, initial)

where ``p`` is the resolved ``rebound`` scene (``registry.get("rebound")
.resolve(...)``; keys in :mod:`ibmdem_jax.scenes.settling_params`), ``data``
the loaded :class:`~.data.FitData` and ``names`` the fit-parameter names to
fit. It returns ``residuals(theta) -> r`` (n,), a pure JAX function of a dict
of physical parameter values (the :func:`~.optimize.fit` contract: every key
of ``initial``, of which ``names`` are fitted and the rest held fixed) and
``initial``, the start values (normally :func:`initial_values` of ``p``).
The tier chooses the residual: e.g. ``(model - data) / scale`` per
trajectory sample, or per restitution point.

Tiers: ``"ode"`` (a one-dimensional ODE of the sphere's gap, diffrax),
``"axisymmetric"`` and ``"3d"`` (the resolved IBM/DEM scene in (r, z) or in
3D). Their modules register themselves on import (:data:`TIER_MODULES`,
imported on first use); :func:`register_tier` adds any other.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

#: Fit-parameter name -> (scene key of ``p``, unit, meaning).
FIT_PARAMETERS = {
    "t_c": ("t_c", "s", "contact time"),
    "e_max": ("e_max", "-", "dry restitution coefficient"),
    "eta": ("eta", "-", "roughness eta / R of the lubrication force, eq. (6)"),
    "lub_cutoff": ("lub_cutoff", "-", "lubrication cut-off distance / R"),
    "lub_separation": ("lub_separation", "-", "eq. (6) factor while the gap opens"),
    "mu": ("mu", "Pa s", "fluid dynamic viscosity"),
    "rho_p": ("rho_p", "kg/m^3", "sphere density"),
}

#: Tier name -> module that registers it on import.
TIER_MODULES = {
    "ode": "ibmdem_jax.ode.fit_tier",
    "axisymmetric": "ibmdem_jax.fit.resolved",
    "3d": "ibmdem_jax.fit.resolved",
}

Factory = Callable[..., tuple]
_REGISTRY: dict[str, Factory] = {}


def check_names(names) -> tuple:
    """``names`` as a tuple; ``ValueError`` for an unknown, repeated or missing name."""
    names = tuple(n.strip() for n in names)
    if not names or not all(names):
        raise ValueError(f"no parameter to fit; choose from {', '.join(FIT_PARAMETERS)}")
    for n in names:
        if n not in FIT_PARAMETERS:
            raise ValueError(
                f"unknown fit parameter {n!r}; choose from {', '.join(FIT_PARAMETERS)}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"fit parameters {', '.join(names)} repeat a name")
    return names


def initial_values(p: dict, names) -> dict:
    """Start values ``{name: float(p[scene key])}`` of fit parameters ``names``."""
    return {n: float(p[FIT_PARAMETERS[n][0]]) for n in check_names(names)}


def with_values(p: dict, theta: dict) -> dict:
    """The scene ``p`` with fit-parameter values ``theta`` set at their scene keys."""
    out = dict(p)
    for n, v in theta.items():
        out[FIT_PARAMETERS[n][0]] = v
    return out


def register_tier(name: str, factory: Factory) -> Factory:
    """Register ``factory`` (module doc) as tier ``name``; returns it."""
    _REGISTRY[name] = factory
    return factory


def tier_names() -> tuple:
    """Every known tier name (registered or importable)."""
    return tuple(sorted(set(_REGISTRY) | set(TIER_MODULES)))


def get_tier(name: str) -> Factory:
    """The factory of tier ``name``, importing its module on first use.

    ``ValueError`` for an unknown name (listing the known ones) or a tier
    whose module (or one of its dependencies) is not installed.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
    module = TIER_MODULES.get(name)
    if module is None:
        raise ValueError(f"tier = {name!r} is not allowed; choose one of {list(tier_names())}")
    try:
        importlib.import_module(module)
    except ModuleNotFoundError as err:
        raise ValueError(
            f"tier {name!r} is not available: its module {module} cannot be imported "
            f"(no module named {err.name!r})"
        ) from None
    if name not in _REGISTRY:
        raise ValueError(f"tier {name!r} is not available: {module} did not register it")
    return _REGISTRY[name]

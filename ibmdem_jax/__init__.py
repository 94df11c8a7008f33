"""ibmdem_jax: a differentiable IBM/DEM simulator of grains in a viscous fluid.

Reproduces and extends Izard, Bonometti & Lacaze (2013), "Couplage IBM/DEM pour
la modélisation des milieux granulaires dans un fluide" (CFM 2013):

- ``ibmdem_jax.run``, ``sweep``, ``load``, ``scenes``: the Python API
  (:mod:`ibmdem_jax.api`), ``import ibmdem_jax as ib; r = ib.run("rebound")``;
- ``ibmdem_jax.fluid``: staggered-grid incompressible Navier-Stokes with a
  projection method (FFT/DCT or CG pressure solve);
- ``ibmdem_jax.dem``: discrete-element contacts (spring-dashpot, Coulomb
  friction, lubrication with roughness);
- ``ibmdem_jax.scene``: validated, immutable scene descriptions;
- ``ibmdem_jax.scenes``: the runnable scenes behind the ``ibmdem`` CLI.

``import ibmdem_jax`` itself is cheap: the API (and JAX) load on first use.
"""

__version__ = "0.1.0"

#: The public API, loaded from :mod:`ibmdem_jax.api` on first access.
_API = (
    "run",
    "sweep",
    "load",
    "resume",
    "scenes",
    "Result",
    "SweepResult",
    "SceneInfo",
    "ParamInfo",
)

__all__ = list(_API)


def __getattr__(name):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'ibmdem_jax' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_API))

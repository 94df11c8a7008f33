"""Direct-forcing models: the weight ``beta`` of the immersed-boundary forcing
``f = beta (u_p - u~)/dt`` and the indicator it weighs (:mod:`ibmdem_jax.ibm`).

Each is a small ``eqx.Module`` with static fields (changing one recompiles),
picked by the caller like the other coupling strategies (:mod:`.models`):

- :class:`PaperForcing`: ``beta = alpha`` (Izard et al. 2013, sec. 2.1);
- :class:`PenalisedForcing`: ``beta = 1 - exp(-kappa alpha/(1 - alpha))``,
  the exactly integrated penalisation of :mod:`ibmdem_jax.ibm.forcing`.

Both carry the indicator's half-width ``width`` in cells
(:mod:`ibmdem_jax.ibm.volume`), calibrated with C0 on the Stokes drag of a
periodic array (``ibm.forcing``).
"""

from __future__ import annotations

import abc

import equinox as eqx

from ..core.validate import check_range
from ..ibm.forcing import PENALTY_C0, penalty_kappa
from ..ibm.volume import DEFAULT_WIDTH


class ForcingModel(eqx.Module):
    """Direct-forcing weight (abstract): :meth:`kappa` gives the per-particle
    penalisation numbers, or None for the paper's ``beta = alpha``.

    ``width``: the indicator's half-width in cells (``ibm.volume``; static,
    changing it recompiles). The step needs ``D/dx >= 4 width``.
    """

    width: eqx.AbstractVar[float]

    def __check_init__(self):
        check_range("indicator_width", self.width, 0.25, 2.5)

    @abc.abstractmethod
    def kappa(self, grid, dt, nu, particles):
        """(N,) penalisation numbers or None."""


class PaperForcing(ForcingModel):
    """``beta = alpha`` (Izard et al. 2013, sec. 2.1)."""

    width: float = eqx.field(static=True, default=DEFAULT_WIDTH)

    def kappa(self, grid, dt, nu, particles):
        return None


class PenalisedForcing(ForcingModel):
    """``beta = 1 - exp(-kappa alpha/(1 - alpha))`` with
    ``kappa = dt (nu/h^2 + a (|V| + R|Omega|)/h) / c0`` (``ibm.forcing``);
    ``a`` = ``advective`` weighs the rate that follows the particle's speed
    (1: the default; 0: the viscous rate alone)."""

    c0: float = eqx.field(static=True, default=PENALTY_C0)
    width: float = eqx.field(static=True, default=DEFAULT_WIDTH)
    advective: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        check_range("penalty_c0", self.c0, 0.0, None, lo_open=True)
        check_range("penalty_advective", self.advective, 0.0, 10.0)

    def kappa(self, grid, dt, nu, particles):
        p = particles
        return penalty_kappa(grid, dt, nu, p.vel, p.omega, p.radius, self.c0, self.advective)


FORCING = {"penalised": PenalisedForcing, "paper": PaperForcing}


def forcing_model(
    name: str, width: float = DEFAULT_WIDTH, c0: float = PENALTY_C0, advective: float = 1.0
) -> ForcingModel:
    """The model for a scene parameter string (``'penalised'`` or ``'paper'``),
    with the indicator half-width ``width`` [cells] and (penalised) ``c0`` and
    ``advective``."""
    if name not in FORCING:
        raise ValueError(f"forcing = {name!r}; choose one of {sorted(FORCING)}")
    if name == "paper":
        return PaperForcing(width=float(width))
    return PenalisedForcing(c0=float(c0), width=float(width), advective=float(advective))


__all__ = ["FORCING", "ForcingModel", "PaperForcing", "PenalisedForcing", "forcing_model"]

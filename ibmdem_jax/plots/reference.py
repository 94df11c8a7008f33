"""Which packaged experiment a run reproduces, and that experiment aligned in time.

A run matches a Gondret, Lance & Petit (2002) case
(:data:`ibmdem_jax.data.GONDRET_CASES`, set up by
``ibmdem_jax.jobs.rebound_sweep.case_params``) when its sphere (diameter D,
density rho_p = 7800 kg/m^3, steel) and liquid (density rho_f, viscosity mu)
agree with the case's within :data:`RTOL` (relative). The impact speed is
not matched: the run's own approach sets it and the figure shows both.

Time alignment (as :mod:`ibmdem_jax.fit.residuals` and
:func:`ibmdem_jax.observables.trajectory_misfit` do): the simulation is
shifted by its own contact instant t* (``metrics["t_contact"]``, read off the
trajectory by :func:`ibmdem_jax.observables.measure`), the record by the
measured contact instant where it holds the approach, else by its own origin
(the digitised files put t = 0 at the first contact; the St = 27 record
starts after it): :func:`ibmdem_jax.fit.residuals.data_times`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..data import GONDRET_CASES, RHO_STEEL, load_gondret
from .style import number

#: Relative tolerance on D, rho_p, rho_f and mu for a run to match a case.
RTOL = 0.02


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One measured trajectory, aligned at its contact instant.

    Attributes: ``st`` (the case's Stokes number), ``t`` (N,) [s] relative
    to the measured contact, ``gap`` (N,) [m], ``velocity`` (N,) [m/s] (the
    vertical velocity d gap / dt, central differences of the record,
    positive up), ``label`` (a legend entry naming the source).
    """

    st: int
    t: np.ndarray
    gap: np.ndarray
    velocity: np.ndarray
    label: str


def _close(a, b, rtol: float) -> bool:
    a = number(a)
    return bool(np.isfinite(a) and abs(a - b) <= rtol * abs(b))


def match_gondret(params: dict, rtol: float = RTOL) -> int | None:
    """The Stokes number of the Gondret case whose sphere and liquid match
    ``params`` (module doc), or None."""
    for st, case in GONDRET_CASES.items():
        wanted = {
            "diameter": case["diameter"],
            "rho_p": RHO_STEEL,
            "rho_f": case["rho_f"],
            "mu": case["mu"],
        }
        if all(k in params and _close(params[k], v, rtol) for k, v in wanted.items()):
            return st
    return None


def gondret_experiment(st: int) -> Experiment:
    """The digitised Gondret trajectory of case ``st`` aligned at its
    contact (module doc). ``ValueError`` for a case without a digitised
    trajectory, ``FileNotFoundError`` (naming the file) when the packaged
    file is missing."""
    from ..fit.residuals import data_times

    t, gap = load_gondret(st)
    t_rel = data_times({"t": t, "gap": gap})
    velocity = np.gradient(gap, t)
    label = f"Gondret et al. 2002, St = {st} (digitised, 500 frames/s)"
    return Experiment(st=st, t=t_rel, gap=gap, velocity=velocity, label=label)


def describe_match(params: dict) -> tuple[Experiment | None, str]:
    """``(experiment or None, caption text)``: the matched experiment and the
    words the caption uses for it, saying so when no experiment matches or
    the matched case has no digitised trajectory."""
    st = match_gondret(params)
    if st is None:
        names = ", ".join(str(s) for s in GONDRET_CASES)
        return None, (
            "no matching experiment (sphere and liquid match none of the Gondret et al. "
            f"2002 cases St = {names} within {RTOL:.0%})"
        )
    if GONDRET_CASES[st]["file"] is None:
        return None, (
            f"matches the Gondret et al. 2002 case St = {st}, whose trajectory is not "
            "packaged: no measured points drawn"
        )
    return gondret_experiment(st), f"against Gondret et al. 2002, St = {st}"

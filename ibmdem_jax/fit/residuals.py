"""Residuals of a forward model against fit data, shared by every tier.

A tier supplies ``trajectory(theta) -> (t, gap)`` (a pure JAX function of
the physical parameters ``theta``; ``t`` (T,) [s], ``gap`` (T,) [m]) and,
for restitution points, a batched ``restitutions(theta, stokes) -> e`` (n,).
The residuals compare like with like:

- a trajectory: ``(gap_model(t_i + t*_model) - gap_i) / D`` at every measured
  time (:func:`ibmdem_jax.observables.trajectory_misfit`), the model aligned
  at its own contact instant ``t*`` and the data at theirs: the measured
  contact instant when the record holds the approach (three samples or more
  before the contact), else the record's own origin (the digitised Gondret
  files put t = 0 at the first contact; the St = 27 record starts after it);
- restitution points: ``e_model(St_i) - e_i``, both read off a trajectory
  (:func:`ibmdem_jax.observables.rebound_observables`).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..observables import measure, rebound_observables, trajectory_misfit


def data_times(data) -> np.ndarray:
    """Measured times relative to the measured contact (module doc)."""
    t, gap = np.asarray(data["t"]), np.asarray(data["gap"])
    m = measure(t, gap)
    if m["n_approach"] >= 3 and np.isfinite(m["t_contact"]):
        return t - m["t_contact"]
    return t


def fit_window(data, t_max: float | None):
    """The trajectory data up to ``t_max`` [s] after the measured contact
    (all of it for None); ``ValueError`` if fewer than 3 samples remain."""
    if t_max is None or data.kind != "trajectory":
        return data
    import dataclasses

    keep = data_times(data) <= float(t_max)
    if keep.sum() < 3:
        raise ValueError(f"t_max = {t_max!r} s keeps {int(keep.sum())} samples; allowed >= 3")
    arrays = {k: np.asarray(v)[keep] for k, v in data.arrays.items()}
    return dataclasses.replace(data, arrays=arrays)


def covering_t_end(p: dict, data, margin: float = 5e-3) -> float:
    """A ``t_end`` [s] for the case ``p`` that covers the measured trajectory:
    the release-to-contact time at the release speed (``(release_height - R)
    / release_velocity``, the prescribed approach included) plus the data's
    span after contact plus ``margin``; never below ``p['t_end']``."""
    if data.kind != "trajectory":
        return float(p["t_end"])
    drop = float(p["release_height"]) - 0.5 * float(p["diameter"])
    v = max(float(p["release_velocity"]), 1e-9)
    return max(float(p["t_end"]), drop / v + float(data_times(data).max()) + margin)


def trajectory_residuals(trajectory, data, diameter: float, t_start: float = -np.inf):
    """``residuals(theta) -> (n,)`` for trajectory data (module doc).

    ``t_start`` [s]: the model's contact is searched after it (the release)."""
    t_data = jnp.asarray(data_times(data))
    gap_data = jnp.asarray(np.asarray(data["gap"]))

    def residuals(theta):
        t, gap = trajectory(theta)
        tc = rebound_observables(t, gap, t_start=t_start)["t_contact"]
        return trajectory_misfit(t, gap, tc, t_data, gap_data, scale=diameter)

    return residuals


def restitution_of(t, gap, t_start=-np.inf):
    """The experiment-defined restitution of one trajectory (0 when it is
    undefined: no rebound window)."""
    e = rebound_observables(t, gap, t_start=t_start)["restitution"]
    return jnp.where(jnp.isfinite(e), e, 0.0)


def points_residuals(restitutions, data):
    """``residuals(theta) -> (n,)`` for (St, e) points: ``restitutions(theta,
    stokes) -> (n,)`` gives the model's restitution at each Stokes number."""
    st = jnp.asarray(np.asarray(data["St"]))
    e = jnp.asarray(np.asarray(data["e"]))

    def residuals(theta):
        return restitutions(theta, st) - e

    return residuals

"""A toy forward model for the fitting tests: the spring-dashpot contact.

A sphere of radius ``R`` touching the wall at ``t = 0`` with speed ``V0``
under the linear spring-dashpot of Izard et al. (2013, sec. 2.2), whose
half-period is ``t_c`` and whose velocity ratio over it is ``e_max``:

    gap(t) = R eta + (V0 / w) exp(-g t) sin(w t),  w = pi / t_c,  g = -ln(e_max) / t_c

(``R eta``: the roughness height where the contact starts). A smooth, pure
JAX function of ``(t_c, e_max, eta)`` whose three parameters the samples
of ``t`` in ``[0, 3 t_c]`` determine independently (amplitude, frequency,
decay and offset).
"""

import types

import jax.numpy as jnp
import numpy as np
import pytest

R = 1e-3  # m
V0 = 0.5  # m/s
TRUE = {"t_c": 1e-4, "e_max": 0.8, "eta": 6e-4}
#: 30 % off the truth (e_max 30 % below, the others 30 % above).
START = {"t_c": 1.3 * TRUE["t_c"], "e_max": 0.7 * TRUE["e_max"], "eta": 1.3 * TRUE["eta"]}


def oscillator(t, theta):
    """Toy gap(t) [m] (module doc); ``t`` (n,) [s], ``theta`` name -> value."""
    w = jnp.pi / theta["t_c"]
    g = -jnp.log(theta["e_max"]) / theta["t_c"]
    return R * theta["eta"] + V0 / w * jnp.exp(-g * t) * jnp.sin(w * t)


def toy_samples(n=60, theta=None):
    """``(t, gap)`` numpy arrays of the toy model at ``theta`` (default TRUE)."""
    t = np.linspace(0.0, 3e-4, n)
    return t, np.asarray(oscillator(jnp.asarray(t), theta or TRUE))


def toy_tier(p, data, names):
    """Tier factory of the toy model: residuals per trajectory sample,
    scaled by the largest measured gap (dimensionless)."""
    from ibmdem_jax.fit.tiers import initial_values

    if data.kind != "trajectory":
        raise ValueError(f"toy tier fits a trajectory, not {data.kind}")
    t, gap = jnp.asarray(data["t"]), jnp.asarray(data["gap"])
    scale = float(np.max(np.abs(data["gap"])))

    def residuals(theta):
        return (oscillator(t, theta) - gap) / scale

    return residuals, initial_values(p, ("t_c", "e_max", "eta"))


def toy_residuals(theta=None):
    """Residuals of the toy model against its own samples at ``theta``, scaled
    by the largest gap."""
    t, gap = toy_samples(theta=theta)
    t, gap, scale = jnp.asarray(t), jnp.asarray(gap), float(np.max(gap))
    return lambda th: (oscillator(t, th) - gap) / scale


@pytest.fixture(scope="session")
def toy():
    """The toy model's names (tests cannot import conftest under importlib mode)."""
    return types.SimpleNamespace(
        R=R,
        TRUE=TRUE,
        START=START,
        oscillator=oscillator,
        samples=toy_samples,
        residuals=toy_residuals,
        tier=toy_tier,
    )


@pytest.fixture
def toy_trajectory_file(tmp_path):
    """A comma-separated ``t,gap`` file (no header) of the toy model at TRUE."""
    t, gap = toy_samples()
    path = tmp_path / "toy.dat"
    np.savetxt(path, np.column_stack([t, gap]), delimiter=",")
    return path

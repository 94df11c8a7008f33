"""Gradients through whole coupled rebounds (approach, impact, rebound) against
central finite differences, float64.

Set-up: a 3 mm steel sphere in oil (mu = 0.02 Pa s, St ~ 75) moved at
0.585 m/s over 0.5 D, released 1 D above the wall, run 25 ms (contact at
~8 ms, apex ~1 mm at ~15 ms), coarse grids (D/dx 6-8, 100-130 steps, 40-60
DEM substeps each). Outputs: the experiment-defined restitution, the first
apex and a trajectory misfit against a reference trajectory
(:mod:`ibmdem_jax.observables`); parameters: e_max, eta/R, t_c, mu.

Finite-difference step: central differences with relative step 1e-5. The
truncation error is O(h^2 f''') ~ 1e-10 relative and the round-off
O(eps f / h) ~ 1e-11; measured on these runs the AD/FD discrepancy is
1e-9..3e-7 at 1e-5 (and grows to 1e-6 at 1e-6 from round-off), so the
tolerance 1e-4 (relative) leaves two orders of margin. The observables are
piecewise smooth (sample indices are locally constant) and the DEM contact
is a piecewise-smooth function of the parameters (the substep at which F_n
reaches zero changes in steps ~1/20 of the contact); a step of 1e-5 lies
inside one smooth piece.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.core.adjoint import DirectAdjoint
from ibmdem_jax.fit.resolved import rebound_forward
from ibmdem_jax.observables import apex, rebound_observables, trajectory_misfit
from ibmdem_jax.scenes import registry

D = 3e-3
NAMES = ("e_max", "eta", "t_c", "mu")
X0 = np.array([0.97, 4e-4, 1e-4, 0.02])
FD_REL = 1e-5


def case_params(geom: str, resolution: int, **extra) -> dict:
    """The resolved rebound parameters of the module doc (also used by
    ``benchmarks/gradient.py``)."""
    box = (3 * D, 5 * D) if geom == "2d" else (3 * D, 3 * D, 5 * D)
    if geom == "axisymmetric":
        extra = dict(extra, geometry="axisymmetric")
    return registry.get("rebound").resolve(
        diameter=D,
        rho_p=7800.0,
        rho_f=935.0,
        mu=0.02,
        box=box,
        lateral="wall",
        release_height=D / 2 + 1.5 * D,
        release_velocity=0.585,
        approach_length=0.5 * D,
        resolution=resolution,
        t_end=0.025,
        **extra,
    )


def misfit_reference(forward, sim):
    """``(t_ref, g_ref)``: a reference 2 % off the model, its times relative to
    its contact, inside the simulated span (from the release) and sampled
    between the model's time levels (linear interpolation has a kink at each
    level, where the one-sided AD slope and the central FD differ). Also used
    by ``benchmarks/gradient.py``."""
    t_start = sim.n_pre * sim.dt
    ref = forward({})
    keep = slice(sim.n_pre + 2, -8, 4)
    t_ref = np.asarray(ref["t"])[keep] + 0.37 * sim.dt
    g_ref = 1.02 * np.interp(t_ref, np.asarray(ref["t"]), np.asarray(ref["gap"]))
    tc_ref = float(rebound_observables(ref["t"], ref["gap"], t_start=t_start)["t_contact"])
    return t_ref - tc_ref, g_ref


def _case(geom: str, resolution: int, adjoint=None):
    p = case_params(geom, resolution)
    forward, sim = rebound_forward(p, adjoint=adjoint)
    t_start = sim.n_pre * sim.dt
    t_ref, g_ref = misfit_reference(forward, sim)

    def outputs(x):
        s = forward(dict(zip(NAMES, x)))
        o = rebound_observables(s["t"], s["gap"], t_start=t_start)
        top = apex(s["t"], s["gap"], o["t_contact"])
        r = trajectory_misfit(s["t"], s["gap"], o["t_contact"], t_ref, g_ref, scale=D)
        return jnp.stack([o["restitution"], top / D, 0.5 * jnp.sum(r**2)])

    return outputs, sim


def _check_against_fd(outputs, x0, rel=FD_REL):
    f = jax.jit(outputs)
    jac = np.asarray(jax.jit(jax.jacrev(outputs))(jnp.asarray(x0)))
    y = np.asarray(f(jnp.asarray(x0)))
    assert np.all(np.isfinite(y)) and 0.2 < y[0] < 1.0  # rebounded
    for i in range(len(x0)):
        h = np.broadcast_to(rel, x0.shape)[i] * x0[i]
        e = np.zeros(len(x0))
        e[i] = h
        fd = (np.asarray(f(jnp.asarray(x0 + e))) - np.asarray(f(jnp.asarray(x0 - e)))) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-4, atol=1e-12, err_msg=f"d/d{i}")
    return jac


@pytest.mark.parametrize(
    "geom,res",
    [
        pytest.param("2d", 8, marks=pytest.mark.stress),
        pytest.param("axisymmetric", 8, marks=pytest.mark.slow),
    ],
)
def test_gradients_match_finite_differences(geom, res):
    outputs, sim = _case(geom, res)
    assert sim.n_steps >= 120 and sim.n_sub >= 20
    jac = _check_against_fd(outputs, X0)
    assert jac[0, 0] > 0  # a more elastic contact restitutes more


@pytest.mark.stress
def test_gradients_match_finite_differences_3d():
    outputs, _ = _case("3d", 6)
    _check_against_fd(outputs, X0)


@pytest.mark.slow
def test_forward_mode_matches_reverse_mode():
    """``jax.jvp`` (DirectAdjoint: the checkpointed scan is reverse-only)
    equals the reverse-mode Jacobian along a direction, to round-off."""
    outputs, _ = _case("axisymmetric", 6, adjoint=DirectAdjoint())
    x0 = jnp.asarray(X0)
    v = jnp.asarray([0.01, 1e-5, 1e-6, 1e-4])
    _, tangent = jax.jit(lambda x, v: jax.jvp(outputs, (x,), (v,)))(x0, v)
    jac = jax.jit(jax.jacrev(outputs))(x0)
    np.testing.assert_allclose(np.asarray(tangent), np.asarray(jac @ v), rtol=1e-9)


@pytest.mark.slow
def test_gradients_wrt_the_other_leaves_and_the_initial_state():
    """The same check for lub_cutoff, lub_separation (at 0.5, where eq. (6)
    acts on separation too), rho_p and the sphere's initial (prescribed)
    speed, a leaf of the initial state; axisymmetric, D/dx = 6. The speed
    sets the impact speed, and with it where F_n = 0 falls among the fixed
    DEM substeps: the restitution has kinks ~1e-5 apart in relative speed
    here (measured: central FD gives -7.8 at a relative step of 1e-4, -11.6
    at 1e-5 and -21.37 at 1e-6, AD -21.37), so its step is 1e-6, inside
    one smooth piece (round-off eps/h ~ 1e-10)."""
    import equinox as eqx

    p = case_params("axisymmetric", 6, lub_separation=0.5)
    forward, sim = rebound_forward(p)
    t_start = sim.n_pre * sim.dt
    names = ("lub_cutoff", "lub_separation", "rho_p")

    def outputs(x):
        state = eqx.tree_at(
            lambda s: s.dem.particles.vel, sim.state, sim.state.dem.particles.vel * x[3]
        )
        s = forward(dict(zip(names, x[:3])), state)
        o = rebound_observables(s["t"], s["gap"], t_start=t_start)
        return jnp.stack([o["restitution"], apex(s["t"], s["gap"], o["t_contact"]) / D])

    _check_against_fd(outputs, np.array([0.5, 0.5, 7800.0, 1.0]), rel=[FD_REL] * 3 + [1e-6])

"""The rebound scene on the ODE tier: series shaped like the resolved run's, honest extrema."""

import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.ode import OdeParams, first_rebound, ode_params_from_scene, ode_solve
from ibmdem_jax.ode.scene import resolved_time_axis, simulate_ode
from ibmdem_jax.scenes.rebound import PARAMS, rebound_metrics

DEFAULTS = {prm.name: prm.default for prm in PARAMS}  # Gondret St = 27


@pytest.fixture(scope="module")
def run():
    return simulate_ode(DEFAULTS)


def test_series_has_the_resolved_keys_and_shapes(run):
    series, info = run
    T = info["n_steps"]
    # keys and shapes of scenes.settling.observe for one sphere in 3D
    shapes = {
        "t": (T,),
        "position": (T, 3),
        "velocity": (T, 3),
        "omega": (T, 3),
        "gap": (T,),
        "force": (T, 3),
        "vz_min": (T,),
        "vz_max": (T,),
    }
    assert {k: v.shape for k, v in series.items()} == shapes
    dt, n_steps, n_pre = resolved_time_axis(DEFAULTS)
    assert (info["dt"], info["n_steps"], info["n_pre"]) == (dt, n_steps, n_pre)
    np.testing.assert_allclose(series["t"], dt * np.arange(1, T + 1), rtol=1e-12)
    # centre height = gap + R; x, y at the box centre; no rotation
    R = DEFAULTS["diameter"] / 2
    np.testing.assert_allclose(series["position"][:, 2], series["gap"] + R, rtol=1e-12)
    np.testing.assert_allclose(series["position"][:, :2], 12e-3, rtol=0.05)
    assert not np.any(series["omega"])


def test_approach_release_and_extrema(run):
    series, info = run
    u, n_pre = DEFAULTS["release_velocity"], info["n_pre"]
    w = series["velocity"][:, 2]
    # prescribed approach at -u, then free from the release point
    assert np.all(w[:n_pre] == -u)
    assert info["t_release"] == pytest.approx(n_pre * info["dt"])
    # the extrema bracket the samples, and see the contact (t_c << dt) inside an interval
    assert np.all(series["vz_min"] <= w + 1e-15) and np.all(series["vz_max"] >= w - 1e-15)
    m = rebound_metrics(series, DEFAULTS, n_pre)
    assert m["rebounded"] and 0.0 < m["restitution"] < DEFAULTS["e_max"]
    k = int(np.argmax(series["vz_max"]))
    # lift-off between two samples: the peak exceeds both (the sphere decelerates by
    # ~(g' + drag/m) dt = 3e-3 m/s from the lift-off to the next sample)
    assert series["vz_max"][k] > max(w[k], w[k - 1]) + 1e-3 and w[k - 1] < 0


def test_interval_extrema_match_the_located_events():
    # the largest upward speed is reached in the contact, just before the dashpot
    # clips; the Hermite extrema of the steps must find it (it lies between the
    # located clip state and the lift-off state, within (g + drag) t_c / 1000), and
    # the apex found from the steps must equal the located apex (w = 0)
    prm = ode_params_from_scene(DEFAULTS)
    ts = jnp.linspace(0.0, 0.05, 26)
    sol = ode_solve(prm, 0.012, -0.518, ts, extrema=True, until="apex", n_phases=10)
    used = np.asarray(sol.phase_t1 > sol.phase_t0)
    ov = np.asarray(sol.phase_overlap) & used
    lift = np.nonzero(
        ~np.asarray(sol.phase_overlap) & used & (np.arange(len(used)) > np.argmax(ov))
    )
    w_lift = float(sol.phase_w0[lift[0][0]])
    w_top = float(np.nanmax(np.asarray(sol.w_max)))  # NaN after the stop
    assert w_lift <= w_top < w_lift * (1 + 1e-4)
    apex = first_rebound(sol)[3]
    assert float(apex) == pytest.approx(float(sol.z_final), rel=1e-10)


def test_params_from_scene_and_validation():
    prm = ode_params_from_scene(DEFAULTS)
    assert float(prm.eta_over_r) == DEFAULTS["eta"]
    assert float(prm.lub_cutoff_ratio) == DEFAULTS["lub_cutoff"]
    assert float(prm.c_m) == DEFAULTS["added_mass"]
    with pytest.raises(ValueError, match=r"e_max = 1\.5 .*allowed \(0, 1\]"):
        OdeParams(e_max=1.5)
    with pytest.raises(ValueError, match="lub_separation"):
        OdeParams(lub_separation=-0.1)
    with pytest.raises(ValueError, match="until"):
        ode_solve(prm, 0.01, -0.5, jnp.array([0.01]), until="never")

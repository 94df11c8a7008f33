"""The ODE tier as a fit tier (:mod:`ibmdem_jax.fit.tiers`).

The case ``p`` (the rebound scene's parameters) runs as in
:func:`.scene.simulate_ode`: free from the release point (after the
prescribed approach, at ``release_velocity``), sampled at the resolved run's
outer step, ``t_end`` extended to cover the data. Residuals as every tier's
(:mod:`ibmdem_jax.fit.residuals`): a trajectory misfit, or the
experiment-defined restitution at each Stokes number of a points file (one
member per viscosity, solved in turn with ``lax.map``). The fitted names map onto
:class:`.params.OdeParams` leaves (:data:`FIELDS`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .params import ode_params_from_scene
from .scene import max_steps_for, resolved_time_axis
from .solve import ode_trajectory

#: Fit-parameter name -> OdeParams field.
FIELDS = {
    "e_max": "e_max",
    "t_c": "t_c",
    "eta": "eta_over_r",
    "lub_cutoff": "lub_cutoff_ratio",
    "lub_separation": "lub_separation",
    "mu": "mu",
    "rho_p": "rho_p",
}


def with_theta(prm, theta: dict):
    """``prm`` with the OdeParams leaves named by the fit names in ``theta``."""
    for name, value in theta.items():
        field = FIELDS[name]
        prm = eqx.tree_at(lambda q, f=field: getattr(q, f), prm, jnp.asarray(value, float))
    return prm


def ode_case(p: dict):
    """``(prm, z0, w0, t0, ts)``: the free run of case ``p`` (module doc)."""
    dt, n_steps, n_pre = resolved_time_axis(p)
    R, u = 0.5 * p["diameter"], float(p["release_velocity"])
    t0 = n_pre * dt
    z0 = p["release_height"] - R - u * t0
    ts = dt * np.arange(n_pre + 1, n_steps + 1)
    return ode_params_from_scene(p), z0, -u, t0, ts


def _factory(p: dict, data, names: tuple):
    from ..fit.residuals import (
        covering_t_end,
        points_residuals,
        restitution_of,
        trajectory_residuals,
    )
    from ..fit.tiers import initial_values

    bad = sorted(set(names) - set(FIELDS))
    if bad:
        raise ValueError(f"tier 'ode' cannot fit {bad}; it takes {sorted(FIELDS)}")
    p = dict(p, t_end=covering_t_end(p, data))
    initial = initial_values(p, names)
    with jax.enable_x64(True):
        prm0, z0, w0, t0, ts = ode_case(p)
    # 4x the scene run's budget: a fit may visit thin films (small eta), which stiffen the ODE
    opts = dict(t0=t0, max_steps=4 * max_steps_for(p["t_end"], p["t_c"]))
    ts = jnp.asarray(ts, jnp.float64)
    if data.kind == "trajectory":

        def trajectory(theta):
            gap, _ = ode_trajectory(with_theta(prm0, theta), z0, w0, ts, **opts)
            return ts, gap

        return trajectory_residuals(trajectory, data, p["diameter"], t0), initial
    rho_v_d = p["rho_p"] * p["release_velocity"] * p["diameter"] / 9.0

    def restitutions(theta, stokes):
        def one(mu):
            gap, _ = ode_trajectory(with_theta(prm0, dict(theta, mu=mu)), z0, w0, ts, **opts)
            return restitution_of(ts, gap, t0)

        # one member after the other: each solve keeps its own adaptive steps
        return jax.lax.map(one, rho_v_d / stokes)

    return points_residuals(restitutions, data), initial


def _register():
    from ..fit.tiers import register_tier

    register_tier("ode", _factory)


_register()

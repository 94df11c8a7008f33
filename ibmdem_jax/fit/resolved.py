"""The resolved IBM/DEM rebound as a differentiable forward model.

``rebound_forward(p)`` builds the ``rebound`` scene of the resolved
parameters ``p`` (``geometry = '3d'`` or ``'axisymmetric'``, or a 2-entry box
for 2D) once, and returns ``forward(theta) -> series``: the whole run
(prescribed approach, impact, rebound) as a pure function of the parameters
named in ``theta`` (:data:`LEAVES`), through
:func:`ibmdem_jax.coupling.make_trajectory` with the caller's adjoint.
``series`` holds the one-sphere observations of
:func:`ibmdem_jax.scenes.settling.observe` (t, gap, velocity, ...), stacked
over the steps.

Static (set from ``p``, changing them recompiles): the grid, dt, the step
counts and the DEM substep count, which is chosen from the starting t_c
(``steps_per_tc`` substeps per t_c); a fitted t_c then changes the contact
stiffness and damping (leaves) while the substep length stays fixed, so t_c
should stay within a factor ~2 of its start for the contact to stay
resolved.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..coupling.assemble import make_simulation
from ..coupling.rollout import make_trajectory

#: Fit-parameter name -> the CoupledParams leaf it sets (eta is eta/R).
LEAVES = {
    "e_max": lambda q: q.dem.e_max,
    "t_c": lambda q: q.dem.t_c,
    "eta": lambda q: q.dem.eta_over_r,
    "lub_cutoff": lambda q: q.dem.lub_cutoff_ratio,
    "lub_separation": lambda q: q.dem.lub_separation,
    "mu": lambda q: q.fluid.mu,
    "rho_f": lambda q: q.fluid.rho,
    "rho_p": lambda q: q.rho_p,
}


def set_leaves(params, theta: dict):
    """``params`` (CoupledParams) with the leaves named in ``theta`` replaced."""
    unknown = sorted(set(theta) - set(LEAVES))
    if unknown:
        raise ValueError(f"unknown parameters {unknown}; allowed {sorted(LEAVES)}")
    for name, value in theta.items():
        old = LEAVES[name](params)
        new = jnp.broadcast_to(jnp.asarray(value, old.dtype), old.shape)
        params = eqx.tree_at(LEAVES[name], params, new)
    return params


def rebound_forward(p: dict, *, adjoint=None):
    """``(forward, sim)``: ``forward(theta, state=None) -> series`` (module doc)."""
    from ..scenes import registry
    from ..scenes.settling import observe

    spec = registry.get("rebound")
    sim = make_simulation(spec.build(p))
    trajectory = make_trajectory(sim, observe, adjoint)

    def forward(theta: dict, state=None):
        return trajectory(set_leaves(sim.params, theta), state)[1]

    return forward, sim


def _tier(geometry: str):
    def factory(p: dict, data, names: tuple):
        from .residuals import (
            covering_t_end,
            points_residuals,
            restitution_of,
            trajectory_residuals,
        )
        from .tiers import initial_values

        p = dict(p, geometry=geometry, t_end=covering_t_end(p, data))
        bad = sorted(set(names) - set(LEAVES))
        if bad:
            raise ValueError(f"tier {geometry!r} cannot fit {bad}; it takes {sorted(LEAVES)}")
        initial = initial_values(p, names)
        if data.kind == "trajectory":
            forward, sim = rebound_forward(p)
            t_release = sim.n_pre * sim.dt

            def trajectory(theta):
                s = forward(theta)
                return s["t"], s["gap"]

            return trajectory_residuals(trajectory, data, p["diameter"], t_release), initial
        # points: one member per Stokes number (viscosity), the sim built at the
        # most viscous member so that its dt and substeps serve every member
        st = np.asarray(data["St"], float)
        rho_v_d = p["rho_p"] * p["release_velocity"] * p["diameter"] / 9.0
        forward, sim = rebound_forward(dict(p, mu=float(rho_v_d / st.min())))
        t_release = sim.n_pre * sim.dt

        def restitutions(theta, stokes):
            def one(mu):
                s = forward(dict(theta, mu=mu))
                return restitution_of(s["t"], s["gap"], t_release)

            return jax.vmap(one)(rho_v_d / stokes)

        return points_residuals(restitutions, data), initial

    return factory


def _register():
    from .tiers import register_tier

    register_tier("axisymmetric", _tier("axisymmetric"))
    register_tier("3d", _tier("3d"))


_register()

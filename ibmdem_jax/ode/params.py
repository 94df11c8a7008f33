"""Parameters of the ODE tier (:mod:`ibmdem_jax.ode`): :class:`OdeParams`.

Every physical quantity is a differentiable scalar leaf (SI units); a batch
of members (``jax.vmap``) stacks them along a leading axis. The only static
field is ``lubrication`` (changing it recompiles).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp

from ..core.validate import check_range
from ..correlations import G


class OdeParams(eqx.Module):
    """Sphere, fluid, contact and lubrication parameters (leaves, SI).

    - ``e_max`` [-]: dry restitution of the spring-dashpot, (0, 1]
    - ``t_c`` [s]: its contact time, > 0
    - ``eta_over_r`` [-]: roughness eta / R of eq. (6), > 0
    - ``lub_cutoff_ratio`` [-]: film (eq. (6)) part of the wall factor for gap < ratio R, > 0
    - ``lub_separation`` [-]: factor on the film part while the gap opens, [0, 1]
    - ``mu`` [Pa s]: fluid viscosity, > 0
    - ``rho_p``, ``rho_f`` [kg/m^3]: sphere and fluid densities, > 0
    - ``diameter`` [m]: sphere diameter D = 2 a, > 0
    - ``c_m`` [-]: added-mass coefficient C_M (1/2: isolated sphere), >= 0
    - ``g`` [m/s^2]: gravity (downwards, towards the wall), >= 0
    - ``lubrication`` (static): keep the film part (False drops it entirely)
    """

    e_max: jax.Array
    t_c: jax.Array
    eta_over_r: jax.Array
    lub_cutoff_ratio: jax.Array
    lub_separation: jax.Array
    mu: jax.Array
    rho_p: jax.Array
    rho_f: jax.Array
    diameter: jax.Array
    c_m: jax.Array
    g: jax.Array
    lubrication: bool = eqx.field(static=True)

    def __init__(
        self,
        *,
        e_max=0.97,
        t_c=1e-4,
        eta_over_r=4e-4,
        lub_cutoff_ratio=0.5,
        lub_separation=0.0,
        mu=0.1,
        rho_p=7800.0,
        rho_f=965.0,
        diameter=6e-3,
        c_m=0.5,
        g=G,
        lubrication: bool = True,
    ):
        def conv(x):
            return jnp.asarray(x, dtype=jnp.result_type(float))

        self.e_max, self.t_c = conv(e_max), conv(t_c)
        self.eta_over_r, self.lub_cutoff_ratio = conv(eta_over_r), conv(lub_cutoff_ratio)
        self.lub_separation, self.mu = conv(lub_separation), conv(mu)
        self.rho_p, self.rho_f, self.diameter = conv(rho_p), conv(rho_f), conv(diameter)
        self.c_m, self.g = conv(c_m), conv(g)
        self.lubrication = bool(lubrication)

    def __check_init__(self):
        check_range("e_max", self.e_max, 0.0, 1.0, lo_open=True)
        check_range("t_c", self.t_c, 0.0, None, lo_open=True)
        check_range("eta_over_r", self.eta_over_r, 0.0, None, lo_open=True)
        check_range("lub_cutoff_ratio", self.lub_cutoff_ratio, 0.0, None, lo_open=True)
        check_range("lub_separation", self.lub_separation, 0.0, 1.0)
        check_range("mu", self.mu, 0.0, None, lo_open=True)
        check_range("rho_p", self.rho_p, 0.0, None, lo_open=True)
        check_range("rho_f", self.rho_f, 0.0, None, lo_open=True)
        check_range("diameter", self.diameter, 0.0, None, lo_open=True)
        check_range("c_m", self.c_m, 0.0, None)
        check_range("g", self.g, 0.0, None)

    @property
    def radius(self):
        """a = D/2 [m]."""
        return 0.5 * self.diameter

    @property
    def volume(self):
        """V = pi D^3 / 6 [m^3]."""
        return math.pi * self.diameter**3 / 6.0

    @property
    def mass(self):
        """Inertia of the ODE, sphere plus added mass: (rho_p + C_M rho_f) V [kg]."""
        return (self.rho_p + self.c_m * self.rho_f) * self.volume

    def stokes(self, u):
        """Stokes number St = rho_p u D / (9 mu) at speed ``u`` [m/s] (Gondret et al. 2002)."""
        return self.rho_p * u * self.diameter / (9.0 * self.mu)


def ode_params_from_scene(p: dict) -> OdeParams:
    """:class:`OdeParams` from the resolved parameters of the ``rebound`` /
    ``settling`` scenes (``scenes/settling_params.py``): ``diameter``,
    ``rho_p``, ``rho_f``, ``mu``, ``e_max``, ``t_c``, ``eta`` (eta/R),
    ``lub_cutoff`` (cut-off/R), ``lub_separation``, ``added_mass`` (C_M) and
    ``lubrication``. The scene's ``added_mass`` is the C_M that its DEM
    carries through collisions; the ODE carries that C_M at all times
    (``added_mass = 0`` therefore also removes the added mass of free flight,
    which the resolved fluid always has)."""
    return OdeParams(
        e_max=p["e_max"],
        t_c=p["t_c"],
        eta_over_r=p["eta"],
        lub_cutoff_ratio=p["lub_cutoff"],
        lub_separation=p["lub_separation"],
        mu=p["mu"],
        rho_p=p["rho_p"],
        rho_f=p["rho_f"],
        diameter=p["diameter"],
        c_m=p["added_mass"],
        lubrication=bool(p.get("lubrication", True)),
    )

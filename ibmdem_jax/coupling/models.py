"""Coupling strategies: the choices the coupled step is assembled from.

Each choice is a small ``eqx.Module`` the caller picks, in the manner of
diffrax's solvers and adjoints; adding a model is a new class, not a new
branch in the step. Their fields are static (changing one recompiles).

- :class:`InertiaModel`: how the internal fluid of the IBM enters the particle
  equation, i.e. the density the DEM integrates and the force held over the
  DEM substeps (derivations in docs/coupling.md):

  - :class:`ReducedMass` — eq. (3)-(4) of Izard et al. 2013: the DEM
    integrates the reduced density ``rho_p - rho``; explicit in the lagged
    internal fluid, stable for ``rho_p / rho > 2``;
  - :class:`MeasuredInternal` — the internal-fluid momentum change measured
    on the grid (after Uhlmann 2005; Kempe & Froehlich 2012), the DEM on the
    true mass plus ``added_mass`` x the displaced mass carried through
    collisions, and on the true moment of inertia (a sphere has no
    rotational added mass) plus an optional virtual moment of inertia
    ``virtual_inertia`` x that of the displaced fluid, compensated on the
    torque side (Schwarz, Kempe & Froehlich 2015) for light spheres.

  Each model's stability range in ``rho_p / rho_f`` is derived in
  docs/coupling.md (a one-step lag of the resolved fluid's inertial reaction)
  and measured (``tests/stability/test_density_ratio.py``);
  :meth:`InertiaModel.check` refuses ratios outside it at build time and
  names the setting that would accept them.

- :class:`~.forcing_models.ForcingModel` (:mod:`.forcing_models`, re-exported
  here): the weight ``beta`` of the direct forcing ``f = beta (u_p - u~)/dt``
  and the indicator's width (:mod:`ibmdem_jax.ibm.forcing`).

- :class:`Motion`: :class:`FreeMotion` (DEM-integrated) or
  :class:`PrescribedMotion` (particles move at their given velocity).
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import equinox as eqx
import jax
import numpy as np

from ..core.validate import check_range
from .added_mass import wall_added_mass
from .forcing_models import FORCING, ForcingModel, PaperForcing, PenalisedForcing, forcing_model


def sphere_volume(radius):
    """``(4/3) pi R^3`` [m^3]."""
    return (4.0 / 3.0) * math.pi * radius**3


class HeldForce(eqx.Module):
    """What an inertia model returns for one outer step: ``f_ext`` (N, d) [N]
    and ``t_ext`` (N, 3) [N m], held over the DEM substeps, and the
    hydrodynamic ``force`` (N, d) / ``torque`` (N, 3) it reports."""

    f_ext: jax.Array
    t_ext: jax.Array
    force: jax.Array
    torque: jax.Array


class InertiaModel(eqx.Module):
    """Internal-fluid treatment (abstract). ``needs_internal_momentum`` (static)
    says whether :meth:`held_force` uses the measured internal momenta."""

    needs_internal_momentum: eqx.AbstractClassVar[bool]

    @abc.abstractmethod
    def dem_density(self, rho_p, rho_f, c_m=None):
        """(N,) density [kg/m^3] of the mass the DEM integrates; ``c_m``: the
        (N,) added-mass coefficients of :meth:`added_mass_of` (or None)."""

    def added_mass_of(self, pos, radius, walls):
        """(N,) added-mass coefficient the DEM carries at ``pos`` (N, d) [m]
        (None: the model carries none)."""
        return None

    def dem_rot_density(self, rho_p, rho_f):
        """(N,) density [kg/m^3] of the moment of inertia the DEM integrates
        (default: that of the mass)."""
        return self.dem_density(rho_p, rho_f)

    def dem_particles(self, particles, rho_p, rho_f, c_m=None):
        """``particles`` (DEM) with the densities of the mass and of the moment
        of inertia that this model integrates."""
        return eqx.tree_at(
            lambda q: (q.density, q.rot_density),
            particles,
            (self.dem_density(rho_p, rho_f, c_m), self.dem_rot_density(rho_p, rho_f)),
            is_leaf=lambda x: x is None,
        )

    @abc.abstractmethod
    def held_force(self, i_f, i_t, dmom, p, prev, params, dt, c_m=None) -> HeldForce:
        """Force and torque held over the DEM substeps.

        ``i_f`` (N, d), ``i_t`` (N, 3): forcing integrals ``int f dV``,
        ``int r x f dV``; ``dmom``: ``(dM, dL)`` the change over the step of
        ``int alpha u dV`` and ``int alpha r x u dV`` (or None); ``p``: the
        particles at the start of the step; ``prev``: ``(vel (N, d), omega
        (N, 3))`` one step earlier; ``params``: ``CoupledParams``; ``dt`` [s];
        ``c_m``: the (N,) added-mass coefficients the DEM carries (or None).
        """

    @abc.abstractmethod
    def min_ratio(self, rotates: bool = True, resolution: float = 5.0) -> float:
        """Smallest stable ``rho_p / rho_f`` (exclusive) of this model;
        ``rotates``: whether the particles' rotation is integrated;
        ``resolution``: the smallest sphere's D/dx."""

    def accepting(self, ratio: float, rotates: bool = True, resolution: float = 5.0) -> str:
        """The setting that would accept ``ratio`` (for the refusal message)."""
        return "inertia='explicit' added_mass=0.5 virtual_inertia=1"

    def check(self, rho_p, rho_f, rotates: bool = True, resolution: float = 5.0) -> None:
        """Build-time check of the density ratio: ``ValueError`` naming the
        field, the value, this model's limit and a model that accepts it."""
        ratio = float(rho_p) / float(rho_f)
        lim = self.min_ratio(rotates, resolution)
        if not ratio > lim:
            other = self.accepting(ratio, rotates, resolution)
            raise ValueError(
                f"rho_p/rho_f = {ratio:g} is outside the stable range of {self.describe()} "
                f"(allowed rho_p/rho_f > {lim:g} at D/dx = {resolution:g}); {other} accepts it"
            )

    def describe(self) -> str:
        """The model as the scene parameters spell it."""
        return type(self).__name__


def _gravity_force(p, params):
    """(rho_p - rho) V g (N, d) [N]: weight minus the buoyancy of the displaced fluid."""
    vol = sphere_volume(p.radius)
    return ((params.rho_p - params.fluid.rho) * vol)[:, None] * params.gravity


class ReducedMass(InertiaModel):
    """Eq. (3)-(4) (Izard et al. 2013): DEM on ``rho_p - rho``, held force
    ``-rho I_F + (rho_p - rho) V g``, torque ``-rho I_T``; reported force
    ``-rho rho_p/(rho_p - rho) I_F``. Stable for ``rho_p/rho > MIN_RATIO``."""

    needs_internal_momentum: ClassVar[bool] = False
    MIN_RATIO: ClassVar[float] = 2.0

    def dem_density(self, rho_p, rho_f, c_m=None):
        return rho_p - rho_f

    def held_force(self, i_f, i_t, dmom, p, prev, params, dt, c_m=None):
        rho = params.fluid.rho
        rho_p = eqx.error_if(
            params.rho_p,
            params.rho_p <= self.MIN_RATIO * rho,
            f"rho_p/rho_f must exceed {self.MIN_RATIO} for the eq. (3) coupling",
        )
        fac = (-rho * rho_p / (rho_p - rho))[:, None]
        f_ext = -rho * i_f + _gravity_force(p, params)
        return HeldForce(f_ext, -rho * i_t, fac * i_f, fac * i_t)

    def min_ratio(self, rotates=True, resolution=5.0):
        return self.MIN_RATIO

    def describe(self):
        return "inertia='implicit' (eq. (3))"

    def accepting(self, ratio, rotates=True, resolution=5.0):
        return MeasuredInternal(added_mass=0.5).accepting(ratio, rotates, resolution)


class MeasuredInternal(InertiaModel):
    """Internal-fluid momentum measured on the grid; DEM on the true mass plus
    ``added_mass`` (C_M in [0, 1]) x the displaced mass, and on the true
    moment of inertia plus ``virtual_inertia`` (C_R in [0, 2]) x that of the
    displaced fluid. Held force ``F_s + (rho_p - rho) V g + C_M rho V
    (U^n - U^{n-1})/dt`` with the dynamic surface force
    ``F_s = rho dM/dt - rho I_F``; torque ``T_s + C_R I_f (Omega^n -
    Omega^{n-1})/dt`` with ``T_s = rho dL/dt - rho I_T`` and
    ``I_f = (2/5) rho V R^2``; reported ``F_s``, ``T_s``.

    The C_R terms are the virtual-mass stabilisation of Schwarz, Kempe &
    Froehlich (2015, J. Comput. Phys. 281) applied to rotation: they cancel
    in smooth motion and remove the lagged rotational reaction that makes
    light spheres spin up (stability range in docs/coupling.md). A sphere has no
    physical rotational added mass, so C_R also delays the response to a
    contact torque by one step; the default 0 keeps the dry model's
    impact, and only light spheres need C_R > 0.

    Stable range (derivation and measured onsets in docs/coupling.md; the
    limits keep a margin): ``rho_p/rho > max(c_t - 2 C_M, MIN_TRANSLATION(C_M))``
    with the lagged added mass ``c_t = TRANSLATION_LAG / (D/dx)`` and the
    floor linear in C_M between the listed points and, when rotation is integrated,
    ``rho_p/rho > max(c_r - 2 C_R, 0)`` with the lagged spin
    ``c_r = ROTATION_LAG / (D/dx)``.
    """

    added_mass: float = eqx.field(static=True, default=0.0)
    virtual_inertia: float = eqx.field(static=True, default=0.0)
    wall_added_mass: bool = eqx.field(static=True, default=False)
    needs_internal_momentum: ClassVar[bool] = True
    #: c_t x D/dx: measured onsets with C_M = 0 (axisymmetric) above 0.5
    #: (D/dx 5), 0.35-0.4 (D/dx 10), below 0.3 (D/dx 20), i.e. c_t ~ 3.7 /
    #: (D/dx); 5 keeps a 35 % margin.
    TRANSLATION_LAG: ClassVar[float] = 5.0
    #: (C_M, floor): the two-step mode the one-step model leaves out; measured
    #: onsets 0.07-0.085 (C_M = 0.5, D/dx 10; 0.15 stable at D/dx 5 and 20),
    #: below 0.005 (C_M = 1).
    MIN_TRANSLATION: ClassVar[tuple] = ((0.0, 0.15), (0.5, 0.15), (1.0, 0.02))
    #: c_r x D/dx: measured c_r = 1.09 (D/dx 5), 0.73 (8), < 0.6 (12), i.e.
    #: 5.5 / (D/dx); 7 keeps a 27 % margin.
    ROTATION_LAG: ClassVar[float] = 7.0

    def __check_init__(self):
        check_range("added_mass", self.added_mass, 0.0, 1.0)
        check_range("virtual_inertia", self.virtual_inertia, 0.0, 2.0)

    def added_mass_of(self, pos, radius, walls):
        """``added_mass`` plus, with ``wall_added_mass``, each wall's
        potential-flow increment at the particle's distance
        (:func:`.added_mass.wall_added_mass`)."""
        if not self.wall_added_mass:
            return None
        return wall_added_mass(self.added_mass, pos, radius, walls)

    def dem_density(self, rho_p, rho_f, c_m=None):
        return rho_p + (self.added_mass if c_m is None else c_m) * rho_f

    def dem_rot_density(self, rho_p, rho_f):
        """``rho_p + C_R rho_f``: a sphere has no rotational added mass (the
        measured internal angular momentum ``dL`` carries the internal
        fluid's spin); C_R is a compensated virtual inertia."""
        return rho_p + self.virtual_inertia * rho_f

    def held_force(self, i_f, i_t, dmom, p, prev, params, dt, c_m=None):
        rho = params.fluid.rho
        dm, dl = dmom
        prev_vel, prev_omega = prev
        drag = -rho * i_f
        f_s = drag + rho * dm / dt
        t_s = -rho * i_t + rho * dl / dt
        f_ext = drag + _gravity_force(p, params) + rho * dm / dt
        vol = sphere_volume(p.radius)
        if self.added_mass or c_m is not None:
            c = self.added_mass if c_m is None else c_m
            acc = (p.vel - prev_vel) / dt
            f_ext = f_ext + (c * rho * vol)[:, None] * acc
        t_ext = t_s
        if self.virtual_inertia:
            alpha = (p.omega - prev_omega) / dt
            i_f_rot = 0.4 * rho * vol * p.radius**2
            t_ext = t_s + (self.virtual_inertia * i_f_rot)[:, None] * alpha
        return HeldForce(f_ext, t_ext, f_s, t_s)

    def min_ratio(self, rotates=True, resolution=5.0):
        c_t = self.TRANSLATION_LAG / float(resolution)
        lim = max(c_t - 2.0 * self.added_mass, _interp(self.MIN_TRANSLATION, self.added_mass))
        if rotates:
            c_r = self.ROTATION_LAG / float(resolution)
            lim = max(lim, c_r - 2.0 * self.virtual_inertia)
        return lim

    def describe(self):
        return (
            f"inertia='explicit' added_mass={self.added_mass:g} "
            f"virtual_inertia={self.virtual_inertia:g}"
        )

    def accepting(self, ratio, rotates=True, resolution=5.0):
        for c_m, c_r in ((0.5, 0.0), (0.5, 1.0), (1.0, 1.0)):
            m = MeasuredInternal(added_mass=c_m, virtual_inertia=c_r)
            if ratio > m.min_ratio(rotates, resolution):
                return m.describe()
        return "no inertia model"


def _interp(table, c):
    """Piecewise-linear ``table`` ((c_i, limit_i), ...) at ``c``."""
    cs, ls = zip(*table)
    return float(np.interp(c, cs, ls))


class Motion(eqx.Module):
    """How particles move within an outer step (abstract)."""

    integrates: eqx.AbstractClassVar[bool]


class FreeMotion(Motion):
    """Particles integrated by the DEM (``n_sub`` substeps per outer step)."""

    integrates: ClassVar[bool] = True


class PrescribedMotion(Motion):
    """Particles move at their given constant velocity; no DEM is traced."""

    integrates: ClassVar[bool] = False


INERTIA = {"implicit": ReducedMass, "explicit": MeasuredInternal}


def inertia_model(
    name: str, added_mass: float = 0.0, virtual_inertia: float = 0.0, wall_added_mass: bool = False
) -> InertiaModel:
    """The model for a scene parameter string (``'implicit'`` or ``'explicit'``)."""
    if name not in INERTIA:
        raise ValueError(f"inertia = {name!r}; choose one of {sorted(INERTIA)}")
    if name == "implicit":
        fields = (
            ("added_mass", added_mass),
            ("virtual_inertia", virtual_inertia),
            ("wall_added_mass", wall_added_mass),
        )
        for field, value in fields:
            if value:
                raise ValueError(
                    f"{field} = {value!r} needs inertia = 'explicit'; allowed 0 with 'implicit'"
                )
        return ReducedMass()
    return MeasuredInternal(
        added_mass=float(added_mass),
        virtual_inertia=float(virtual_inertia),
        wall_added_mass=bool(wall_added_mass),
    )


__all__ = [
    "FORCING",
    "INERTIA",
    "ForcingModel",
    "FreeMotion",
    "HeldForce",
    "InertiaModel",
    "MeasuredInternal",
    "Motion",
    "PaperForcing",
    "PenalisedForcing",
    "PrescribedMotion",
    "ReducedMass",
    "forcing_model",
    "inertia_model",
    "sphere_volume",
]

"""The typed parts a :class:`~.scene.Scene` is built from.

All parts are final ``eqx.Module`` pytrees. Numbers a user may differentiate
(viscosity, density, radii, ...) are pytree leaves; shapes, boundary types and
effect switches are static fields: *changing them recompiles*. Invariants are
checked in ``__check_init__`` and raise ``ValueError`` naming the field, the
value and the allowed range. Checks are skipped for traced leaves.

Units are SI throughout: m, s, kg, Pa s.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..core.validate import check_choice, check_range, check_shape, check_unit_vector, is_concrete

BOUNDARY_TYPES = ("periodic", "no-slip", "free-slip")
GEOMETRIES = ("cartesian", "axisymmetric")

#: Physics modules a scene can call for. The step builder composes only these.
EFFECTS = (
    "fluid",  # incompressible Navier-Stokes on the staggered grid
    "advection",  # nonlinear advection term of the fluid
    "body_force",  # uniform body force driving the fluid (e.g. Poiseuille)
    "ibm",  # immersed-boundary coupling fluid <-> particles
    "gravity",  # gravity on particles (with buoyancy when a fluid is present)
    "wall_contact",  # particle-wall spring-dashpot
    "pair_contact",  # particle-particle spring-dashpot
    "friction",  # tangential spring with Coulomb limit
    "rotation",  # particle angular velocity is integrated
    "lubrication",  # eq. (6) lubrication force with roughness
)


class Domain(eqx.Module):
    """Box ``[0, L_0] x ... x [0, L_{d-1}]`` on a uniform staggered grid.

    Attributes:
        lengths: ``(d,)`` box lengths [m], d = 2 or 3.
        cells: ``(d,)`` cells per axis (static; changing it recompiles).
        bc: per axis a ``(lo, hi)`` pair from :data:`BOUNDARY_TYPES` (static).
            ``periodic`` must be set on both faces of an axis.
        geometry: ``'cartesian'`` or ``'axisymmetric'`` (static). An
            axisymmetric domain is ``(r, z)`` = ``[0, R_out] x [0, L_z]``: axis 0
            is the radius, its lower face ``'axis'`` (r = 0), its upper face a
            wall or free-slip (not periodic).
    """

    lengths: tuple = eqx.field(static=True)
    cells: tuple = eqx.field(static=True)
    bc: tuple = eqx.field(static=True)
    geometry: str = eqx.field(static=True, default="cartesian")

    def __check_init__(self):
        d = len(self.cells)
        check_choice("domain.geometry", self.geometry, GEOMETRIES)
        if self.axisymmetric:
            if d != 2:
                raise ValueError(f"an axisymmetric domain is (r, z): domain.cells has {d} entries")
            if tuple(self.bc[0]) != ("axis", self.bc[0][1]) or self.bc[0][1] not in (
                "no-slip",
                "free-slip",
            ):
                raise ValueError(
                    f"domain.bc[0] = {self.bc[0]!r}; an axisymmetric domain needs "
                    "('axis', 'no-slip' | 'free-slip') on the radial axis"
                )
        if d not in (2, 3):
            raise ValueError(f"domain.cells has {d} entries; allowed 2 or 3 (2D or 3D)")
        if len(self.lengths) != d or len(self.bc) != d:
            raise ValueError(
                f"domain.lengths ({len(self.lengths)}), domain.cells ({d}) and domain.bc "
                f"({len(self.bc)}) must have the same number of axes"
            )
        for a, (n, length) in enumerate(zip(self.cells, self.lengths)):
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4:
                raise ValueError(f"domain.cells[{a}] = {n!r}; allowed integers in [4, inf)")
            check_range(f"domain.lengths[{a}]", length, 0.0, None, lo_open=True)
        for a, pair in enumerate(self.bc):
            if len(pair) != 2:
                raise ValueError(f"domain.bc[{a}] = {pair!r}; expected a (lo, hi) pair")
            for side, b in zip(("lo", "hi"), pair):
                if self.axisymmetric and a == 0:
                    continue  # checked above
                check_choice(f"domain.bc[{a}].{side}", b, BOUNDARY_TYPES)
            if (pair[0] == "periodic") != (pair[1] == "periodic"):
                raise ValueError(
                    f"domain.bc[{a}] = {pair!r}; periodic must be set on both faces of an axis"
                )

    @property
    def ndim(self) -> int:
        return len(self.cells)

    @property
    def axisymmetric(self) -> bool:
        return self.geometry == "axisymmetric"

    @property
    def spacing(self) -> tuple:
        """Cell sizes ``(dx_0, ..., dx_{d-1})`` [m]."""
        return tuple(L / n for L, n in zip(self.lengths, self.cells))

    @property
    def periodic(self) -> tuple:
        return tuple(p[0] == "periodic" for p in self.bc)


class Fluid(eqx.Module):
    """Newtonian fluid: density ``rho`` [kg/m^3], dynamic viscosity ``mu`` [Pa s]."""

    rho: float
    mu: float

    def __check_init__(self):
        check_range("fluid.rho", self.rho, 0.0, None, lo_open=True)
        check_range("fluid.mu", self.mu, 0.0, None, lo_open=True)

    @property
    def nu(self):
        """Kinematic viscosity ``mu / rho`` [m^2/s]."""
        return self.mu / self.rho


class Particles(eqx.Module):
    """Spheres. N particles in d dimensions.

    Attributes:
        position: ``(N, d)`` centres [m].
        velocity: ``(N, d)`` [m/s].
        omega: ``(N, 3)`` angular velocities [rad/s].
        radius: ``(N,)`` [m] (polydisperse allowed).
        density: ``(N,)`` [kg/m^3].
        fixed: ``(N,)`` bool, grains glued in place (static).
    """

    position: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    density: np.ndarray
    fixed: tuple = eqx.field(static=True)

    def __check_init__(self):
        if not is_concrete((self.position, self.radius)):
            return
        n = np.shape(self.radius)[0] if np.ndim(self.radius) == 1 else -1
        if n < 1:
            raise ValueError(f"particles.radius has shape {np.shape(self.radius)}; expected (N,)")
        d = np.shape(self.position)[-1]
        check_shape("particles.position", self.position, (n, d))
        check_shape("particles.velocity", self.velocity, (n, d))
        check_shape("particles.omega", self.omega, (n, 3))
        check_shape("particles.density", self.density, (n,))
        if len(self.fixed) != n:
            raise ValueError(f"particles.fixed has {len(self.fixed)} entries; expected {n}")
        check_range("particles.radius", self.radius, 0.0, None, lo_open=True)
        check_range("particles.density", self.density, 0.0, None, lo_open=True)
        check_range("particles.position", self.position)
        check_range("particles.velocity", self.velocity)
        check_range("particles.omega", self.omega)

    @property
    def count(self) -> int:
        return int(np.shape(self.radius)[0])


class Wall(eqx.Module):
    """Plane wall through ``point`` with unit ``normal`` pointing into the fluid."""

    point: np.ndarray
    normal: np.ndarray

    def __check_init__(self):
        check_range("wall.point", self.point)
        check_unit_vector("wall.normal", self.normal)


class Gravity(eqx.Module):
    """Gravitational acceleration vector ``g`` [m/s^2], shape ``(d,)``."""

    g: np.ndarray

    def __check_init__(self):
        check_range("gravity.g", self.g)


class TimeControl(eqx.Module):
    """Time integration settings.

    Attributes:
        t_end: simulated time [s].
        dt: fixed outer time step [s], or ``None`` to derive it from ``cfl``:
            ``dt = min(cfl h / u_ref, diffusion_number h^2 / nu)``, then
            rounded so that ``t_end`` is a whole number of steps.
        cfl: advective Courant number for the derived step (0, 1].
        substeps: DEM substeps per outer (fluid) step when no contact sets
            them (static).
        u_ref: velocity scale [m/s] of the CFL choice, or ``None`` (the
            largest initial particle speed).
        diffusion_number: cap on ``nu dt / h^2`` of the derived step (0, 2].
        approach: duration [s] of a prescribed first phase in which the
            particles move at their initial velocity (0: none).
    """

    t_end: float
    dt: float | None = None
    cfl: float = 0.5
    substeps: int = eqx.field(static=True, default=1)
    u_ref: float | None = None
    diffusion_number: float = 1.0
    approach: float = 0.0

    def __check_init__(self):
        check_range("time.t_end", self.t_end, 0.0, None, lo_open=True)
        if self.dt is not None:
            check_range("time.dt", self.dt, 0.0, self.t_end, lo_open=True)
        check_range("time.cfl", self.cfl, 0.0, 1.0, lo_open=True)
        if not isinstance(self.substeps, (int, np.integer)) or self.substeps < 1:
            raise ValueError(f"time.substeps = {self.substeps!r}; allowed integers in [1, inf)")
        if self.u_ref is not None:
            check_range("time.u_ref", self.u_ref, 0.0, None, lo_open=True)
        check_range("time.diffusion_number", self.diffusion_number, 0.0, 2.0, lo_open=True)
        check_range("time.approach", self.approach, 0.0, self.t_end)


class Contact(eqx.Module):
    """Contact and lubrication parameters (Izard et al. 2013, sec. 2.2 and eq. (6)).

    Attributes (SI; leaves a user may differentiate unless marked static):
        e_max: dry restitution (0, 1].
        t_c: binary contact time [s] > 0.
        mu_c: Coulomb friction coefficient >= 0.
        kt_ratio: tangential / normal stiffness (paper: 0.2) > 0.
        eta_over_r: roughness eta / R of eq. (6) > 0.
        lub_cutoff_ratio: eq. (6) acts for gaps below this x R > 0.
        lub_separation: eq. (6) factor while a gap opens, [0, 1] (1: the paper).
        steps_per_tc: DEM substeps per contact time (static; recompiles).
        coefficients: ``'paper'`` or ``'exact'`` spring-dashpot coefficients (static).
        lub_form: ``'paper'`` (eq. (6) as written) or ``'continuous'`` (eq. (6)
            less its value at the cut-off, :mod:`ibmdem_jax.dem.lubrication`)
            (static).
        collision_steps: None (the contact lasts ``t_c``) or an integer N_c >= 1:
            the contact stretched over N_c fluid steps (Kempe & Froehlich 2012,
            J. Fluid Mech. 709; Costa et al. 2015, Phys. Rev. E 92, 053012),
            :meth:`effective_t_c` (static).
        within_step: None, or an integer M >= 1: the contact shortened to
            ``min(t_c, dt / M)``, so that it lasts at most 1/M of an outer
            step at any dt and the fluid never resolves it: the paper's
            premise, a contact far shorter than a fluid step, kept as dt falls
            below t_c (for scale, Hertz, steel on glass: 32 us for the 6 mm
            Gondret sphere at 0.52 m/s, 15 us for the 3 mm one at 0.59 m/s),
            :meth:`effective_t_c` (static; excludes ``collision_steps``).
    """

    e_max: float = 0.97
    t_c: float = 1e-4
    mu_c: float = 0.25
    kt_ratio: float = 0.2
    eta_over_r: float = 4e-4
    lub_cutoff_ratio: float = 0.5
    lub_separation: float = 1.0
    steps_per_tc: int = eqx.field(static=True, default=20)
    coefficients: str = eqx.field(static=True, default="paper")
    lub_form: str = eqx.field(static=True, default="paper")
    collision_steps: int | None = eqx.field(static=True, default=None)
    within_step: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        check_range("contact.e_max", self.e_max, 0.0, 1.0, lo_open=True)
        check_range("contact.t_c", self.t_c, 0.0, None, lo_open=True)
        check_range("contact.mu_c", self.mu_c, 0.0, None)
        check_range("contact.kt_ratio", self.kt_ratio, 0.0, None, lo_open=True)
        check_range("contact.eta_over_r", self.eta_over_r, 0.0, None, lo_open=True)
        check_range("contact.lub_cutoff_ratio", self.lub_cutoff_ratio, 0.0, None, lo_open=True)
        check_range("contact.lub_separation", self.lub_separation, 0.0, 1.0)
        if not isinstance(self.steps_per_tc, (int, np.integer)) or self.steps_per_tc < 1:
            raise ValueError(
                f"contact.steps_per_tc = {self.steps_per_tc!r}; allowed integers in [1, inf)"
            )
        check_choice("contact.coefficients", self.coefficients, ("paper", "exact"))
        from ..dem.particles import LUB_FORMS

        check_choice("contact.lub_form", self.lub_form, LUB_FORMS)
        for name in ("collision_steps", "within_step"):
            n_c = getattr(self, name)
            if n_c is not None and (
                isinstance(n_c, bool) or not isinstance(n_c, (int, np.integer)) or n_c < 1
            ):
                raise ValueError(f"contact.{name} = {n_c!r}; allowed None or integers in [1, inf)")
        if self.collision_steps is not None and self.within_step is not None:
            raise ValueError(
                f"contact.within_step = {self.within_step!r} with contact.collision_steps = "
                f"{self.collision_steps!r}; a contact is stretched or shortened, not both: "
                "set one of them to None"
            )
        if is_concrete(self.e_max) and is_concrete(self.t_c):
            self._check_substeps()

    def effective_t_c(self, dt: float):
        """Contact time [s] the DEM resolves with outer step ``dt`` [s]: ``t_c``,
        ``max(t_c, N_c dt)`` stretched, or ``min(t_c, dt / M)`` within the step.
        The coefficients ``k_n = m_eff (pi^2 +
        ln^2 e_max) / t_c_eff^2``, ``gamma_n = -2 m_eff ln(e_max) / t_c_eff``
        (``dem.contact``) keep the dry restitution ``e_max`` at any length."""
        if self.within_step is not None:
            bound, pick = float(dt) / float(self.within_step), (min, jnp.minimum)
        elif self.collision_steps is not None:
            bound, pick = float(self.collision_steps) * float(dt), (max, jnp.maximum)
        else:
            return self.t_c
        if is_concrete(self.t_c):  # a float at build time, an array leaf under tracing
            return pick[0](float(self.t_c), bound)
        return pick[1](self.t_c, bound)

    def _check_substeps(self):
        """The DEM substep ``t_c / steps_per_tc`` resolves the spring:
        ``dt omega_n <= 1`` with ``omega_n^2 = k_n / m_eff`` (velocity Verlet's
        bound, checked again at run time), i.e. ``steps_per_tc >= t_c
        omega_n = sqrt(pi^2 + ln^2 e_max)`` for the paper's coefficients."""
        from ..dem.contact import normal_coeffs

        khat, _ = normal_coeffs(float(self.e_max), float(self.t_c), self.coefficients)
        need = math.ceil(float(self.t_c) * math.sqrt(float(khat)) - 1e-9)
        if self.steps_per_tc < need:
            raise ValueError(
                f"contact.steps_per_tc = {self.steps_per_tc} leaves a DEM substep above "
                f"1/omega_n at e_max = {float(self.e_max):g} ({self.coefficients} "
                f"coefficients); allowed integers in [{need}, inf)"
            )


class Numerics(eqx.Module):
    """Static numerical choices of a run (changing any recompiles).

    Attributes:
        dtype: ``'float32'`` or ``'float64'``.
        solver: pressure solver, ``'fft'`` or ``'cg'``.
        advection: scheme of the ``advection`` effect, ``'central'`` or ``'van_leer'``.
        inertia: the coupling's inertia model (``coupling.models.InertiaModel``).
        forcing: the direct-forcing model (``coupling.forcing_models.ForcingModel``).
    """

    dtype: str = eqx.field(static=True, default="float64")
    solver: str = eqx.field(static=True, default="fft")
    advection: str = eqx.field(static=True, default="central")
    inertia: object = eqx.field(static=True, default=None)
    forcing: object = eqx.field(static=True, default=None)

    def __check_init__(self):
        check_choice("numerics.dtype", self.dtype, ("float32", "float64"))
        check_choice("numerics.solver", self.solver, ("fft", "cg"))
        check_choice("numerics.advection", self.advection, ("central", "van_leer"))


class Effects(eqx.Module):
    """The set of physics modules a scene calls for (static)."""

    names: frozenset = eqx.field(static=True)

    def __check_init__(self):
        for name in self.names:
            check_choice("effects", name, EFFECTS)

    def __contains__(self, name: str) -> bool:
        return name in self.names

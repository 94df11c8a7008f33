"""The scene: a complete, validated description of one simulation.

Assembled from the typed parts of :mod:`.parts`; its ``__check_init__``
holds the invariants that cross parts (effects against parts, dimensions,
the axisymmetric tier's restrictions, memory and a fixed time step).
"""

from __future__ import annotations

import equinox as eqx
import numpy as np

from ..core.validate import is_concrete
from .limits import check_fixed_dt, check_memory
from .parts import Contact, Domain, Effects, Fluid, Gravity, Numerics, Particles, TimeControl


class Scene(eqx.Module):
    """A complete, validated description of one simulation.

    Parts that a scene does not use are ``None``. ``contact`` holds the
    contact parameters (needed by contact and lubrication effects),
    ``numerics`` the static numerical choices. Cross-part invariants:
    fluid effects need a domain and a fluid; contacts and ibm need particles;
    all parts agree on the number of dimensions; the grid of a fluid scene
    fits in the device's free memory (:mod:`.limits`, estimated before
    anything is allocated).
    """

    name: str = eqx.field(static=True)
    effects: Effects
    time: TimeControl
    domain: Domain | None = None
    fluid: Fluid | None = None
    particles: Particles | None = None
    walls: tuple = ()
    gravity: Gravity | None = None
    contact: Contact | None = None
    numerics: Numerics = Numerics()

    def __check_init__(self):
        fx = self.effects
        if any(e in fx for e in ("fluid", "advection", "body_force", "ibm")):
            if self.domain is None or self.fluid is None:
                raise ValueError("scene calls for fluid effects but has no domain or fluid")
        needs_particles = ("ibm", "wall_contact", "pair_contact", "friction", "rotation")
        if any(e in fx for e in needs_particles) and self.particles is None:
            raise ValueError("scene calls for particle effects but has no particles")
        if "pair_contact" in fx and self.particles is not None and self.particles.count < 2:
            raise ValueError(
                f"effects include pair_contact but particles.count = {self.particles.count}; "
                "allowed [2, inf)"
            )
        dem_fx = ("wall_contact", "pair_contact", "friction", "lubrication")
        if any(e in fx for e in dem_fx) and self.contact is None:
            raise ValueError("scene calls for contact effects but has no contact parameters")
        if "wall_contact" in fx and not self.walls:
            raise ValueError("effects include wall_contact but the scene has no walls")
        dims = set()
        if self.domain is not None:
            dims.add(self.domain.ndim)
        if self.particles is not None and is_concrete(self.particles.position):
            dims.add(np.shape(self.particles.position)[-1])
        if self.gravity is not None:
            dims.add(np.shape(self.gravity.g)[-1])
        if len(dims) > 1:
            raise ValueError(f"scene parts disagree on the number of dimensions: {sorted(dims)}")
        if self.domain is not None and self.domain.axisymmetric:
            self._check_axisymmetric()
        if self.domain is not None and "fluid" in fx:
            check_memory(self.domain.cells, self.numerics.dtype)
            check_fixed_dt(self.time, self.domain, self.particles)

    def _check_axisymmetric(self):
        """An (r, z) scene: one sphere on the axis, moving along it, axial gravity."""
        fx = self.effects
        for e in ("pair_contact", "friction", "rotation", "body_force"):
            if e in fx:
                raise ValueError(f"effect {e!r} is not axisymmetric; remove it or use 3D")
        pt = self.particles
        if pt is not None:
            if pt.count != 1:
                raise ValueError(
                    f"particles.count = {pt.count}; an axisymmetric scene holds exactly 1 sphere"
                )
            if is_concrete(pt.position):
                for name, v in (("position", pt.position), ("velocity", pt.velocity)):
                    r = float(np.asarray(v)[0, 0])
                    if r != 0.0:
                        raise ValueError(
                            f"particles.{name}[0, 0] = {r!r}: the sphere must be on the "
                            "axis and move along it (radial component 0 allowed)"
                        )
                if np.any(np.asarray(pt.omega) != 0.0):
                    raise ValueError("particles.omega must be 0 in an axisymmetric scene")
        if self.gravity is not None and is_concrete(self.gravity.g):
            gr = float(np.asarray(self.gravity.g)[0])
            if gr != 0.0:
                raise ValueError(
                    f"gravity.g[0] = {gr!r}: gravity must point along the axis (0 allowed)"
                )
        for i, w in enumerate(self.walls):
            n = np.asarray(w.normal)
            if is_concrete(w.normal) and abs(n[0]) > 0.0 and abs(n[1]) > 0.0:
                raise ValueError(f"walls[{i}].normal = {n.tolist()} is oblique to the axis")

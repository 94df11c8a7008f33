"""Scene parts built from resolved parameter dicts, shared by the particle scenes."""

from __future__ import annotations

from ..coupling.forcing_models import forcing_model
from ..coupling.models import inertia_model
from ..ibm.forcing import PENALTY_C0
from ..ibm.volume import DEFAULT_WIDTH
from ..scene import Contact, Numerics


def contact_part(p: dict) -> Contact:
    """:class:`~ibmdem_jax.scene.Contact` from ``e_max``, ``t_c``, ``mu_c``, ``eta``,
    ``lub_cutoff``, ``lub_separation``, ``steps_per_tc`` and (when given) ``lub_form``,
    ``collision`` / ``collision_steps`` / ``within_step``: ``'stretched'`` spreads
    the contact over ``collision_steps`` fluid steps (``Contact.collision_steps``),
    ``'within_step'`` ends it within 1/``within_step`` of one
    (``Contact.within_step``)."""
    mode = p.get("collision", "added_mass")
    stretched, within = mode == "stretched", mode == "within_step"
    return Contact(
        e_max=p["e_max"],
        t_c=p["t_c"],
        mu_c=p["mu_c"],
        eta_over_r=p["eta"],
        lub_cutoff_ratio=p["lub_cutoff"],
        lub_separation=p["lub_separation"],
        lub_form=p.get("lub_form", "paper"),
        steps_per_tc=p["steps_per_tc"],
        collision_steps=p["collision_steps"] if stretched else None,
        within_step=p["within_step"] if within else None,
    )


def forcing_part(p: dict):
    """The forcing model from ``forcing``, ``indicator_width`` [cells],
    ``penalty_c0`` and ``penalty_advective`` (defaults
    ``ibm.volume.DEFAULT_WIDTH``, ``ibm.forcing.PENALTY_C0`` and 1).

    The indicator spans ``4 width`` cells across a diameter, so ``resolution``
    (D/dx) must be at least that."""
    width = p.get("indicator_width", DEFAULT_WIDTH)
    res = p.get("resolution")
    if res is not None and res < 4 * width:
        raise ValueError(
            f"indicator_width = {width:g} is out of range at resolution D/dx = {res:g}; "
            f"allowed [0.25, {min(2.5, res / 4):g}] (D/dx >= 4 indicator_width)"
        )
    return forcing_model(
        p["forcing"],
        width,
        p.get("penalty_c0", PENALTY_C0),
        p.get("penalty_advective", 1.0),
    )


def numerics_part(p: dict, coupled: bool) -> Numerics:
    """:class:`~ibmdem_jax.scene.Numerics` from ``dtype``, ``solver`` (and
    ``advection`` if given); a coupled scene also gets its inertia model
    (``inertia``, ``added_mass``, ``virtual_inertia``; the density ratio
    checked against the model's range, with rotation unless the geometry is
    axisymmetric) and forcing model (:func:`forcing_part`)."""
    kw = dict(dtype=p["dtype"], solver=p["solver"], advection=p.get("advection", "central"))
    if coupled:
        inertia = inertia_model(
            p["inertia"],
            p["added_mass"],
            p.get("virtual_inertia", 0.0),
            p.get("wall_added_mass", False),
        )
        rotates = p.get("geometry", "3d") != "axisymmetric"
        inertia.check(p["rho_p"], p["rho_f"], rotates, p.get("resolution", 5))
        kw.update(inertia=inertia, forcing=forcing_part(p))
    return Numerics(**kw)

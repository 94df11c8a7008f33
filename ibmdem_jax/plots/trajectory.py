"""Gap and vertical velocity of one sphere against time, with the experiment where one matches.

Panel (a): the gap h = z - R [mm] between the sphere's lowest point and the
bottom wall (series ``gap``); panel (b): the vertical velocity u_z [m/s],
positive up (last component of series ``velocity``). The simulation is a
line, the matched Gondret et al. (2002) record (:mod:`.reference`) open
points. With a contact instant t* (``metrics["t_contact"]``) time is t - t*
[ms], the simulation shifted by its own t* and the record by its measured
contact (:mod:`.reference` doc); without one (a settling run, a sphere that
never reached the wall) time is t [ms] and a measured record, which could
not be aligned, is named in the caption and not drawn. For the settling
scene panel (b) also shows -U_SN, the Schiller-Naumann terminal velocity of
the sphere in an unbounded liquid (``metrics["schiller_naumann"]``).
"""

from __future__ import annotations

import textwrap

import numpy as np

from . import style
from .reference import describe_match

#: Time drawn before the contact instant [ms] when the run has one.
BEFORE = 20.0


def case_text(scene: str, params: dict) -> str:
    """The case in words: scene, sphere, liquid, geometry and resolution."""
    p = params
    parts = [f"{scene}:"]
    if "diameter" in p:
        parts.append(f"sphere D = {style.number(p['diameter']) * 1e3:.3g} mm,")
    if "rho_p" in p:
        parts.append(f"rho_p = {style.number(p['rho_p']):.4g} kg/m^3,")
    if "rho_f" in p and "mu" in p:
        parts.append(
            f"liquid rho_f = {style.number(p['rho_f']):.4g} kg/m^3, "
            f"mu = {style.number(p['mu']):.3g} Pa s,"
        )
    if "geometry" in p:
        parts.append(f"{p['geometry']},")
    if "resolution" in p:
        parts.append(f"D/dx = {p['resolution']}")
    return " ".join(parts).rstrip(",")


def trajectory_figure(run, path):
    """Write the figure (module doc) for ``run`` (``.scene``, ``.params``,
    ``.metrics``, ``.series`` with ``t``, ``gap`` and ``velocity``) to
    ``path``; returns the path."""
    s, m, p = run.series, run.metrics, run.params
    t = np.asarray(s["t"], float)
    gap = np.asarray(s["gap"], float)
    uz = np.asarray(s["velocity"], float)[:, -1]
    tc = style.number(m.get("t_contact"))
    experiment, match_text = describe_match(p)
    aligned = np.isfinite(tc)
    if aligned:
        t_sim = (t - tc) * 1e3
        t_label = "t - t* [ms]"
        note = (
            "t*: the contact instant, read off each trajectory where the approach and "
            "rebound flights cross (simulation: its own t*; record: its measured contact, "
            "or the file's t = 0 = first contact when it starts after the impact)"
        )
    else:
        t_sim = t * 1e3
        t_label = "t [ms] since the start of the run"
        note = "no contact instant: time is not aligned"
        if experiment is not None:
            match_text += " (not drawn: the run has no contact instant to align it on)"
            experiment = None
    fig, (ax_h, ax_u) = style.new_figure(2, width=10.0, height=4.4)
    sim_label = f"simulation ({p.get('geometry', '')}, D/dx = {p.get('resolution', '?')})"
    ax_h.plot(t_sim, gap * 1e3, "-", color=style.LINES[0], lw=1.4, label=sim_label)
    ax_u.plot(t_sim, uz, "-", color=style.LINES[0], lw=1.4, label=sim_label)
    if experiment is not None:
        te = experiment.t * 1e3
        ax_h.plot(te, experiment.gap * 1e3, label=experiment.label, **style.EXPERIMENT)
        ax_u.plot(te, experiment.velocity, label=experiment.label, **style.EXPERIMENT)
    if aligned:
        _zoom_on_rebound(ax_h, ax_u, t_sim, gap, experiment, style.number(m.get("apex_gap")))
    if run.scene == "settling" and np.isfinite(style.number(m.get("schiller_naumann"))):
        u_sn = style.number(m["schiller_naumann"])
        ax_u.axhline(-u_sn, label="-U_SN, Schiller-Naumann (unbounded)", **style.REFERENCE)
    ax_h.axhline(0.0, color="0.6", lw=0.6)
    ax_u.axhline(0.0, color="0.6", lw=0.6)
    ax_h.set_xlabel(t_label)
    ax_u.set_xlabel(t_label)
    ax_h.set_ylabel("gap h = z - R [mm] (sphere's lowest point to the wall)")
    ax_u.set_ylabel("vertical velocity u_z = dz/dt [m/s] (positive up)")
    measured = "; measured: central differences of the gap" if experiment is not None else ""
    ax_u.set_title(f"(b) velocity{measured}", fontsize=8)
    ax_h.set_title("(a) gap", fontsize=8)
    style.caption(fig, f"{case_text(run.scene, p)}; {match_text}")
    fig.text(0.5, 0.0, "\n".join(textwrap.wrap(note, 150)), ha="center", va="top", fontsize=7)
    fig.tight_layout()
    for ax in (ax_h, ax_u):
        style.place_legend(ax)
    return style.save(fig, path)


def _zoom_on_rebound(ax_h, ax_u, t_ms, gap, experiment, apex):
    """Time from :data:`BEFORE` ms before the contact to the end; gap up to
    1.5 times the largest gap of the rebound or of the record in that span."""
    t_lo = max(float(t_ms.min()), -BEFORE)
    t_hi = float(t_ms.max())
    tops = [apex if np.isfinite(apex) else 0.0]
    tops.append(float(np.max(gap[t_ms >= 0], initial=0.0)))
    if experiment is not None:
        te = experiment.t * 1e3
        t_hi = max(t_hi, float(te.max()))
        tops.append(float(np.max(experiment.gap[te >= t_lo], initial=0.0)))
    top = 1.5 * max(tops) * 1e3
    if top > 0:
        ax_h.set_ylim(-0.05 * top, top)
    pad = 0.02 * (t_hi - t_lo)
    ax_h.set_xlim(t_lo - pad, t_hi + pad)
    ax_u.set_xlim(t_lo - pad, t_hi + pad)

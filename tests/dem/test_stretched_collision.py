"""The contact in time: stretched (``Contact.collision_steps``; Costa et al.
2015, Kempe & Froehlich 2012), a contact spread over N_c outer steps, or
within the step (``Contact.within_step``), ended within dt / M; e_max kept."""

import math

import numpy as np
import pytest

from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.coupling.rollout import run_simulation
from ibmdem_jax.dem.contact import clipped_law
from ibmdem_jax.scene import Contact, Effects, Particles, Scene, TimeControl, Wall
from ibmdem_jax.scenes import registry


def _dry_scene(dt, contact, n_c=1, v=0.5, r=1.5e-3, phase=2.37):
    """A dry steel sphere that touches a wall after ``phase`` outer steps at v,
    no gravity; lasts ``phase + 1.5 n_c + 4`` steps of dt (a fluid step's size)."""
    gap0 = phase * dt * v
    t_end = (phase + 1.5 * n_c + 4) * dt
    return Scene(
        name="stretched",
        effects=Effects(frozenset({"wall_contact"})),
        time=TimeControl(t_end=math.ceil(t_end / dt) * dt, dt=dt),
        particles=Particles(
            np.array([[0.0, 0.0, r + gap0]]),
            np.array([[0.0, 0.0, -v]]),
            np.zeros((1, 3)),
            np.array([r]),
            np.array([7800.0]),
            (False,),
        ),
        walls=(Wall(np.zeros(3), np.array([0.0, 0.0, 1.0])),),
        contact=contact,
    )


def _samples(sim, scene):
    def observe(s):
        q = s.particles
        return {"t": s.time, "gap": q.pos[0, 2] - q.radius[0], "v": q.vel[0, 2]}

    _, s = run_simulation(sim, observe, progress=False, walls=scene.walls)
    return (np.asarray(s[k]) for k in ("t", "gap", "v"))


def _dry_impact(n_c, dt, v=0.5, t_c=1e-4, e_max=0.97):
    """A dry steel sphere hits a wall at v with outer step dt (a fluid step's
    size), no gravity; returns (sim, contact duration, restitution)."""
    contact = Contact(e_max=e_max, t_c=t_c, mu_c=0.0, collision_steps=n_c)
    scene = _dry_scene(dt, contact, n_c=n_c, v=v)
    sim = make_simulation(scene)
    t, gap, vz = _samples(sim, scene)
    # free flight is straight (no gravity), so the touch and the release are
    # exact extrapolations from the last free sample before and the first after
    a = int(np.argmax(gap <= 0)) - 1
    b = len(gap) - 1 - int(np.argmax((gap <= 0)[::-1])) + 1
    t_on = t[a] + gap[a] / v
    t_off = t[b] - gap[b] / vz[b]
    return sim, t_off - t_on, vz[b] / v


@pytest.mark.parametrize("n_c", [4, 10])
def test_dry_contact_lasts_n_c_steps_and_restitutes_e_max(n_c):
    """With dt = 2e-4 s (> t_c = 1e-4 s) the contact lasts t_c_eff = N_c dt and
    restitutes e_max (the clipped law: 0.97018 in 0.99996 t_c_eff, dem.contact);
    the DEM substeps follow t_c_eff (20 per contact: 2 per outer step at N_c =
    10). Bound 1 % on both (measured at N_c = 4 and 10: duration/N_c dt - 1 =
    -2.7e-4, e/e_max - 1 = +1.0e-4 and +0.9e-4); the readout from whole outer
    steps is exact (straight flight)."""
    dt = 2e-4
    sim, duration, e = _dry_impact(n_c, dt)
    assert float(sim.params.dem.t_c) == pytest.approx(n_c * dt, rel=1e-12)
    assert sim.n_sub == math.ceil(20 / n_c)
    e_clip, tc_clip = (float(x) for x in clipped_law(0.97, n_c * dt))
    assert abs(duration / (n_c * dt) - 1) < 0.01, duration
    assert abs(e / 0.97 - 1) < 0.01, e
    # and closer still to the clipped law the spring-dashpot integrates
    assert abs(duration / tc_clip - 1) < 0.01 and abs(e / e_clip - 1) < 0.01


def test_a_contact_longer_than_n_c_steps_is_kept():
    """t_c_eff = max(t_c, N_c dt): a fine outer step leaves t_c as given."""
    c = Contact(t_c=1e-4, collision_steps=10)
    assert c.effective_t_c(2e-6) == 1e-4
    assert c.effective_t_c(2e-4) == pytest.approx(2e-3)
    assert Contact(t_c=1e-4).effective_t_c(2e-4) == 1e-4


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_bad_collision_steps_are_refused(bad):
    with pytest.raises(ValueError, match="collision_steps"):
        Contact(collision_steps=bad)


def test_scene_parameters_select_the_model():
    spec = registry.get("rebound")
    with pytest.raises(ValueError, match="collision_steps"):
        spec.resolve(collision="stretched", collision_steps=0)
    with pytest.raises(ValueError, match="collision"):
        spec.resolve(collision="soft")
    p = spec.resolve(collision="stretched", collision_steps=8, geometry="axisymmetric")
    assert spec.build(p).contact.collision_steps == 8
    p = spec.resolve(collision="added_mass", geometry="axisymmetric")
    assert spec.build(p).contact.collision_steps is None
    assert spec.build(p).contact.within_step is None
    p = spec.resolve(collision="within_step", within_step=4, geometry="axisymmetric")
    c = spec.build(p).contact
    assert c.within_step == 4 and c.collision_steps is None
    with pytest.raises(ValueError, match="within_step"):
        spec.resolve(collision="within_step", within_step=0)


@pytest.mark.parametrize("phase", [2.37, 2.9])
def test_a_within_step_contact_ends_inside_one_outer_step_and_restitutes_e_max(phase):
    """``within_step = 5`` with dt = 2e-5 s (< t_c = 1e-4 s): t_c_eff = dt/5,
    100 DEM substeps per outer step (20 per contact), restitution e_max (the
    clipped law, to 1 %: its substep error is of the stretched case's, 1e-4).
    A contact of dt/5 overlaps at most one outer-step boundary (none from
    phase 0.37, one from 0.9), so the fluid step sees the sphere in contact
    at most once."""
    dt = 2e-5
    scene = _dry_scene(dt, Contact(e_max=0.97, t_c=1e-4, mu_c=0.0, within_step=5), phase=phase)
    sim = make_simulation(scene)
    assert float(sim.params.dem.t_c) == pytest.approx(dt / 5, rel=1e-12)
    assert sim.n_sub == 100
    _, gap, vz = _samples(sim, scene)
    e_clip, _ = (float(x) for x in clipped_law(0.97, dt / 5))
    assert abs(vz[-1] / 0.5 / e_clip - 1) < 0.01, vz[-1]
    assert int(np.sum(gap < 0)) == (0 if phase % 1 < 0.8 else 1)


def test_a_within_step_contact_shorter_than_dt_over_m_is_kept():
    """t_c_eff = min(t_c, dt/M): a coarse outer step leaves t_c as given; a
    contact is stretched or shortened, not both."""
    c = Contact(t_c=1e-4, within_step=5)
    assert c.effective_t_c(1e-3) == 1e-4
    assert c.effective_t_c(2e-5) == pytest.approx(4e-6)
    with pytest.raises(ValueError, match="within_step"):
        Contact(within_step=5, collision_steps=10)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_bad_within_step_is_refused(bad):
    with pytest.raises(ValueError, match="within_step"):
        Contact(within_step=bad)

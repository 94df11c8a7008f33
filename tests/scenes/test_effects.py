"""Only the effects a scene calls for are traced: the jaxpr of each scene's step.

Every physics stage runs under ``jax.named_call``; ``core.jaxpr.traced_names``
collects the primitives and the scopes of the whole nested jaxpr. Each
absence test has a positive control (the same stage present when its effect
is listed), so a renamed scope cannot make the test pass vacuously.
"""

import pytest

from ibmdem_jax.core.jaxpr import traced_names
from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.scenes import registry

FLUID = {"navier_stokes_ab2", "projection", "implicit_solve", "ibm_forcing"}
PAIR = {"pair_contact", "implicit_pair", "pair_list"}
DEM = {"dem_substeps", "wall_contact", "implicit_wall"} | PAIR
SMALL_BED = dict(n_grains=12, resolution=5, length=4.0, width=3.0, height=5.0, t_end=0.01)


def _names(scene_name, **kw):
    spec = registry.get(scene_name)
    p = spec.resolve(**kw)
    sim = make_simulation(spec.build(p))
    prims, scopes = traced_names(sim.step, sim.state, sim.params)
    return sim, prims, scopes


def _rebound(**kw):
    base = dict(resolution=6, t_end=0.05, approach_length=0.0)
    base.update(kw)
    return _names("rebound", **base)


@pytest.mark.parametrize(
    "scene,kw",
    [
        ("collision", {}),
        ("collision", {"target": "particle"}),
        ("inclined-plane", dict(fluid=False, **SMALL_BED)),
    ],
)
def test_dry_scene_has_no_fft_and_no_fluid_operator(scene, kw):
    sim, prims, scopes = _names(scene, **kw)
    assert sim.kind == "dem"
    assert not any("fft" in p for p in prims)
    assert not (scopes & FLUID)
    assert "advection_central" not in scopes


def test_coupled_scene_traces_the_fluid_control():
    """The control: a coupled scene does trace the fluid's operators and its
    spectral solves (FFTs, or the dense eigenvector matmuls of wall axes up
    to ``fluid.spectral.DENSE_MAX`` cells)."""
    _, prims, scopes = _rebound()
    assert ("fft" in prims or "dot_general" in prims) and FLUID <= scopes


@pytest.mark.parametrize("geometry", ["3d", "axisymmetric"])
def test_one_sphere_scene_has_no_pair_kernel(geometry):
    sim, _, scopes = _rebound(geometry=geometry)
    assert sim.state.dem.pairs is None
    assert not (scopes & PAIR)
    assert "wall_contact" in scopes  # control: the wall kernel is there


def test_many_grain_scene_traces_the_pair_kernel_on_a_cell_list():
    sim, _, scopes = _names("inclined-plane", **SMALL_BED)
    assert PAIR <= scopes
    assert sim.state.dem.pairs.strategy == "cell"


def test_frictionless_scene_carries_no_tangential_history():
    sim, _, scopes = _names("collision", mu_c=0.0)
    assert sim.state.wall_hist is None and sim.state.pair_hist is None
    assert "tangential_update" not in scopes
    sim, _, scopes = _names("collision", mu_c=0.25)  # control
    assert sim.state.wall_hist is not None and "tangential_update" in scopes


def test_fluid_only_scene_contains_no_dem():
    sim, prims, scopes = _names("inclined-plane", grains=False, **SMALL_BED)
    assert sim.kind == "fluid"
    assert not (scopes & DEM)
    assert "body_force" in scopes and "fft" in prims


def test_scene_without_lubrication_has_no_lubrication_term():
    _, _, scopes = _rebound(lubrication=False)
    assert "lub_coeffs" not in scopes
    _, _, scopes = _rebound(lubrication=True)  # control
    assert "lub_coeffs" in scopes


def test_scene_effects_are_listed_and_match_the_assembly():
    spec = registry.get("inclined-plane")
    for kw, expect in [
        (dict(fluid=False), {"gravity", "wall_contact", "pair_contact", "friction", "rotation"}),
        (dict(grains=False), {"fluid", "advection", "body_force", "gravity"}),
    ]:
        assert set(spec.effect_names(spec.resolve(**kw))) == expect
    with pytest.raises(ValueError, match="nothing to simulate"):
        spec.effect_names(spec.resolve(fluid=False, grains=False))
    spec = registry.get("rebound")
    p = spec.resolve(resolution=6, t_end=0.05)
    assert make_simulation(spec.build(p)).effects == spec.effect_names(p)


def test_status_flags_an_unconverged_projection():
    """With ``solver='cg'`` the run's status flags a velocity whose divergence
    exceeds 10x the CG tolerance (the solve stopped at its cap) and passes
    a projected one."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from ibmdem_jax.core.results import RESULTS

    spec = registry.get("inclined-plane")
    p = spec.resolve(grains=False, solver="cg", **SMALL_BED)
    sim = make_simulation(spec.build(p))
    state = jax.jit(sim.step)(sim.state, sim.params)
    assert bool(sim.status(state) == RESULTS.successful)
    rng = np.random.default_rng(0)
    rough = tuple(jnp.asarray(rng.normal(size=c.shape)) for c in state.u)
    bad = type(state)(rough, state.p, state.rate_prev, state.t, state.step)
    assert bool(sim.status(bad) == RESULTS.cg_not_converged)

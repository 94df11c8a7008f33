"""Every stage of the coupled step's breakdown (``benchmarks/coupled.py``) is traced.

The breakdown attributes each op to the innermost ``jax.named_call`` scope of
its path; a stage renamed or dropped would silently move its time to
"other". So: each named stage the rebound (3D and axisymmetric) and
inclined-plane steps run appears in their jaxpr, and the benchmark's stage
table lists it. The profiler side is checked on a small jitted function:
the compiled module's op_name metadata carries the named_call path.
"""

import jax
import jax.numpy as jnp
import pytest

from benchmarks.coupled import GROUPS, STAGES
from benchmarks.op_profile import by_stage, hlo_scopes, stage_of
from ibmdem_jax.core.jaxpr import traced_names
from ibmdem_jax.coupling.assemble import make_simulation
from ibmdem_jax.scenes import registry

FLUID = {"advection_central", "implicit_solve", "projection", "navier_stokes_ab2"}
IBM = {"ibm_windows", "ibm_forcing", "ibm_implicit_solve", "internal_momentum"}
DEM = {"force_integration", "dem_substeps"}
SMALL_BED = dict(n_grains=12, resolution=5, length=4.0, width=3.0, height=5.0, t_end=0.01)


@pytest.mark.parametrize(
    "scene,kw",
    [
        ("rebound", dict(resolution=6, t_end=0.05, approach_length=0.0)),
        ("rebound", dict(resolution=6, t_end=0.05, approach_length=0.0, geometry="axisymmetric")),
        ("inclined-plane", SMALL_BED),
    ],
)
def test_each_stage_of_the_breakdown_is_traced(scene, kw):
    spec = registry.get(scene)
    sim = make_simulation(spec.build(spec.resolve(**kw)))
    _, scopes = traced_names(sim.step, sim.state, sim.params)
    expected = FLUID | IBM | DEM | {"ibm_dem_step"}
    if scene == "inclined-plane":
        expected |= {"body_force"}
    assert expected <= scopes, sorted(expected - scopes)
    assert expected <= set(STAGES), sorted(expected - set(STAGES))
    assert set(STAGES.values()) <= set(GROUPS)


def test_profiler_paths_carry_the_named_stages():
    """The compiled module's op_name of each op holds its named_call path, and
    :func:`by_stage` sums op times by the innermost listed scope."""

    def f(x):
        y = jax.named_call(lambda v: jnp.sin(v) * 2.0, name="ibm_forcing")(x)
        z = jax.named_call(lambda v: jnp.cumsum(v), name="dem_substeps")(y)
        return z + 1.0

    comp = jax.jit(f).lower(jnp.ones(64)).compile()
    scopes = hlo_scopes(comp.as_text())
    stages = {stage_of(p, STAGES) for p in scopes.values()}
    assert {"ibm_forcing", "dem_substeps"} <= stages
    assert stage_of("jit(f)/ibm_dem_step/navier_stokes_ab2/ibm_forcing/mul", STAGES) == (
        "ibm_forcing"
    )
    assert stage_of("jit(f)/while/body/copy", STAGES) == "other"
    times = {name: 1.0 for name in scopes}
    total = by_stage(times, scopes, STAGES)
    assert sum(total.values()) == len(scopes)

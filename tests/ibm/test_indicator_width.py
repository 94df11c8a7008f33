"""The indicator half-width and the forcing's stiffness as forcing-model
choices (``indicator_width``, ``penalty_c0``, ``penalty_advective``).

The half-width w of the smoothed volume fraction (``ibm.volume``) belongs to
the forcing model, and each scene's ``indicator_width`` [cells] sets it; it
is static (changing it recompiles). Checked here: it reaches the coupled
step, it is refused outside [0.25, 2.5] cells or where the indicator would
not fit the resolution (D/dx >= 4 w), and the physics it changes: the shell
of fluid that a diffuse interface drags after a velocity reversal.
"""

from __future__ import annotations

import pytest

from ibmdem_jax.coupling.forcing_models import PaperForcing, PenalisedForcing, forcing_model
from ibmdem_jax.scenes import registry


def test_scene_width_reaches_the_forcing_model():
    spec = registry.get("rebound")
    p = spec.resolve(resolution=16, indicator_width=0.5, penalty_c0=0.1, penalty_advective=0.0)
    f = spec.build(p).numerics.forcing
    assert isinstance(f, PenalisedForcing)
    assert (f.width, f.c0, f.advective) == (0.5, 0.1, 0.0)
    assert forcing_model("paper", 0.75) == PaperForcing(width=0.75)
    # the default is the calibrated 1.25 cells (ibm.forcing)
    assert spec.build(spec.resolve()).numerics.forcing.width == 1.25


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: PenalisedForcing(width=0.1), "indicator_width = 0.1"),
        (lambda: PaperForcing(width=3.0), "indicator_width = 3"),
        (lambda: PenalisedForcing(c0=0.0), "penalty_c0 = 0"),
        (lambda: PenalisedForcing(advective=-1.0), "penalty_advective = -1"),
        (lambda: registry.get("rebound").resolve(indicator_width=2.6), "indicator_width"),
    ],
)
def test_bad_width_or_c0_is_refused(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_width_too_wide_for_the_resolution_is_refused_at_build():
    spec = registry.get("rebound")
    p = spec.resolve(resolution=6, indicator_width=2.0)
    with pytest.raises(ValueError, match=r"indicator_width = 2 .*allowed \[0.25, 1.5\]"):
        spec.build(p)


def test_narrow_indicator_falls_short_of_the_stokes_drag():
    """The cost of a narrow indicator at the calibrated C0 = 0.3: the Stokes
    drag of the simple cubic array (D/dx 8, L/D 3, the forcing's calibration
    case) is -0.9% at the default w = 1.25 cells and -10.5% at w = 0.5
    (benchmarks/results/reversal_reaction_indicator.json). Asserted: the
    default within the calibration's 3% guard (tests/ibm/test_drag_periodic.py)
    and the narrow one below -7%."""
    import math

    from ibmdem_jax.scenes.drag_periodic import hasimoto

    spec = registry.get("drag-periodic")
    ref = hasimoto(math.pi / 6 / 27)
    k = {}
    for w in (1.25, 0.5):
        p = spec.resolve(resolution=8, box_over_d=3.0, indicator_width=w)
        k[w] = spec.run(spec.build(p), p, progress=False).metrics["drag_over_stokes"] / ref - 1
    assert abs(k[1.25]) < 3e-2, k
    assert k[0.5] < -7e-2, k


@pytest.mark.slow
def test_narrow_indicator_converges_the_reversal_reaction():
    """The St 152 sphere, 9.5 D above the floor of a 16 D cylinder
    (axisymmetric), has its velocity flipped from -u to +u; C_res(2 ms) is
    the impulse of the surface force after it over rho_f V 2u. With the
    default w = 1.25 cells the reaction is first order in dx (measured 1.17
    at D/dx 16, 1.05 at 24: benchmarks/results/reversal_reaction.json); with
    w = 0.5 cells the shell is thinner and the reaction is grid-converged
    already at D/dx 16 (measured 0.855 and 0.847), though its steady drag
    falls short (the test above). Asserted: the narrow
    indicator's D/dx 16 to 24 change is under a quarter of the default's,
    and its D/dx 16 reaction lies below the default's by more than its own
    grid change."""
    from benchmarks.reversal_reaction import free_reversal

    c = {w: [free_reversal(152, r, w)["C_res_2ms"] for r in (16, 24)] for w in (0.5, 1.25)}
    change = {w: abs(v[0] - v[1]) for w, v in c.items()}
    assert change[0.5] < 0.25 * change[1.25], c
    assert c[1.25][0] - c[0.5][0] > 4 * change[0.5], c

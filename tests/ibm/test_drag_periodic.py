"""Stokes drag of a periodic array of spheres (scene ``drag-periodic``).

Reference: Hasimoto 1959 / Sangani & Acrivos 1982 series for the simple
cubic array (reproduces Zick & Homsy 1982 to < 0.5 % at these solid
fractions):
    K = 1 / (1 - 1.7601 c^(1/3) + c - 1.5593 c^2 + 3.9799 c^(8/3) - 3.0734 c^(10/3)).
Stokes flow: advection off, Re = 1e-4. nu dt / dx^2 = 0.5 (Crank-Nicolson).
"""

import math

import pytest

from ibmdem_jax.scenes import registry


def _run(**kw):
    spec = registry.get("drag-periodic")
    p = spec.resolve(**kw)
    return spec.run(spec.build(p), p, progress=False).metrics


def test_hasimoto_formula_values():
    # Zick & Homsy 1982, table 2 (simple cubic): c = 0.027 -> K = 2.008 within 1 %
    spec = registry.get("drag-periodic")
    from ibmdem_jax.scenes.drag_periodic import hasimoto

    assert abs(hasimoto(0.027) / 2.008 - 1) < 1e-2
    assert spec.name == "drag-periodic"


def test_drag_independent_of_position_in_cell_d8():
    """Acceptance: at D/dx = 8, moving the centre across a cell changes the drag
    by < 1 % (measured 0.3 %)."""
    ks = [
        _run(resolution=8, box_over_d=3.0, offset=off)["drag_over_stokes"]
        for off in ((0.0, 0.0, 0.0), (0.5, 0.5, 0.5), (0.5, 0.0, 0.25))
    ]
    assert (max(ks) - min(ks)) / min(ks) < 1e-2
    # and already near Hasimoto at D/dx = 8 (calibration point, -1.3 %); 3 % guard
    c = math.pi / 6 / 27
    from ibmdem_jax.scenes.drag_periodic import hasimoto

    assert abs(ks[0] / hasimoto(c) - 1) < 3e-2


def test_translating_sphere_force_is_smooth_d8():
    """Acceptance: a sphere translated at constant velocity through the grid feels
    a force whose peak-to-peak oscillation is < 2 % of its mean. Re_D = 0.08 (so
    the flow is quasi-steady, Re_h = 0.01) with the fluid at rest on average;
    the sphere crosses > 1 cell during the measurement."""
    m = _run(
        resolution=8,
        box_over_d=3.0,
        U=0.0,
        sphere_velocity=0.08,
        viscous_times=40.0,
        measure_fraction=0.6,
    )
    assert m["cells_crossed"] > 1.0
    assert m["force_oscillation"] < 2e-2
    assert abs(m["drag_over_stokes"] / m["hasimoto"] - 1) < 3e-2


@pytest.mark.parametrize(
    "res", [pytest.param(12, marks=pytest.mark.slow), pytest.param(16, marks=pytest.mark.stress)]
)
@pytest.mark.parametrize("box", [3.0, 4.0])
def test_hasimoto_drag_d12_d16(res, box):
    """Acceptance: within 3 % of Hasimoto/Zick-Homsy at D/dx = 12, 16 and
    L/D = 3, 4 (measured +0.2 to +0.5 %)."""
    m = _run(resolution=res, box_over_d=box)
    assert m["reynolds"] < 0.1
    assert abs(m["drag_over_stokes"] / m["hasimoto"] - 1) < 3e-2

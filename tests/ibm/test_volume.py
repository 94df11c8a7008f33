"""Solid volume fraction: the sum of alpha matches the sphere volume.

Acceptance: within 1 % at D/dx >= 8 wherever the centre sits in a cell. The
indicator is exact in the continuum (ibm/volume.py), so the remaining error
is the midpoint-rule error of a C^2 profile (measured < 1e-3); we assert the
1 % acceptance and, as a regression guard on the construction, 2e-3.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.ibm import smoothed_fraction, volume_field, window_size


def _grid(res, dim=3, periodic=True):
    n = 3 * res
    bc = (("periodic", "periodic"),) * dim if periodic else (("no-slip", "no-slip"),) * dim
    return StaggeredGrid((n,) * dim, (3.0,) * dim, bc)


@pytest.mark.parametrize("res", [8, 12])
@pytest.mark.parametrize("component", [None, 0, 2])
@pytest.mark.parametrize("width", [1.25, 0.5])
def test_volume_matches_sphere_anywhere_in_cell(res, component, width):
    g = _grid(res)
    h = 1.0 / res
    W = window_size(g, 0.5, width)
    rng = np.random.default_rng(res)
    vol = (4 / 3) * math.pi * 0.5**3
    errs = []
    for _ in range(6):
        c = jnp.asarray([[1.5, 1.5, 1.5]] + rng.uniform(0, h, (1, 3)))
        a = volume_field(g, component, c, jnp.asarray([0.5]), W, width)
        errs.append(abs(float(a.sum()) * h**3 / vol - 1))
    # the 1 % acceptance at every width; at the default w = 1.25 cells also a
    # regression guard on the volume-corrected radius (measured max 8.3e-4).
    # At w = 0.5 the midpoint error grows as (h/w)^2 (measured max 9.0e-3),
    # so there the acceptance is the bound.
    bound = 2e-3 if width == 1.25 else 1e-2
    assert max(errs) < bound, (width, errs)


def test_disk_area_2d():
    res = 8
    g = _grid(res, dim=2)
    h = 1.0 / res
    W = window_size(g, 0.5)
    for off in ((0.0, 0.0), (0.31, 0.77), (0.5, 0.5)):
        c = jnp.asarray([[1.5 + off[0] * h, 1.5 + off[1] * h]])
        a = volume_field(g, None, c, jnp.asarray([0.5]), W)
        assert abs(float(a.sum()) * h * h / (math.pi * 0.25) - 1) < 1e-2


def test_window_is_local_and_wraps_periodic():
    """A sphere straddling the periodic boundary keeps its full volume; on a wall
    axis the part beyond the wall is cut (nodes outside the domain are invalid)."""
    res = 8
    h = 1.0 / res
    vol = (4 / 3) * math.pi * 0.5**3
    g = _grid(res)
    W = window_size(g, 0.5)
    assert W < g.shape[0]  # a window, not the grid
    a = volume_field(g, None, jnp.asarray([[0.1, 2.95, 1.5]]), jnp.asarray([0.5]), W)
    assert abs(float(a.sum()) * h**3 / vol - 1) < 1e-2
    gw = _grid(res, periodic=False)
    a = volume_field(gw, None, jnp.asarray([[1.5, 1.5, 0.0]]), jnp.asarray([0.5]), W)
    assert abs(float(a.sum()) * h**3 / vol - 0.5) < 1e-2  # half the sphere is inside


def test_alpha_smooth_in_position_and_radius():
    """Gradients of the total volume w.r.t. centre (0: translation invariance up
    to the quadrature error) and radius (the surface area 4 pi R^2) are finite."""
    res = 8
    g = _grid(res)
    h = 1.0 / res
    W = window_size(g, 0.5)

    def total(c, r):
        return jnp.sum(volume_field(g, None, c[None], r[None], W)) * h**3

    gc, gr = jax.grad(total, argnums=(0, 1))(jnp.asarray([1.5, 1.43, 1.52]), jnp.asarray(0.5))
    assert np.all(np.isfinite(gc)) and np.isfinite(gr)
    assert np.max(np.abs(gc)) < 1e-2 * 4 * math.pi * 0.25  # << the area scale
    assert abs(float(gr) / (4 * math.pi * 0.25) - 1) < 2e-2


def test_profile_limits():
    w = 0.1
    r = jnp.asarray([0.0, 0.2, 0.8, 1.0])
    a = smoothed_fraction(r**2, 0.5, w)
    assert float(a[0]) == 1.0 and float(a[1]) == 1.0 and float(a[2]) == 0.0

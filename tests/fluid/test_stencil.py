"""The gathered stencil copy matches the per-axis ghost rules of ``pad_all``."""

import itertools

import jax.numpy as jnp
import numpy as np
import pytest

from ibmdem_jax.fluid import StaggeredGrid
from ibmdem_jax.fluid.boundaries import Stencil, pad_all, periodic_shift

KINDS = [
    ("periodic", "periodic"),
    ("no-slip", "no-slip"),
    ("free-slip", "free-slip"),
    ("no-slip", "free-slip"),
]


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("width", [1, 2])
def test_stencil_views_match_pad_all(d, width):
    shape = (5, 6, 7)[:d]
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.standard_normal(shape))
    combos = list(itertools.product(KINDS, repeat=d))[:: 3 if d == 3 else 1]
    for bc in combos:
        grid = StaggeredGrid(shape, (1.0,) * d, bc)
        for role in [None, *range(d)]:
            s = Stencil(x, grid, role, width)
            ref = np.asarray(pad_all(x, grid, role, width))
            for offs in itertools.product(range(-width, width + 1), repeat=d):
                got = np.asarray(s.grid_view(s.at(dict(enumerate(offs)))))
                want = ref[tuple(slice(width + o, width + o + n) for o, n in zip(offs, shape))]
                np.testing.assert_array_equal(got, want, err_msg=f"{bc} role={role} {offs}")


@pytest.mark.parametrize("shape", [(1, 5), (4, 1), (3, 4, 5), (2, 3, 2)])
def test_periodic_shift_is_roll(shape):
    """The fused shift copies values, so it equals ``jnp.roll`` exactly."""
    x = jnp.asarray(np.random.default_rng(1).standard_normal(shape))
    for axis in range(len(shape)):
        for k in (1, -1):
            np.testing.assert_array_equal(periodic_shift(x, axis, k), jnp.roll(x, -k, axis))

"""Slab-decomposed spectral solves: the transforms local, one all-to-all each way.

XLA's SPMD partitioner cannot split an FFT along a sharded dimension: given a
field in slabs along grid axis ``a`` (``core.grid_sharding``), the one
multi-axis ``rfftn`` of :class:`~ibmdem_jax.fluid.spectral.SpectralSolver`
over the periodic axes is preceded by an all-gather of the whole field onto
every device, and every device then computes the whole transform.

:class:`SlabSpectralSolver` computes the same diagonalisation the way a slab
(1D) decomposition of a distributed FFT does (e.g. Pekurovsky 2012, SIAM J.
Sci. Comput. 34, C192, for the pencil generalisation):

1. in slabs along ``a`` (every other axis whole on each device): the real
   transforms of the wall axes (DCT-II, DST-II, dense eigenvectors), the
   ``rfft`` along the last periodic axis ``l`` and the FFTs along the other
   periodic axes but ``a``;
2. one transpose to slabs along a spectral axis ``b != a, l`` (a
   ``with_sharding_constraint``, which XLA lowers to one ``all-to-all``
   moving ``(P-1)/P`` of the complex spectrum out of each device);
3. the FFT along ``a``, now local; the eigenvalue division is pointwise.

The local stages run under ``jax.shard_map``: XLA gathers an FFT's operand
whole even when only an unsharded dimension is transformed (measured in the
compiled HLO, jax 0.10.2), so constraints alone do not keep them local.

The inverse runs the same steps backwards (a second all-to-all), so a solve
moves ``2 (P-1)/P`` spectra per device instead of gathering ``(P-1)/P`` of
the field for each transform and repeating the whole transform on every
device. Requirements (ValueError otherwise): ``a`` is a periodic axis other
than ``l`` (the ``rfft`` needs its whole real line), and some axis ``b``
other than ``a`` and ``l`` has a spectral length divisible by the device
count (3D grids: ``b`` is the third axis).

The numbers are those of :class:`SpectralSolver` to round-off (the same
one-dimensional transforms, grouped differently):
``tests/core/test_grid_sharding.py`` checks 1e-12 in float64. The fluid step
builds its solvers itself (``fluid.poisson.PressureSolver`` and
``HelmholtzSolver`` hold ``SpectralSolver`` instances), so this solver is
used by replacing those instances (``PressureSolver.spectral``,
``HelmholtzSolver.solvers``); see ``docs/multi_device_grid.md``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.sharding import NamedSharding, PartitionSpec

from ..fluid.spectral import SpectralSolver, dct2, dst2, idct2, idst2


def _spec(ndim: int, axis: int, name: str) -> PartitionSpec:
    s = [None] * ndim
    s[axis] = name
    return PartitionSpec(*s)


class SlabSpectralSolver(SpectralSolver):
    """:class:`SpectralSolver` with its transforms split over a one-axis mesh.

    Args:
        grid: the :class:`~ibmdem_jax.fluid.StaggeredGrid` (Cartesian, 3D).
        role: ``None`` (pressure) or the velocity component (Helmholtz).
        mesh: a one-axis mesh (``grid_sharding.grid_mesh``).
        axis: the grid axis of the physical slabs (static; changing recompiles).

    Attributes:
        axis: the physical slab axis ``a``; spectral_axis: ``b``.
    """

    def __init__(self, grid, role, mesh, axis: int = 0, force_kind: str | None = None):
        super().__init__(grid, role, force_kind)
        # the grid's own axis order throughout (the slabs are cut in it): no
        # wall-axes-first matrix layout
        self.matrix_layout = False
        self.perm = tuple(range(grid.ndim))
        self.spectral_eigenvalues = self.eigenvalues
        if grid.axisymmetric:
            raise ValueError("grid.geometry = 'axisymmetric'; allowed: 'cartesian'")
        if len(mesh.axis_names) != 1:
            raise ValueError(f"mesh.axis_names = {mesh.axis_names}; allowed: a one-axis mesh")
        name = mesh.axis_names[0]
        p = int(mesh.shape[name])
        per = self.periodic_axes
        if not per or axis not in per[:-1]:
            allowed = list(per[:-1])
            raise ValueError(
                f"axis = {axis}; allowed: a periodic axis other than the last one {allowed}"
            )
        last = per[-1]
        lengths = list(grid.shape)
        lengths[last] = grid.shape[last] // 2 + 1
        cands = [b for b in range(grid.ndim) if b not in (axis, last) and lengths[b] % p == 0]
        if not cands:
            raise ValueError(
                f"no spectral slab axis: grid.shape = {grid.shape} has no axis other than "
                f"{axis} and {last} whose length is a multiple of the {p} devices"
            )
        if grid.shape[axis] % p:
            raise ValueError(f"grid.shape[{axis}] = {grid.shape[axis]}; allowed: multiples of {p}")
        self.axis = axis
        self._mesh = mesh
        self.spectral_axis = cands[0]
        self._last = last
        self._others = tuple(c for c in per[:-1] if c != axis)
        self._phys = NamedSharding(mesh, _spec(grid.ndim, axis, name))
        self._spectral = NamedSharding(mesh, _spec(grid.ndim, self.spectral_axis, name))

    def _wall(self, x, inverse: bool):
        for a, kind in enumerate(self.kinds):
            if kind == "dct":
                x = idct2(x, a) if inverse else dct2(x, a)
            elif kind == "dst":
                x = idst2(x, a) if inverse else dst2(x, a)
            elif kind == "dense":
                m = (self._inv if inverse else self._fwd)[a].astype(x.dtype)
                x = jnp.moveaxis(jnp.tensordot(m, x, axes=(1, a)), 0, a)
        return x

    def _local(self, fn, spec: NamedSharding):
        """``fn`` on each device's own slab (``jax.shard_map``): XLA's
        partitioner gathers an FFT's operand whole even when the transformed
        dimension is not the sharded one, so the local stages are run
        per device explicitly."""
        return jax.shard_map(
            fn, mesh=self._mesh, in_specs=(spec.spec,), out_specs=spec.spec, check_vma=False
        )

    def _forward_local(self, x):
        x = jnp.fft.rfft(self._wall(x, inverse=False), axis=self._last)
        return jnp.fft.fftn(x, axes=self._others) if self._others else x

    def _inverse_local(self, X, dtype):
        if self._others:
            X = jnp.fft.ifftn(X, axes=self._others)
        X = jnp.fft.irfft(X, n=self.grid.shape[self._last], axis=self._last)
        return self._wall(X.astype(dtype), inverse=True)

    def forward(self, x, permuted: bool = False):
        if permuted:
            raise ValueError("permuted = True; the slab solver takes the grid's layout only")
        wsc = jax.lax.with_sharding_constraint
        x = self._local(self._forward_local, self._phys)(wsc(x, self._phys))
        x = wsc(x, self._spectral)  # the transpose: one all-to-all
        return self._local(lambda y: jnp.fft.fft(y, axis=self.axis), self._spectral)(x)

    def inverse(self, X, dtype):
        wsc = jax.lax.with_sharding_constraint
        X = wsc(X, self._spectral)
        X = self._local(lambda y: jnp.fft.ifft(y, axis=self.axis), self._spectral)(X)
        X = wsc(X, self._phys)  # the transpose back
        return self._local(lambda y: self._inverse_local(y, dtype), self._phys)(X)


def slab_solvers(pressure=None, helmholtz=None, *, mesh, axis: int = 0):
    """Swap the spectral solvers of a ``fluid.poisson.PressureSolver`` (method
    ``'fft'``) and/or a ``HelmholtzSolver`` for :class:`SlabSpectralSolver`
    ones on ``mesh`` (in place); returns ``(pressure, helmholtz)``."""
    if pressure is not None:
        if pressure.method != "fft":
            raise ValueError(f"pressure.method = {pressure.method!r}; allowed: 'fft'")
        pressure.spectral = SlabSpectralSolver(pressure.grid, None, mesh, axis)
    if helmholtz is not None:
        g = helmholtz.grid
        helmholtz.solvers = tuple(SlabSpectralSolver(g, a, mesh, axis) for a in range(g.ndim))
    return pressure, helmholtz

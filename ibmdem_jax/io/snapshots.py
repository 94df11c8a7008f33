"""Field snapshots: cell-centred fluid fields and the particles at one instant.

A :class:`Snapshot` holds, in simulation index order (axis 0 = x, or r on an
axisymmetric (r, z) grid; the last axis = z):

- ``fields["velocity"]`` ``(*cells, d)`` [m/s]: the staggered components
  averaged to the cell centres, ``u_c[i] = (u[i - 1/2] + u[i + 1/2]) / 2``
  along each component's own axis (the lower face of cell 0 is the periodic
  image, or zero on a wall and on the axis, where the normal velocity vanishes);
- ``fields["pressure"]`` ``(*cells,)`` [Pa] (already cell-centred);
- ``fields["solid_fraction"]`` ``(*cells,)``: the IBM volume fraction of the
  particles (0 in the fluid, 1 in the solid; :func:`ibmdem_jax.ibm.volume.volume_field`);
- ``particles``: ``"position"`` ``(n, d)`` [m], ``"velocity"`` ``(n, d)`` [m/s],
  ``"radius"`` ``(n,)`` [m].

In the run file each snapshot is the group ``/snapshots/NNNNNN`` (attrs ``step``,
``t``, ``phase``, ``spacing``, ``origin``, ``geometry``, ``ndim``) with
``fields/*`` and ``particles/*`` datasets in the layout ParaView reads through
the XDMF sidecar (:mod:`.xdmf`): grid axes reversed (z, y, x: XDMF's slowest
axis first) and vectors padded with zeros to 3 components, so that ParaView's
X is our x (r) and its Y our y (z in 2D). :func:`read_snapshots` undoes both.
Fields are chunked and gzip-compressed.
"""

from __future__ import annotations

import dataclasses

import h5py
import jax
import jax.numpy as jnp
import numpy as np

GZIP = 4


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """The fields and particles at one step (module doc for shapes and units)."""

    step: int
    t: float
    spacing: tuple
    origin: tuple
    geometry: str
    fields: dict
    particles: dict
    phase: str = ""

    @property
    def ndim(self) -> int:
        return len(self.spacing)

    @property
    def cells(self) -> tuple:
        p = self.fields.get("pressure")
        return tuple(p.shape) if p is not None else ()


def cell_centred(u: tuple, grid) -> jax.Array:
    """Staggered velocity components -> ``(*grid.shape, d)`` at the cell centres."""
    out = []
    for a, c in enumerate(u):
        if grid.periodic(a):
            lower = jnp.roll(c, 1, axis=a)
        else:
            pad = [(0, 0)] * c.ndim
            pad[a] = (1, 0)
            lower = jnp.pad(c, pad)[tuple(slice(0, n) for n in c.shape)]
        out.append(0.5 * (lower + c))
    return jnp.stack(out, axis=-1)


def _particles_of(state):
    dem = getattr(state, "dem", None)
    if dem is None:
        return None
    return getattr(dem, "particles", dem)


def make_snapshot_fn(grid, radius_max: float | None):
    """``snap(state) -> (fields, particles)`` (jitted) for coupled or fluid states on ``grid``."""
    from ..ibm.volume import volume_field, window_size

    W = window_size(grid, radius_max) if radius_max else 0

    @jax.jit
    def snap(state):
        fluid = getattr(state, "fluid", state)
        fields = {"velocity": cell_centred(fluid.u, grid), "pressure": fluid.p}
        parts = {}
        p = _particles_of(state)
        if p is not None:
            parts = {"position": p.pos, "velocity": p.vel, "radius": p.radius}
            fields["solid_fraction"] = volume_field(grid, None, p.pos, p.radius, W)
        else:
            fields["solid_fraction"] = jnp.zeros_like(fluid.p)
        return fields, parts

    return snap


def snapshot_of(snap, state, grid, step: int, t: float, phase: str = "") -> Snapshot:
    """Evaluate ``snap`` (:func:`make_snapshot_fn`) on ``state`` into a host :class:`Snapshot`."""
    fields, parts = snap(state)
    return Snapshot(
        step=int(step),
        t=float(t),
        spacing=tuple(float(h) for h in grid.spacing),
        origin=(0.0,) * grid.ndim,
        geometry=grid.geometry,
        fields={k: np.asarray(v) for k, v in fields.items()},
        particles={k: np.asarray(v) for k, v in parts.items()},
        phase=phase,
    )


def _pad3(v: np.ndarray) -> np.ndarray:
    if v.shape[-1] >= 3:
        return v
    pad = np.zeros(v.shape[:-1] + (3 - v.shape[-1],), v.dtype)
    return np.concatenate([v, pad], axis=-1)


def to_xdmf_layout(name: str, arr: np.ndarray, grid_ndim: int) -> np.ndarray:
    """A snapshot field in the stored layout: grid axes reversed, vectors padded to 3."""
    arr = np.asarray(arr)
    if arr.ndim == grid_ndim + 1:  # a vector field (*cells, d)
        perm = tuple(range(grid_ndim))[::-1] + (grid_ndim,)
        return np.ascontiguousarray(_pad3(np.transpose(arr, perm)))
    return np.ascontiguousarray(np.transpose(arr))


def from_xdmf_layout(arr: np.ndarray, grid_ndim: int) -> np.ndarray:
    arr = np.asarray(arr)
    if arr.ndim == grid_ndim + 1:
        perm = tuple(range(grid_ndim))[::-1] + (grid_ndim,)
        return np.transpose(arr, perm)[..., :grid_ndim]
    return np.transpose(arr)


def write_snapshots(parent: h5py.Group, snapshots) -> None:
    """``parent/snapshots/NNNNNN`` groups for ``snapshots`` (module doc)."""
    root = parent.create_group("snapshots")
    for i, s in enumerate(snapshots):
        g = root.create_group(f"{i:06d}")
        d = s.ndim
        g.attrs.update(
            step=int(s.step),
            t=float(s.t),
            phase=str(s.phase),
            spacing=np.asarray(s.spacing, float),
            origin=np.asarray(s.origin, float),
            geometry=str(s.geometry),
            ndim=d,
            layout="xdmf",
        )
        gf = g.create_group("fields")
        for k, v in s.fields.items():
            data = to_xdmf_layout(k, v, d)
            gf.create_dataset(k, data=data, chunks=True, compression="gzip", compression_opts=GZIP)
        gp = g.create_group("particles")
        for k, v in s.particles.items():
            v = np.asarray(v)
            gp.create_dataset(k, data=_pad3(v) if v.ndim == 2 else v)


def read_snapshots(source) -> list[Snapshot]:
    """The snapshots of a run file (a path or an open ``h5py.File``), in step order."""
    if not isinstance(source, h5py.Group):
        with h5py.File(source, "r") as f:
            return read_snapshots(f)
    if "snapshots" not in source:
        return []
    out = []
    for name in sorted(source["snapshots"]):
        g = source["snapshots"][name]
        d = int(g.attrs["ndim"])
        fields = {k: from_xdmf_layout(g["fields"][k][()], d) for k in g["fields"]}
        parts = {}
        for k in g["particles"]:
            v = g["particles"][k][()]
            parts[k] = v[:, :d] if v.ndim == 2 else v
        out.append(
            Snapshot(
                step=int(g.attrs["step"]),
                t=float(g.attrs["t"]),
                spacing=tuple(float(x) for x in g.attrs["spacing"]),
                origin=tuple(float(x) for x in g.attrs["origin"]),
                geometry=str(g.attrs["geometry"]),
                fields=fields,
                particles=parts,
                phase=str(g.attrs.get("phase", "")),
            )
        )
    return out

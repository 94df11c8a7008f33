"""Domain decomposition of one run: the fluid grid in slabs across devices.

Where :mod:`.sharding` splits a *batch* of independent runs, this module
splits *one* run: every grid-shaped leaf of a fluid or coupled state
(velocity components, pressure, the AB2 rate) is cut into ``P`` slabs along
one grid axis, ``NamedSharding(mesh, PartitionSpec('x', None, None))`` for
axis 0, and the jitted step is left to XLA's SPMD partitioner
(:func:`sharded_step`), which inserts the communication the step's
arithmetic needs: halo exchanges (``collective-permute``) for shifted
stencil reads, and all-gathers or all-to-alls where an operation needs data
along the sharded axis (the spectral pressure solve).

Rules (:func:`leaf_sharding`):

- **Grid leaves**: arrays whose leading ``d`` sizes are the grid shape
  ``(n_0, .., n_{d-1})``: split along grid ``axis`` (``n_axis`` must be a
  multiple of the device count ``P``, else ValueError).
- **Particle leaves**: arrays whose leading size is the particle count
  ``N`` (positions, velocities, forces, pair-contact histories per
  particle): split along that axis when ``particles='shard'`` and ``P``
  divides ``N``, replicated otherwise.
- Everything else (scalars, parameters, pair lists of another length) is
  replicated; non-array leaves are left as they are.

Placement never changes the arithmetic of the step, only where it runs and
what is communicated; the SPMD program computes the same floating-point
operations up to the order of reductions (sums over the grid, e.g. the
pressure's mean or the IBM force integrals, are split into per-slab partial
sums and an all-reduce), so results agree with the one-device run to
round-off (``tests/core/test_grid_sharding.py``: 1e-12 relative in float64).

Communication (:func:`collectives`) is read from the compiled HLO of the
step. ``docs/multi_device_grid.md`` gives the model and the measured bytes;
in short, XLA partitions shifted slices and rolls as halo exchanges but
gathers the whole field for a gather from a flat index table (the fluid's
ghost-padded stencil copy) and for every FFT (even along an unsharded
dimension), so the step as the fluid package writes it is distributed in
memory and in its pointwise work but gathers and repeats its stencil copies
and transforms on every device. :mod:`.slab_spectral` (local transforms and
all-to-all transposes) and :mod:`.halo` (stencils per slab with one halo
exchange) are the slab forms of those two.

Multi-host: after ``jax.distributed.initialize`` (the recipe in
:mod:`.sharding` and ``docs/multi_device.md``), :func:`grid_mesh` spans the
global ``jax.devices()`` and :func:`shard_tree` fills each process's slabs
from its own host copy, so every process must build the same initial state.
"""

from __future__ import annotations

import math
import re
from collections import Counter

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "x"
PARTICLE_MODES = ("shard", "replicate")


def grid_mesh(devices=None, axis: str = AXIS) -> Mesh:
    """One-axis mesh ``(axis,)`` over ``devices`` (default ``jax.devices()``),
    ``Auto`` axis type (:func:`~ibmdem_jax.core.sharding.one_axis_mesh`)."""
    from .sharding import one_axis_mesh

    return one_axis_mesh(devices, axis)


def _is_array(x) -> bool:
    return isinstance(x, (jax.Array, np.ndarray))


def _mesh_axis(mesh: Mesh) -> tuple[str, int]:
    if len(mesh.axis_names) != 1:
        raise ValueError(f"mesh.axis_names = {mesh.axis_names}; allowed: a one-axis mesh")
    name = mesh.axis_names[0]
    return name, int(mesh.shape[name])


def check_divisible(grid_shape: tuple, mesh: Mesh, axis: int = 0) -> None:
    """ValueError unless grid ``axis`` exists and its size is a multiple of the devices."""
    _, p = _mesh_axis(mesh)
    if not 0 <= axis < len(grid_shape):
        raise ValueError(f"axis = {axis}; allowed integers in [0, {len(grid_shape) - 1}]")
    if grid_shape[axis] % p:
        raise ValueError(
            f"grid.shape[{axis}] = {grid_shape[axis]} is not a multiple of the {p} devices; "
            f"allowed: multiples of {p}"
        )


def leaf_sharding(
    x,
    mesh: Mesh,
    grid_shape: tuple,
    *,
    axis: int = 0,
    n_particles: int | None = None,
    particles: str = "shard",
) -> NamedSharding:
    """The :class:`NamedSharding` of one array leaf under the module's rules."""
    name, p = _mesh_axis(mesh)
    d = len(grid_shape)
    shape = np.shape(x)
    if len(shape) >= d and tuple(shape[:d]) == tuple(grid_shape):
        spec = [None] * len(shape)
        spec[axis] = name
        return NamedSharding(mesh, PartitionSpec(*spec))
    if (
        particles == "shard"
        and n_particles is not None
        and len(shape) >= 1
        and shape[0] == n_particles
        and n_particles % p == 0
    ):
        return NamedSharding(mesh, PartitionSpec(name))
    return NamedSharding(mesh, PartitionSpec())


def tree_shardings(
    tree,
    mesh: Mesh,
    grid_shape: tuple,
    *,
    axis: int = 0,
    n_particles: int | None = None,
    particles: str = "shard",
):
    """The pytree of :class:`NamedSharding` of ``tree``'s array leaves (module
    rules); non-array leaves get the replicated sharding."""
    if particles not in PARTICLE_MODES:
        raise ValueError(f"particles = {particles!r}; choose one of {list(PARTICLE_MODES)}")
    check_divisible(tuple(grid_shape), mesh, axis)
    rep = NamedSharding(mesh, PartitionSpec())

    def one(x):
        if not _is_array(x):
            return rep
        return leaf_sharding(
            x, mesh, grid_shape, axis=axis, n_particles=n_particles, particles=particles
        )

    return jax.tree_util.tree_map(one, tree)


def shard_tree(tree, mesh: Mesh, grid_shape: tuple, **kw):
    """Place ``tree``'s array leaves with :func:`tree_shardings` (``jax.device_put``)."""
    sh = tree_shardings(tree, mesh, grid_shape, **kw)
    return jax.tree_util.tree_map(
        lambda x, s: jax.device_put(x, s) if _is_array(x) else x, tree, sh
    )


def fluid_layout(state) -> dict:
    """``grid_shape`` (the pressure's shape) of a ``FluidState`` or the fluid
    part of a ``CoupledState``, and ``n_particles`` of a coupled state."""
    fluid = getattr(state, "fluid", state)
    out = {"grid_shape": tuple(fluid.p.shape), "n_particles": None}
    if hasattr(state, "particles"):
        out["n_particles"] = int(state.particles.pos.shape[0])
    return out


def shard_fluid(state, mesh: Mesh, axis: int = 0):
    """A ``fluid.FluidState`` with its grid leaves in slabs along grid ``axis``."""
    return shard_tree(state, mesh, fluid_layout(state)["grid_shape"], axis=axis)


def shard_coupled(state, mesh: Mesh, axis: int = 0, particles: str = "shard"):
    """A ``coupling.CoupledState``: grid leaves in slabs along grid ``axis``,
    per-particle leaves split along the particle axis (``particles='shard'``,
    when the device count divides ``N``) or replicated."""
    return shard_tree(state, mesh, axis=axis, particles=particles, **fluid_layout(state))


def replicate(tree, mesh: Mesh):
    """Place every array leaf of ``tree`` whole on every device (parameters)."""
    rep = NamedSharding(mesh, PartitionSpec())
    return jax.tree_util.tree_map(lambda x: jax.device_put(x, rep) if _is_array(x) else x, tree)


def sharded_step(
    step_fn, mesh: Mesh, state, params=None, *, axis: int = 0, particles: str = "shard"
):
    """``jax.jit(step_fn)`` with the state in and out in the layout of
    :func:`shard_coupled` (or :func:`shard_fluid` for a fluid state) and the
    parameters replicated.

    The output state has the input's shardings, so the step can be iterated
    (or scanned) with no re-layout between steps. Static: the grid shape, the
    particle count, ``axis``, ``particles`` and the mesh; changing any of them
    recompiles.

    Args:
        step_fn: ``step_fn(state) -> state`` or ``step_fn(state, params) -> state``.
        mesh: a one-axis mesh (:func:`grid_mesh`).
        state: an example state (placed or not) giving the pytree structure and shapes.
        params: example parameters (``None``: ``step_fn`` takes the state alone).
        axis: the grid axis cut into slabs.
        particles: ``'shard'`` or ``'replicate'`` (module doc).

    Returns:
        the jitted step.
    """
    lay = fluid_layout(state)
    ss = tree_shardings(state, mesh, axis=axis, particles=particles, **lay)
    if params is None:
        return jax.jit(step_fn, in_shardings=(ss,), out_shardings=ss)
    ps = jax.tree_util.tree_map(lambda _: NamedSharding(mesh, PartitionSpec()), params)
    return jax.jit(step_fn, in_shardings=(ss, ps), out_shardings=ss)


# --- communication read from the compiled HLO --------------------------------

COLLECTIVES = ("all-gather", "all-reduce", "all-to-all", "collective-permute", "reduce-scatter")
_BYTES = {
    "f16": 2,
    "bf16": 2,
    "f32": 4,
    "f64": 8,
    "c64": 8,
    "c128": 16,
    "s32": 4,
    "u32": 4,
    "s64": 8,
    "u64": 8,
    "pred": 1,
    "s8": 1,
    "u8": 1,
    "s16": 2,
    "u16": 2,
}
_OP = re.compile(
    r"=\s*(?P<type>\([^=]*?\)|\S+)\s+(?P<op>" + "|".join(COLLECTIVES) + r")(?P<start>-start)?\("
)
_SHAPE = re.compile(r"\b([a-z]+\d*)\[([\d,]*)\]")


def _shapes(text: str, arrays_only: bool = False) -> list[int]:
    """Bytes of each shape in an HLO result type (a tuple gives several);
    ``arrays_only`` drops the scalars (the async forms' contexts)."""
    out = []
    for dtype, dims in _SHAPE.findall(text):
        if dtype in _BYTES and (dims or not arrays_only):
            size = math.prod(int(d) for d in dims.split(",") if d) if dims else 1
            out.append(size * _BYTES[dtype])
    return out


def _shape_bytes(text: str) -> int:
    return sum(_shapes(text))


def _result_bytes(typ: str, started: bool) -> int:
    """Bytes of a collective's result. The asynchronous ``*-start`` forms (GPU)
    return ``(operands, results[, scalar contexts])``: only the results count."""
    if not started or not typ.startswith("("):
        return _shape_bytes(typ)
    sizes = _shapes(typ, arrays_only=True)
    return sum(sizes[len(sizes) // 2 :])


def collectives(hlo_text: str, n_devices: int) -> dict:
    """Count the collectives of a compiled (SPMD-partitioned) HLO module and
    estimate the bytes each device receives per execution.

    Shapes in partitioned HLO are per device. Bytes received per device, for
    ``P = n_devices`` and result size ``S`` (bytes): ``collective-permute``
    ``S`` (the halo it receives); ``all-gather`` ``S (P-1)/P`` (the other
    slabs of the gathered array); ``all-to-all`` ``S (P-1)/P`` (all but its
    own block); ``all-reduce`` ``2 S (P-1)/P`` (ring reduce-scatter plus
    all-gather); ``reduce-scatter`` ``S (P-1)`` (its block from each other
    device). Each op is counted once as written: an op inside a loop body
    (the DEM substeps' scan) counts once, not once per iteration. The
    asynchronous ``*-start`` forms count once, by their results; their
    ``*-done`` halves are not counted.

    Returns:
        ``{'count': {op: n}, 'bytes': {op: bytes}, 'total_bytes': bytes,
        'largest': [(op, result type, bytes), ...]}`` (the ten largest).
    """
    p = int(n_devices)
    one = 0.0 if p == 1 else 1.0  # one device: a self-permute moves nothing
    factor = {
        "collective-permute": one,
        "all-gather": (p - 1) / p,
        "all-to-all": (p - 1) / p,
        "all-reduce": 2 * (p - 1) / p,
        "reduce-scatter": float(p - 1),
    }
    count, nbytes, ops = Counter(), Counter(), []
    for m in _OP.finditer(hlo_text):
        op, typ = m.group("op"), m.group("type")
        b = _result_bytes(typ, bool(m.group("start"))) * factor[op]
        count[op] += 1
        nbytes[op] += b
        ops.append((op, typ, b))
    ops.sort(key=lambda t: -t[2])
    return {
        "count": dict(count),
        "bytes": {k: float(v) for k, v in nbytes.items()},
        "total_bytes": float(sum(nbytes.values())),
        "largest": ops[:10],
    }


def step_collectives(jitted, *args, n_devices: int | None = None) -> dict:
    """:func:`collectives` of ``jitted.lower(*args).compile()`` (``n_devices``
    defaults to the device count of the first argument's first leaf)."""
    hlo = jitted.lower(*args).compile().as_text()
    if n_devices is None:
        leaf = jax.tree_util.tree_leaves(args)[0]
        n_devices = len(leaf.sharding.device_set)
    return collectives(hlo, n_devices)

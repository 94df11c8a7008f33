"""Data-parallel placement of a batch (its leading axis) across devices.

A batched run (``scenes.batch``) stacks its members along axis 0 of every
leaf of the parameter and state pytrees and maps the step over that axis.
:func:`shard_batch` places that axis across a one-dimensional
:class:`jax.sharding.Mesh` (axis ``'batch'``) with
``NamedSharding(mesh, PartitionSpec('batch'))``; :func:`batch_map` is the
``jax.vmap`` of a step run by :func:`jax.shard_map` on each device's own
members, so every jitted chunk of a rollout runs SPMD, each device advancing
``padded / n_devices`` members with no communication (the members are
independent). Only what a host reads back is gathered (:func:`replicated`).

Rules:

- **Batched leaves**: array leaves (``jax.Array`` or ``np.ndarray``) with
  ``ndim >= 1`` whose leading size is the batch size ``n``. Other array
  leaves (scalars, other leading sizes) are *replicated* on every device of
  the mesh; non-array leaves (Python scalars, ``None``) are left as they are.
- **Padding**: a mesh axis must divide the sharded axis, so a batch of ``n``
  members is padded to ``padded = ceil(n / n_devices) * n_devices`` by
  repeating the last member. The padded members run like the others (the
  batch costs ``padded / n`` of the unpadded one) and :func:`unpad` drops
  them; ``scenes.batch.simulate_batch`` drops them from its series and
  metrics.
- **One device**: the mesh has one device, nothing is padded and placing is a
  transfer to that device; the numbers are those of the plain vmapped run.

Multi-host (several processes, one per host): call
``jax.distributed.initialize(coordinator_address="host0:1234",
num_processes=P, process_id=i)`` in every process before any other JAX call.
Each process then sees its local devices in ``jax.local_devices()`` and all
of them in ``jax.devices()``; :func:`batch_mesh` spans the global devices.
:func:`jax.device_put` onto a mesh that spans several processes fills each
process's own shards from its host copy (NumPy or uncommitted arrays; it
asserts that the copies agree), so every process must run the same program
with identical inputs (the same parameter sets in the same order, the same
static choices, the same ``devices`` list). A host can read back
(``np.asarray``) only arrays that are fully replicated (:func:`replicated`)
or held by its own devices, and a jitted function may close over only such
arrays (JAX embeds closed-over arrays as constants): place those with
``shard_batch(..., replicate=True)``. ``docs/multi_device.md`` gives the
recipe, what was tested (virtual CPU devices only: 4 in one process, and
2 processes of 2 on one machine), and the
``XLA_FLAGS=--xla_force_host_platform_device_count=N`` way to get ``N``
virtual CPU devices in one process.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "batch"


@dataclasses.dataclass(frozen=True)
class BatchLayout:
    """Where a padded batch lives.

    Attributes:
        mesh: the one-axis (``'batch'``) device mesh.
        size: the number of real members ``n``.
        padded: the placed batch size, the smallest multiple of the device
            count ``>= n``; members ``n .. padded - 1`` repeat member ``n - 1``.
    """

    mesh: Mesh
    size: int
    padded: int

    @property
    def sharded(self) -> NamedSharding:
        """``NamedSharding(mesh, PartitionSpec('batch'))``: axis 0 split across devices."""
        return NamedSharding(self.mesh, PartitionSpec(AXIS))

    @property
    def replicated(self) -> NamedSharding:
        """``NamedSharding(mesh, PartitionSpec())``: a full copy on every device."""
        return NamedSharding(self.mesh, PartitionSpec())


def one_axis_mesh(devices, name: str) -> Mesh:
    """One-axis mesh ``(name,)`` over ``devices`` (default ``jax.devices()``,
    all global devices). The axis type is ``Auto``: shardings are propagated
    by the compiler through unannotated code (``jax.make_mesh``'s default in
    jax 0.10 is ``Explicit``, which refuses the fluid's flat gathers)."""
    devices = list(jax.devices() if devices is None else devices)
    if not devices:
        raise ValueError("devices = []; allowed: one or more jax devices")
    axis_type = getattr(jax.sharding, "AxisType", None)
    kw = {} if axis_type is None else {"axis_types": (axis_type.Auto,)}
    if hasattr(jax, "make_mesh"):
        return jax.make_mesh((len(devices),), (name,), devices=devices, **kw)
    return Mesh(np.array(devices), (name,), **kw)


def batch_mesh(devices=None) -> Mesh:
    """One-axis mesh ``('batch',)`` over ``devices`` (:func:`one_axis_mesh`)."""
    return one_axis_mesh(devices, AXIS)


def padded_size(n: int, n_devices: int) -> int:
    """The smallest multiple of ``n_devices`` that is ``>= n``."""
    return int(math.ceil(n / n_devices)) * n_devices


def _is_array(x) -> bool:
    return isinstance(x, (jax.Array, np.ndarray))


def _batched(x, n: int, axis: int = 0) -> bool:
    return _is_array(x) and x.ndim > axis and x.shape[axis] == n


def shard_batch(
    tree,
    devices=None,
    *,
    size: int | None = None,
    mesh: Mesh | None = None,
    replicate: bool = False,
):
    """Pad and place a batched pytree across ``devices`` (module doc).

    Args:
        tree: pytree whose batched leaves have leading size ``size``.
        devices: the devices (default: all, ``jax.devices()``); ignored when
            ``mesh`` is given.
        size: the batch size ``n`` (default: the leading size of the first
            array leaf with ``ndim >= 1``).
        mesh: a mesh from :func:`batch_mesh` to reuse.
        replicate: pad the batched leaves but keep a full copy of them on every
            device. For small leaves that a jitted function closes over rather
            than takes as arguments: JAX embeds a closed-over array as a
            constant, which each process must be able to read whole.

    Returns:
        ``(placed, layout)``: the pytree with batched leaves of leading size
        ``layout.padded`` sharded along ``'batch'`` (replicated if
        ``replicate``) and the other array leaves replicated, and the
        :class:`BatchLayout`.
    """
    mesh = batch_mesh(devices) if mesh is None else mesh
    leaves = [x for x in jax.tree_util.tree_leaves(tree) if _is_array(x) and x.ndim >= 1]
    if size is None:
        if not leaves:
            raise ValueError("tree has no array leaf with a leading (batch) axis")
        size = int(leaves[0].shape[0])
    if size < 1:
        raise ValueError(f"size = {size}; allowed: >= 1")
    layout = BatchLayout(mesh, int(size), padded_size(size, mesh.devices.size))
    extra = layout.padded - layout.size

    def place(x):
        if not _is_array(x):
            return x
        if not _batched(x, layout.size):
            return jax.device_put(x, layout.replicated)
        if extra:
            x = jnp.concatenate([x, jnp.repeat(x[-1:], extra, axis=0)], axis=0)
        return jax.device_put(x, layout.replicated if replicate else layout.sharded)

    return jax.tree_util.tree_map(place, tree), layout


def unpad(tree, layout: BatchLayout, axis: int = 0):
    """Drop the padded members: every array leaf whose ``axis`` has size
    ``layout.padded`` is cut to its first ``layout.size`` entries along it
    (``axis=1`` for scanned series of shape ``(steps, padded, ...)``)."""
    if layout.padded == layout.size:
        return tree
    cut = (slice(None),) * axis + (slice(0, layout.size),)
    return jax.tree_util.tree_map(lambda x: x[cut] if _batched(x, layout.padded, axis) else x, tree)


def _leading(x, padded: int) -> bool:
    return np.ndim(x) >= 1 and np.shape(x)[0] == padded


def batch_map(fn, layout: BatchLayout):
    """``jax.vmap(fn)`` over the leading axis, each device running it on its own
    members (:func:`jax.shard_map` over ``layout.mesh``).

    Arguments whose leaves have leading size ``layout.padded`` are mapped
    (``PartitionSpec('batch')``, vmap axis 0), other leaves are replicated and
    broadcast (vmap axis ``None``); every output is batched. Unlike leaving the
    partitioning of a vmapped function to the compiler, which may gather a
    batched operand onto every device for an operation it cannot split (e.g.
    an FFT along the trailing axes), this runs each member's arithmetic on
    the device that holds it with no communication.
    """

    def mapped(*args):
        lead = jax.tree_util.tree_map(lambda x: _leading(x, layout.padded), args)
        vfn = jax.vmap(fn, in_axes=jax.tree_util.tree_map(lambda b: 0 if b else None, lead))
        batch, whole = layout.sharded.spec, layout.replicated.spec
        in_specs = jax.tree_util.tree_map(lambda b: batch if b else whole, lead)
        out_specs = jax.tree_util.tree_map(lambda _: batch, jax.eval_shape(vfn, *args))
        # check_vma=False: the step's own scans start from unvarying constants
        smap = jax.shard_map(
            vfn, mesh=layout.mesh, in_specs=in_specs, out_specs=out_specs, check_vma=False
        )
        return smap(*args)

    return mapped


def replicated(tree, layout: BatchLayout):
    """Inside ``jit``: constrain every array leaf of ``tree`` to be replicated
    on all devices of the mesh (an all-gather), so that each host can read it
    back whole (needed on several hosts, harmless on one)."""
    return jax.tree_util.tree_map(
        lambda x: jax.lax.with_sharding_constraint(x, layout.replicated) if _is_array(x) else x,
        tree,
    )

"""State pytrees in run files: leaves by ``jax.tree_util.keystr`` path.

:func:`write_state` stores every leaf of a state as the dataset
``/state/<path>`` (``path`` = ``keystr`` of its key path, ``/`` escaped as
``%2F``), with the leaf's dtype and shape. :func:`restore_state` rebuilds a
state for a resumed run: the tree structure comes from a freshly assembled
state of the same scene, the leaves (and their shapes: a neighbour-list
reallocation may have grown them) from the file. A pair list's static cell
capacity, which a reallocation may also change, is stored as the attribute
``pairs_cell_capacity`` and put back.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import h5py
import jax
import jax.numpy as jnp
import numpy as np


def _escape(path: str) -> str:
    return path.replace("%", "%25").replace("/", "%2F")


def _unescape(name: str) -> str:
    return name.replace("%2F", "/").replace("%25", "%")


def state_leaves(state) -> dict:
    """``{keystr path: np.ndarray}`` of a pytree (a dict of arrays passes through)."""
    if isinstance(state, dict) and all(isinstance(k, str) for k in state):
        return {k: np.asarray(v) for k, v in state.items()}
    flat = jax.tree_util.tree_flatten_with_path(state)[0]
    return {jax.tree_util.keystr(p): np.asarray(x) for p, x in flat}


def _pairs(state):
    dem = getattr(state, "dem", state)
    return getattr(dem, "pairs", None)


def write_state(group: h5py.Group, state) -> None:
    for path, arr in state_leaves(state).items():
        group.create_dataset(_escape(path), data=arr)
    pl = _pairs(state)
    if pl is not None and hasattr(pl, "cell_capacity"):
        group.attrs["pairs_cell_capacity"] = int(pl.cell_capacity)


def read_state(group: h5py.Group) -> dict:
    """``{keystr path: np.ndarray}``; the pair list's cell capacity under the key
    ``"#pairs_cell_capacity"`` when stored."""
    out = {_unescape(k): group[k][()] for k in group}
    if "pairs_cell_capacity" in group.attrs:
        out["#pairs_cell_capacity"] = int(group.attrs["pairs_cell_capacity"])
    return out


def restore_state(fresh, leaves: dict):
    """``fresh``'s tree with the leaves of ``leaves`` (paths must match; module doc).

    Raises ValueError naming a path the file lacks or a dtype that differs.
    """
    cap = leaves.get("#pairs_cell_capacity")
    pl = _pairs(fresh)
    if cap is not None and pl is not None and pl.cell_capacity != cap:
        new = dataclasses.replace(pl, cell_capacity=int(cap))
        where = (lambda s: s.dem.pairs) if hasattr(fresh, "dem") else (lambda s: s.pairs)
        fresh = eqx.tree_at(where, fresh, new)
    flat, treedef = jax.tree_util.tree_flatten_with_path(fresh)
    out = []
    for path, ref in flat:
        key = jax.tree_util.keystr(path)
        if key not in leaves:
            raise ValueError(f"state leaf {key!r} is missing from the checkpoint")
        arr = np.asarray(leaves[key])
        if arr.dtype != np.dtype(ref.dtype):
            raise ValueError(
                f"state leaf {key!r} has dtype {arr.dtype} in the checkpoint, "
                f"{np.dtype(ref.dtype)} in the rebuilt run"
            )
        out.append(jnp.asarray(arr))
    return jax.tree_util.tree_unflatten(treedef, out)

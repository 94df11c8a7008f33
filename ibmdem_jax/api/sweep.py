"""Parameter sweeps: :func:`sweep` runs a scene over lists of parameter values.

``ib.sweep("rebound", mu=[0.1, 0.05, 0.02], resolution=6, geometry="axisymmetric")``
runs three members. List-valued keywords are swept (zipped, equal lengths; or
their Cartesian product with ``product=True``), every other keyword is shared;
a tuple parameter (``box``) is given as a tuple, a list of tuples sweeps it.
Every member is resolved and validated before anything runs.

A batchable scene (one whose :class:`~ibmdem_jax.scenes.registry.SceneSpec`
declares ``static_keys``, ``observe`` and ``metrics``: settling, rebound) runs
all members in one vmapped, sharded rollout,
:func:`~ibmdem_jax.scenes.batch.simulate_batch`, when no swept key is a static
one (a grid or a static choice) and the resolved tier is run: the members share
the smallest of their own time steps (module doc of :mod:`~ibmdem_jax.scenes.batch`)
and report the scene's own metrics at that ``dt``; a member that stops (a
non-finite or out-of-bounds state) keeps its last good state and series, no
metrics, and why it stopped in ``Result.stopped``, while the others run to
their end. Other sweeps run one :func:`~ibmdem_jax.api.result.run` per
member, each at its own ``dt``.
"""

from __future__ import annotations

import dataclasses
import itertools
import pathlib
import time

import numpy as np

from .files import read_extras, read_sweep, write_sweep
from .result import Result, get_spec, resolve, run_resolved


@dataclasses.dataclass(repr=False)
class SweepResult:
    """The members of a sweep.

    Attributes:
        scene: the scene name.
        members: one :class:`~ibmdem_jax.api.result.Result` per member, in
            sweep order.
        swept: the swept parameter names.
        info: ``batched`` (one vmapped rollout or not), ``wall_s`` [s] (the
            whole sweep) and, when batched, the shared ``dt`` [s], ``n_sub``,
            ``n_steps``, ``n_pre`` and ``n_devices``.
    """

    scene: str
    members: list
    swept: tuple
    info: dict = dataclasses.field(default_factory=dict)

    @property
    def metrics(self) -> list[dict]:
        return [m.metrics for m in self.members]

    @property
    def params(self) -> list[dict]:
        return [m.params for m in self.members]

    def table(self) -> list[dict]:
        """One row a member: the swept values, then the metrics."""
        return [{**{k: m.params[k] for k in self.swept}, **m.metrics} for m in self.members]

    def save(self, path) -> pathlib.Path:
        """Write one sweep file (:mod:`.files`: each member in the run-file layout)."""
        return write_sweep(path, self.scene, self.swept, self.info, self.members)

    @classmethod
    def load(cls, path) -> SweepResult:
        from ..io.hdf5 import read_run

        scene, swept, info, paths, tmp = read_sweep(path)
        with tmp:
            members = [Result.from_file(read_run(p), read_extras(p)) for p in paths]
        return cls(scene, members, swept, info)

    def plot(self, out=None) -> list[pathlib.Path]:
        """The sweep's figures (:func:`ibmdem_jax.plots.plot_run`: restitution
        against St for a rebound sweep) in the folder ``out`` (default: the
        working directory)."""
        from ..plots import plot_run

        return [pathlib.Path(p) for p in plot_run(self, "." if out is None else out)]

    def __len__(self) -> int:
        return len(self.members)

    def __getitem__(self, i) -> Result:
        return self.members[i]

    def __iter__(self):
        return iter(self.members)

    def __repr__(self) -> str:
        how = "one batched rollout" if self.info.get("batched") else "one run each"
        lines = [f"SweepResult({self.scene!r}, {len(self.members)} members, {how})"]
        for row in self.table()[:20]:
            cells = [f"{k}={_short(v)}" for k, v in row.items() if k in self.swept]
            keys = [k for k in ("restitution", "stokes", "l2_error") if k in row]
            cells += [f"{k}={_short(row[k])}" for k in keys]
            lines.append("  " + ", ".join(cells))
        return "\n".join(lines)


def _short(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def member_values(values: dict, product: bool) -> tuple[tuple, list[dict]]:
    """``(swept keys, one override dict a member)`` from the keywords of
    :func:`sweep` (lists swept, zipped or as a product; the rest shared)."""
    swept = tuple(k for k, v in values.items() if isinstance(v, list))
    if not swept:
        raise ValueError(
            f"sweep needs at least one list-valued keyword to sweep; got {sorted(values)}"
        )
    lengths = {k: len(values[k]) for k in swept}
    if min(lengths.values()) == 0:
        raise ValueError(f"swept lists must not be empty; lengths {lengths}")
    if not product and len(set(lengths.values())) > 1:
        raise ValueError(
            f"swept lists differ in length {lengths}; give equal lengths (zipped) "
            "or product=True (every combination)"
        )
    shared = {k: v for k, v in values.items() if k not in swept}
    lists = [values[k] for k in swept]
    combos = itertools.product(*lists) if product else zip(*lists)
    return swept, [dict(shared, **dict(zip(swept, c))) for c in combos]


def _batchable(spec, swept: tuple, param_sets: list[dict]) -> bool:
    return (
        spec.batchable
        and not set(swept) & set(spec.static_keys)
        and param_sets[0].get("tier", "resolved") == "resolved"
    )


def _member_state(state, i: int, n: int):
    import jax

    def cut(x):
        x = np.asarray(x)
        return x[i] if x.ndim >= 1 and x.shape[0] == n else x

    return jax.tree_util.tree_map(cut, state)


def run_batch(spec, param_sets: list[dict], *, progress: bool, devices=None):
    """``(members, info)``: the members of one vmapped rollout as :class:`Result`."""
    from ..core.sharding import unpad
    from ..scenes.batch import simulate_batch
    from .result import device, versions

    t0 = time.perf_counter()
    series, metrics, raw = simulate_batch(spec.name, param_sets, progress=progress, devices=devices)
    wall = time.perf_counter() - t0
    n = len(param_sets)
    state = unpad(raw["state"], raw["layout"])
    attrs = {"dt": raw["dt"], "substeps": raw["n_sub"]}
    if raw["grid"] is not None:
        attrs = {"spacing": raw["grid"].spacing, "bc": str(raw["grid"].bc), **attrs}
    vers, dev = versions(), device()
    failed = {err.member: err for err in raw.get("failures", ())}
    members = []
    for i, p in enumerate(param_sets):
        err = failed.get(i)
        members.append(
            Result(
                scene=spec.name,
                params=dict(p),
                metrics=dict(metrics[i] or {}),
                series={k: np.asarray(v) for k, v in series[i].items()},
                state=_member_state(state, i, n),
                stopped=None if err is None else err.record(),
                effects=spec.effect_names(p),
                steps=int(raw["n_steps"]) if err is None else err.step - 1,
                wall_s=wall,
                attrs=dict(attrs),
                versions=vers,
                device=dev,
            )
        )
    info = {k: raw[k] for k in ("dt", "n_sub", "n_steps", "n_pre")}
    info.update(n_devices=int(raw["layout"].mesh.size), wall_s=wall)
    return members, info


def sweep(
    scene: str,
    *,
    product: bool = False,
    progress: bool = False,
    devices=None,
    batch: bool | None = None,
    **values,
) -> SweepResult:
    """Run ``scene`` over the list-valued keywords of ``values`` (module doc).

    Args:
        scene: a scene name.
        product: sweep every combination of the lists (default: zip them).
        progress: progress bars.
        devices: the devices a batched sweep is split across (default: all).
        batch: force one vmapped rollout (True; a scene or sweep that cannot
            batch raises ``ValueError``) or one run per member (False);
            default: batched where the module doc says so.
        **values: parameter values; lists are swept.

    Returns:
        a :class:`SweepResult`; in a batched sweep each member's ``wall_s`` is
        the whole rollout's (the members ran together).
    """
    spec = get_spec(scene)
    swept, overrides = member_values(values, product)
    param_sets = [resolve(spec, o) for o in overrides]
    batched = _batchable(spec, swept, param_sets) if batch is None else bool(batch)
    t0 = time.perf_counter()
    if batched:
        members, info = run_batch(spec, param_sets, progress=progress, devices=devices)
    else:
        members = [run_resolved(spec, p, progress=progress) for p in param_sets]
        info = {}
    info.update(batched=batched, wall_s=time.perf_counter() - t0)
    return SweepResult(spec.name, members, swept, info)

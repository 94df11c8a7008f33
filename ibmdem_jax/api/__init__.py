"""The Python API: a scene run in a few lines, the same code path as ``ibmdem run``.

    import ibmdem_jax as ib
    r = ib.run("rebound", resolution=12, geometry="axisymmetric")
    r.metrics["restitution"], r.series["t"], r.save("rebound.h5")
    s = ib.sweep("rebound", mu=[0.1, 0.05, 0.02], resolution=6, geometry="axisymmetric")
    s.table()
    print(ib.scenes())

- :func:`run` -> :class:`Result`: keyword overrides validated as ``--set``
  (:meth:`~ibmdem_jax.scenes.registry.SceneSpec.resolve`);
- :func:`sweep` -> :class:`SweepResult`: list-valued keywords swept, one
  vmapped rollout (:func:`~ibmdem_jax.scenes.batch.simulate_batch`) where the
  scene allows it;
- :func:`load` reads a run or sweep file back;
- :func:`scenes` lists the scenes with their parameters, units and ranges.

Bad input (unknown scene, unknown key, bad type or value) raises ``ValueError``
naming the field, the value and what is allowed.
"""

from .catalogue import ParamInfo, SceneInfo, scenes
from .result import Result, load, resume, run
from .sweep import SweepResult, sweep

__all__ = [
    "ParamInfo",
    "Result",
    "SceneInfo",
    "SweepResult",
    "load",
    "resume",
    "run",
    "scenes",
    "sweep",
]

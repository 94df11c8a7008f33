"""Runnable scenes. Each module registers a :class:`~.registry.SceneSpec`.

The package is also callable: ``ibmdem_jax.scenes()`` is
:func:`ibmdem_jax.api.scenes` (the scene listing of the Python API), because
importing this subpackage binds the name ``scenes`` of :mod:`ibmdem_jax` to it.
"""

import importlib
import sys
import types

_MODULES = (
    "taylor_green",
    "poiseuille",
    "collision",
    "drag_periodic",
    "settling",
    "rebound",
    "inclined_plane",
)


def _load_all():
    for mod in _MODULES:
        try:
            importlib.import_module(f"{__name__}.{mod}")
        except ModuleNotFoundError as err:
            if err.name != f"{__name__}.{mod}":
                raise


class _ScenesPackage(types.ModuleType):
    """This package as a module that ``ibmdem_jax.scenes()`` can call."""

    def __call__(self):
        from ..api.catalogue import scenes

        return scenes()


sys.modules[__name__].__class__ = _ScenesPackage

"""Runnable scenes. Each module registers a :class:`~.registry.SceneSpec`."""

import importlib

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

"""fricoll: frictional-collisional granular suspension flows, theory and OpenFOAM cases.

The Python API (:mod:`fricoll.api`): ``fricoll.load_scene``, ``fricoll.run``, ``fricoll.Result``,
imported on first use so that ``import fricoll`` (and ``fricoll --help``) stays fast.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["Result", "__version__", "example_scenes", "load_scene", "run"]


def __getattr__(name: str) -> Any:
    if name in ("load_scene", "run", "Result", "example_scenes"):
        from fricoll import api

        return getattr(api, name)
    raise AttributeError(f"module 'fricoll' has no attribute {name!r}")

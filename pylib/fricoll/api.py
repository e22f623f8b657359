"""The Python API for scripts and notebooks: load a scene, change it, run it.

This wing sits above ``core``, ``solvers``, ``foam`` and ``post``; ``studies`` and ``cli`` use it.
"""

from __future__ import annotations

from fricoll.foam.column import run_scene

__all__ = ["run_scene"]

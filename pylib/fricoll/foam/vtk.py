"""VTK output on request (``fricoll run --vtk``): foamToVTK, read back with meshio.

Skipped by default: the validation reads OpenFOAM's ASCII fields directly, at full precision,
while VTK readers give float32 cell data. This is for users who post-process in ParaView/pyvista.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.runner import run_app


def write_vtk(env: FoamEnvironment, case: Path) -> Path:
    """Run foamToVTK on the latest time of ``case``; return the internal-mesh .vtu/.vtk file."""
    run_app(env, "foamToVTK", case, args=("-latestTime",))
    vtk = case / "VTK"
    files = sorted(p for p in vtk.glob("*.vt[uk]") if p.is_file())
    if not files:
        files = sorted(p for p in vtk.rglob("internal.vt[uk]"))
    if not files:
        raise FricollError(f"foamToVTK wrote no internal mesh file under {vtk}")
    return files[-1]


def check_vtk(path: Path, u_exact: np.ndarray) -> dict[str, Any]:
    """Read the VTK internal mesh with meshio; compare its U with the exact ASCII values."""
    import meshio

    mesh = meshio.read(path)
    u = np.concatenate([np.asarray(block)[:, 0] for block in mesh.cell_data["U"]])
    if u.size != u_exact.size:
        raise FricollError(f"{path}: {u.size} cells, expected {u_exact.size}")
    return {
        "vtk_file": str(path),
        "vtk_cells": int(u.size),
        "vtk_max_rel_diff_to_ascii": float(
            np.max(np.abs(u - u_exact) / np.maximum(np.abs(u_exact), 1e-300))
        ),
    }

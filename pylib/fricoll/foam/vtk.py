"""VTK output on request (``fricoll run --vtk``): foamToVTK, read back with meshio, a pyvista view.

Skipped by default: the validation reads OpenFOAM's ASCII fields directly, at full precision,
while VTK readers give float32 cell data. This is for users who post-process in ParaView/pyvista.
"""

from __future__ import annotations

import os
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


def render_column(case: Path, out_png: Path) -> Path:
    """Off-screen pyvista picture of the column coloured by the downslope velocity."""
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
    import pyvista as pv

    pv.OFF_SCREEN = True
    foam = case / "case.foam"
    foam.touch()
    reader = pv.OpenFOAMReader(str(foam))
    reader.set_active_time_value(reader.time_values[-1])
    internal: Any = reader.read()["internalMesh"]
    internal["u_x"] = np.asarray(internal.cell_data["U"])[:, 0]
    x0, x1, y0, y1, z0, z1 = internal.bounds
    h = y1 - y0
    internal = internal.scale([0.3 * h / (x1 - x0), 1.0, 0.3 * h / (z1 - z0)])  # slender
    plotter: Any = pv.Plotter(off_screen=True, window_size=[420, 800])
    plotter.add_mesh(
        internal,
        scalars="u_x",
        cmap="viridis",
        scalar_bar_args={
            "title": "u [m/s]",
            "vertical": True,
            "position_x": 0.72,
            "position_y": 0.1,
        },
    )
    plotter.view_xy()
    plotter.reset_camera()
    plotter.screenshot(str(out_png))
    plotter.close()
    return out_png

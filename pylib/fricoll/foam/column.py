"""Scene -> OpenFOAM case -> blockMesh + simpleFoam -> profile validated against the theory.

``run_scene`` is what ``fricoll run`` does. Outputs in ``out``:
``case/`` (the whole case, logs included), ``profile.csv``, ``summary.json``, ``profile.png``.
When fricoll runs as root the case is built and run in a folder owned by the solver account
and copied to ``out/case`` afterwards, whether the run succeeded or not.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError, SolverError
from fricoll.core.local_law import LocalLaw
from fricoll.core.numerics import discharge_tolerance, residual_tolerance, yield_excess
from fricoll.core.reference import reference
from fricoll.core.scene import Scene
from fricoll.foam.case import coded_source, write_case
from fricoll.foam.environment import FoamEnvironment, find_openfoam
from fricoll.foam.fields import face_heights, latest_time, read_vector_field
from fricoll.foam.library_cache import ensure_library
from fricoll.foam.runner import run_app

INTERIOR_FRACTION = 0.9  # cells with y/h <= 0.9 count as interior (the surface is singular)
_RESIDUAL = re.compile(r"Solving for (U[xyz]), Initial residual = (\S+),")
_DISCHARGE = re.compile(r"^fricoll: discharge (\S+) ")  # printed by granularStressCorrect.C
_CONVERGED = re.compile(r"^fricoll: converged in")
BLOW_UP_FACTOR = 1e6  # |q| above this times the theory's q: diverged


@dataclass
class SimpleMonitor:
    """Watches simpleFoam's output: residuals, discharge, convergence, divergence."""

    q_theory: float
    residuals: list[float] = field(default_factory=list)
    discharges: list[float] = field(default_factory=list)
    converged: bool = False

    def __call__(self, line: str) -> str | None:
        if (m := _RESIDUAL.search(line)) is not None:
            r = float(m.group(2))
            if not math.isfinite(r):
                return f"diverged: {m.group(1)} residual is {m.group(2)}"
            if m.group(1) == "Ux":
                self.residuals.append(r)
        elif (m := _DISCHARGE.search(line)) is not None:
            q = float(m.group(1))
            if not math.isfinite(q):
                return f"diverged: discharge is {m.group(1)}"
            if abs(q) > BLOW_UP_FACTOR * abs(self.q_theory):
                return (
                    f"diverged: discharge {q:.4g} m^2/s exceeds {BLOW_UP_FACTOR:g} times "
                    f"the theory's {self.q_theory:.4g} m^2/s"
                )
            self.discharges.append(q)
        elif _CONVERGED.search(line):
            self.converged = True
        return None


def _prepare_out(out: Path) -> Path:
    case = out / "case"
    if case.exists():
        if not (case / "fricoll-case.json").exists():
            raise FricollError(f"{case} exists and is not a fricoll case: not overwriting it")
        shutil.rmtree(case)
    out.mkdir(parents=True, exist_ok=True)
    return case


def run_scene(
    scene: Scene,
    out: Path,
    progress: bool = True,
    plot: bool = True,
    env: FoamEnvironment | None = None,
    timeout_s: float | None = None,
    vtk: bool = False,
) -> dict[str, Any]:
    """Run ``scene`` with OpenFOAM, write the outputs into ``out``, return the summary.

    Raises SolverError (case kept) when a step fails, diverges, or does not converge, or when
    simpleFoam runs longer than ``timeout_s`` seconds of wall time (cause ``timed out: ...``).
    """
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    env = env or find_openfoam()
    ref = reference(scene)
    code = coded_source()
    final_case = _prepare_out(out)
    if env.work_root is not None:
        work = env.work_root / f"{scene.name}-{uuid.uuid4().hex[:8]}"
    else:
        work = final_case
    monitor = SimpleMonitor(ref.discharge)
    try:
        t = time.perf_counter()
        write_case(scene, work, code)
        if work != final_case:
            env.hand_over(work)
        timings["write_case_s"] = time.perf_counter() - t
        t = time.perf_counter()
        compiled = ensure_library(env, code, work)
        timings["library_s"] = time.perf_counter() - t
        mesh = run_app(env, "blockMesh", work)
        timings["blockMesh_s"] = mesh.wall_time_s
        solve = run_app(
            env,
            "simpleFoam",
            work,
            monitor=monitor,
            progress_total=scene.solver.max_iterations if progress else None,
            timeout_s=timeout_s,
        )
        timings["simpleFoam_s"] = solve.wall_time_s
        iterations = int(float(solve.last_time)) if solve.last_time else 0
        last_res = monitor.residuals[-1] if monitor.residuals else math.nan
        if not monitor.converged:
            raise SolverError(
                f"not converged: iteration limit {scene.solver.max_iterations} reached, the "
                f"discharge still changes by {_discharge_change(monitor.discharges):.3g} per "
                f"iteration (tolerance {discharge_tolerance(scene):g}), Ux residual "
                f"{last_res:.3g}",
                solve.command,
                work,
                work / "log.simpleFoam",
                solve.tail,
            )
        if not last_res <= residual_tolerance(scene):
            raise SolverError(
                f"not converged: the discharge is steady but the Ux residual {last_res:.3g} "
                f"exceeds the tolerance {residual_tolerance(scene):g}",
                solve.command,
                work,
                work / "log.simpleFoam",
                solve.tail,
            )
        t = time.perf_counter()
        result = evaluate(scene, work)
        timings["read_results_s"] = time.perf_counter() - t
        if vtk:
            from fricoll.foam.vtk import check_vtk, write_vtk

            t = time.perf_counter()
            vtk_info = check_vtk(write_vtk(env, work), result["_profile"]["u_foam_m_s"])
            vtk_info["vtk_file"] = vtk_info["vtk_file"].replace(str(work), str(final_case))
            timings["vtk_s"] = time.perf_counter() - t
    except SolverError as exc:
        if work != final_case:
            raise exc.moved(final_case) from None
        raise
    finally:
        if work != final_case and work.exists():
            shutil.copytree(work, final_case, symlinks=True, dirs_exist_ok=True)
            shutil.rmtree(work, ignore_errors=True)
    t = time.perf_counter()
    profile = result.pop("_profile")
    _write_profile(out / "profile.csv", profile)
    summary: dict[str, Any] = {
        "scene": scene.name,
        "closure": scene.model.closure,
        "converged": True,
        "iterations": iterations,
        "compiled": compiled,
        "cells": scene.mesh.cells,
        "grading": scene.mesh.grading,
        "yield_excess": yield_excess(scene),
        "discharge_tolerance_used": discharge_tolerance(scene),
        "residual_tolerance_used": residual_tolerance(scene),
        **result,
        "openfoam_version": env.version,
        "case": str(final_case),
        "solver_wall_time_s": timings["simpleFoam_s"],
    }
    if plot:
        from fricoll.post.plots import plot_profile

        plot_profile(profile, scene, out / "profile.png")
    if vtk:
        from fricoll.foam.vtk import render_column

        summary.update(vtk_info)
        summary["column_png"] = str(render_column(final_case, out / "column.png"))
    timings["outputs_s"] = time.perf_counter() - t
    summary["timings_s"] = timings
    summary["wall_time_s"] = time.perf_counter() - t_start
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _discharge_change(qs: list[float]) -> float:
    if len(qs) < 2:
        return 0.0 if qs else math.inf
    return abs(qs[-1] - qs[-2]) / max(abs(qs[-1]), 1e-300)


def evaluate(scene: Scene, case: Path) -> dict[str, Any]:
    """Compare the case's final velocity with the theory: cell means, discharge, bed stress."""
    faces = face_heights(case)
    u = read_vector_field(latest_time(case) / "U")[:, 0]
    if u.size != faces.size - 1:
        raise FricollError(f"{case}: {u.size} cell values for {faces.size - 1} cells")
    ref = reference(scene)
    h = scene.channel.depth
    dy = np.diff(faces)
    yc = 0.5 * (faces[:-1] + faces[1:])
    u_th = ref.cell_means(faces)
    q = float(np.sum(u * dy))
    rel = (u - u_th) / u_th
    interior = yc / h <= INTERIOR_FRACTION
    law = LocalLaw.from_scene(scene)
    gd_bed = u[0] / (yc[0] - faces[0])
    tau_bed = float(law.total_stress(gd_bed, law.sigma_eff(faces[0])))
    return {
        "discharge_foam_m2_s": q,
        "discharge_theory_m2_s": ref.discharge,
        "discharge_rel_error": (q - ref.discharge) / ref.discharge,
        "profile_max_rel_error_interior": float(np.max(np.abs(rel[interior]))),
        "profile_l2_rel_error_interior": float(
            np.sqrt(
                np.sum((u - u_th)[interior] ** 2 * dy[interior])
                / np.sum(u_th[interior] ** 2 * dy[interior])
            )
        ),
        "profile_max_rel_error_all": float(np.max(np.abs(rel))),
        "bed_shear_stress_foam_Pa": tau_bed,
        "bed_shear_stress_theory_Pa": ref.bed_shear_stress,
        "bed_shear_stress_rel_error": (tau_bed - ref.bed_shear_stress) / ref.bed_shear_stress,
        "surface_velocity_foam_m_s": float(u[-1]),
        "_profile": {
            "y_m": yc,
            "u_foam_m_s": u,
            "u_theory_m_s": u_th,
            "u_theory_point_m_s": ref.velocity(yc),
            "rel_error": rel,
            "y_low_m": faces[:-1],
            "y_high_m": faces[1:],
        },
    }


def _write_profile(path: Path, profile: dict[str, np.ndarray]) -> None:
    cols = [
        "y_m",
        "u_foam_m_s",
        "u_theory_m_s",
        "u_theory_point_m_s",
        "rel_error",
        "y_low_m",
        "y_high_m",
    ]
    data = np.column_stack([profile[c] for c in cols])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.12g")

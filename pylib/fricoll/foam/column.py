"""The 1-D column of a uniform channel: scene -> case -> blockMesh + simpleFoam -> evaluation.

:func:`run_column` writes the case into a folder it is given (a fresh work folder of the solver
account when fricoll runs as root, else the results' attempt folder), links the compiled
library, runs the two applications and compares the solved velocity with the theory. It writes
nothing outside the case: the results folder (profile.csv, summary.json, pictures, the swap
into ``--out``) is :mod:`fricoll.api`'s job.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError, SolverError
from fricoll.core.local_law import LocalLaw
from fricoll.core.numerics import discharge_tolerance, residual_tolerance, yield_excess
from fricoll.core.reference import Reference, reference
from fricoll.core.scene import Scene
from fricoll.foam.case import coded_source, write_case
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import face_heights, latest_time, read_vector_field
from fricoll.foam.library_cache import ensure_library
from fricoll.foam.runner import finish_case, run_app

INTERIOR_FRACTION = 0.9  # cells with y/h <= 0.9 count as interior (the surface is singular)
_RESIDUAL = re.compile(r"Solving for (U[xyz]), Initial residual = (\S+),")
# printed by granularStressCorrect.C once per iteration
_DISCHARGE = re.compile(r"^fricoll: discharge (\S+) relative change (\S+)")
_CONVERGED = re.compile(r"^fricoll: converged in")
BLOW_UP_FACTOR = 1e6  # |q| above this times the theory's q: diverged
PROFILE_COLUMNS = (
    "y_m",
    "u_foam_m_s",
    "u_theory_m_s",
    "u_theory_point_m_s",
    "rel_error",
    "y_low_m",
    "y_high_m",
)


class ConvergenceBar:
    """A progress bar on the convergence criterion, not on the iteration limit.

    Its length is the number of decades from a relative discharge change of 1 down to the
    tolerance, plus the consecutive steady iterations required; its position is the decades
    reached, ``-log10(change)``, so it fills as the run approaches convergence and its time
    estimate refers to convergence. Drawn only on a terminal (tqdm on stderr).
    """

    def __init__(self, tolerance: float, checks: int, label: str):
        import sys

        self.decades = max(1.0, -math.log10(tolerance))
        self.checks = checks
        self.bar: Any = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(
                total=round(self.decades + checks, 1),
                desc=label,
                unit="decade",
                leave=False,
                dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} decades "
                "of discharge change [{elapsed}<{remaining}]",
            )

    def update(self, change: float, steady: int) -> None:
        if self.bar is None:
            return
        reached = min(self.decades, -math.log10(max(change, 1e-300))) if change > 0 else 0.0
        self.bar.n = round(max(0.0, reached) + min(steady, self.checks), 1)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclass
class SimpleMonitor:
    """Watches simpleFoam's output: residuals, discharge, convergence, divergence."""

    q_theory: float
    tolerance: float = 0.0
    bar: ConvergenceBar | None = None
    residuals: list[float] = field(default_factory=list)
    discharges: list[float] = field(default_factory=list)
    converged: bool = False
    _steady: int = 0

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
            change = float(m.group(2))
            self._steady = self._steady + 1 if 0 <= change < self.tolerance else 0
            if self.bar is not None and len(self.discharges) > 1:
                self.bar.update(change, self._steady)
        elif _CONVERGED.search(line):
            self.converged = True
        return None


@dataclass
class ColumnRun:
    """A converged column run, evaluated against the theory."""

    case: Path  #: the case the results were read from (the collected copy, as root)
    summary: dict[str, Any]  #: the numbers of summary.json (without the output paths)
    profile: dict[str, np.ndarray]  #: cell-wise columns, :data:`PROFILE_COLUMNS`


Notify = Callable[[str], None]


def run_column(
    scene: Scene,
    case: Path,
    env: FoamEnvironment,
    progress: bool = False,
    timeout_s: float | None = None,
    vtk: bool = False,
    notify: Notify | None = None,
    collect: Callable[[Path], Path] | None = None,
    on_solve: Callable[[], None] | None = None,
) -> ColumnRun:
    """Write ``scene`` into ``case``, run it, evaluate it; raise SolverError (case kept).

    ``collect(case)`` returns the folder the results are read from: as root the case belongs
    to the solver account, so it is first copied out without following anything
    (:meth:`FoamEnvironment.retrieve`) and only that copy is read; by default the case itself.
    ``on_solve()`` is called when the OpenFOAM applications start (e.g. to overlap work with
    them: they run in their own processes).
    """
    timings: dict[str, float] = {}
    ref = reference(scene)
    code = coded_source()
    t = time.perf_counter()
    write_case(scene, case, code, ref)
    timings["write_case_s"] = time.perf_counter() - t
    t = time.perf_counter()
    compiled = ensure_library(env, code, case, notify=notify)
    timings["library_s"] = time.perf_counter() - t
    env.hand_over(case)
    if on_solve is not None:
        on_solve()
    mesh = run_app(env, "blockMesh", case)
    timings["blockMesh_s"] = mesh.wall_time_s
    tol = discharge_tolerance(scene)
    bar = ConvergenceBar(tol, scene.solver.discharge_checks, scene.name) if progress else None
    monitor = SimpleMonitor(ref.discharge, tol, bar)
    try:
        solve = run_app(env, "simpleFoam", case, monitor=monitor, timeout_s=timeout_s)
    finally:
        if bar is not None:
            bar.close()
    timings["simpleFoam_s"] = solve.wall_time_s
    iterations = int(float(solve.last_time)) if solve.last_time else 0
    check_converged(scene, monitor, solve, tol, case)
    local, vtk_rel = finish_case(env, case, vtk, collect, timings)
    t = time.perf_counter()
    result = evaluate(scene, local, ref)
    timings["read_results_s"] = time.perf_counter() - t
    profile = result.pop("_profile")
    summary: dict[str, Any] = {
        "scene": scene.name,
        "closure": scene.model.closure,
        "converged": True,
        "iterations": iterations,
        "compiled": compiled,
        "cells": scene.mesh.cells,
        "grading": scene.mesh.grading,
        "yield_excess": yield_excess(scene),
        "discharge_tolerance_used": tol,
        "residual_tolerance_used": residual_tolerance(scene),
        **result,
        "openfoam_version": env.version,
        "solver_wall_time_s": timings["simpleFoam_s"],
    }
    if vtk_rel is not None:
        from fricoll.foam.vtk import check_vtk

        summary.update(check_vtk(local / vtk_rel, profile["u_foam_m_s"]))
    summary["timings_s"] = timings
    return ColumnRun(local, summary, profile)


def check_converged(
    scene: Scene, monitor: SimpleMonitor, solve: Any, tol: float, case: Path
) -> None:
    """Raise SolverError (with the log's tail) unless the run converged: the coded source
    ended it on a steady discharge and the last Ux residual is within the tolerance."""
    last_res = monitor.residuals[-1] if monitor.residuals else math.nan
    if not monitor.converged:
        raise SolverError(
            f"not converged: iteration limit {scene.solver.max_iterations} reached, the "
            f"discharge still changes by {_discharge_change(monitor.discharges):.3g} per "
            f"iteration (tolerance {tol:g}), Ux residual {last_res:.3g}",
            solve.command,
            case,
            solve.log,
            solve.tail,
        )
    if not last_res <= residual_tolerance(scene):
        raise SolverError(
            f"not converged: the discharge is steady but the Ux residual {last_res:.3g} "
            f"exceeds the tolerance {residual_tolerance(scene):g}",
            solve.command,
            case,
            solve.log,
            solve.tail,
        )


def _discharge_change(qs: list[float]) -> float:
    if len(qs) < 2:
        return 0.0 if qs else math.inf
    return abs(qs[-1] - qs[-2]) / max(abs(qs[-1]), 1e-300)


def evaluate(scene: Scene, case: Path, ref: Reference | None = None) -> dict[str, Any]:
    """Compare the case's final velocity with the theory: cell means, discharge, bed stress."""
    faces = face_heights(case)
    u = read_vector_field(latest_time(case) / "U")[:, 0]
    if u.size != faces.size - 1:
        raise FricollError(f"{case}: {u.size} cell values for {faces.size - 1} cells")
    ref = ref or reference(scene)
    h = scene.channel.depth
    dy = np.diff(faces)
    yc = 0.5 * (faces[:-1] + faces[1:])
    u_th = ref.cell_means(faces)
    q = float(np.sum(u * dy))
    rel = (u - u_th) / u_th
    interior = yc / h <= INTERIOR_FRACTION
    law = LocalLaw.from_scene(scene, ref)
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


def profile_csv(profile: dict[str, np.ndarray]) -> bytes:
    """``profile.csv``: :data:`PROFILE_COLUMNS`, one row per cell from the bed up.

    Written with numpy (``%.12g``): pandas would cost its 0.7 s import on every run.
    """
    import io

    buf = io.StringIO()
    data = np.column_stack([profile[c] for c in PROFILE_COLUMNS])
    np.savetxt(buf, data, delimiter=",", header=",".join(PROFILE_COLUMNS), comments="", fmt="%.12g")
    return buf.getvalue().encode()

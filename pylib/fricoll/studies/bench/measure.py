"""Running and timing: `fricoll run` as a subprocess, in-process solves, the time breakdown."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fricoll.base.errors import FricollError
from fricoll.foam.logs import iterations as log_iterations
from fricoll.studies.bench.plan import (
    DEFAULT_U_SOLVER,
    IN_PROCESS_REPEATS,
    U_SOLVERS,
    Variant,
    scene_of,
)

_U_BLOCK = re.compile(r"(?ms)^    U\n    \{\n.*?^    \}\n")

# --- running `fricoll run` -------------------------------------------------------------------


def _fricoll_command() -> list[str]:
    exe = Path(sys.executable).with_name("fricoll")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "fricoll.cli"]


def _foamcase_variant(root: Path, name: str) -> Path:
    """A copy of foamcase/ whose fvSolution solves U with ``name`` (same C++, same library)."""
    from fricoll.base.resources import foamcase_dir

    dest = root / f"foamcase-{name}"
    if dest.exists():
        return dest
    shutil.copytree(foamcase_dir(), dest)
    fv = dest / "template" / "system" / "fvSolution"
    entries = "\n".join(f"        {e.strip()};" for e in U_SOLVERS[name].split(";") if e.strip())
    text, n = _U_BLOCK.subn(f"    U\n    {{\n{entries}\n    }}\n", fv.read_text(), count=1)
    if n != 1:
        raise FricollError(f"{fv}: no U solver block to replace")
    fv.write_text(text)
    return dest


def _timed(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, int, str]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    return time.perf_counter() - t0, r.returncode, r.stderr


def run_cli(
    scene, out: Path, extra_env: dict[str, str] | None = None, plot: bool = True
) -> tuple[float, int, str, dict[str, Any] | None]:
    """``fricoll run scene.toml --out out --quiet`` as a subprocess: (wall, status, stderr,
    summary or None)."""
    from fricoll.core.scene import scene_to_toml

    out.mkdir(parents=True, exist_ok=True)
    toml = out / "scene.toml"
    toml.write_text(scene_to_toml(scene))
    summary_path = out / "run" / "summary.json"
    if summary_path.exists():
        summary_path.unlink()
    cmd = [*_fricoll_command(), "run", str(toml), "--out", str(out / "run"), "--quiet"]
    if not plot:
        cmd.append("--no-plot")
    env = {**os.environ, **(extra_env or {})}
    wall, rc, err = _timed(cmd, env)
    summary = json.loads(summary_path.read_text()) if rc == 0 and summary_path.exists() else None
    return wall, rc, err, summary


def _error_line(stderr: str, status: int) -> str:
    """The line of a failed `fricoll run`'s stderr that says why (its scene warnings come
    first), at most 300 characters."""
    lines = stderr.strip().splitlines()
    why = [x for x in lines if x.startswith("fricoll: error")] or lines or [f"exit status {status}"]
    return why[0][:300]


def _median(xs: list[float]) -> float:
    return float(statistics.median(xs)) if xs else math.nan


# --- errors of one solution ------------------------------------------------------------------


def solution_errors(scene, u, faces) -> dict[str, float]:
    """Errors of cell values ``u`` on ``faces``, against (30)-(31) and the viscous reference."""
    import numpy as np

    from fricoll.core.local_law import LocalLaw
    from fricoll.core.reference import reference
    from fricoll.solvers.direct import bed_shear_stress, profile_errors, viscous_reference

    h = scene.channel.depth
    ref = reference(scene)
    vref = viscous_reference(scene, faces=faces)
    q = float(np.sum(u * np.diff(faces)))
    tau = bed_shear_stress(LocalLaw.from_scene(scene), u, faces)
    out: dict[str, float] = {"discharge_m2_s": q}
    th = profile_errors(u, faces, ref.cell_means(faces), h)
    vi = profile_errors(u, faces, vref.cell_means(faces), h)
    out["discharge_rel_error"] = (q - ref.discharge) / ref.discharge
    out.update(th)
    out["bed_shear_stress_rel_error"] = (tau - ref.bed_shear_stress) / ref.bed_shear_stress
    out["discharge_rel_error_viscous"] = (q - vref.discharge) / vref.discharge
    out.update({f"{k}_viscous": v for k, v in vi.items()})
    out["bed_shear_stress_rel_error_viscous"] = (
        tau - vref.bed_shear_stress
    ) / vref.bed_shear_stress
    return out


def _read_case(case: Path):
    from fricoll.foam.fields import face_heights, latest_time, read_vector_field

    return read_vector_field(latest_time(case) / "U")[:, 0], face_heights(case)


# --- the measurements ------------------------------------------------------------------------


def _base_row(v: Variant, scene, method: str) -> dict[str, Any]:
    return {
        "scene": scene.name,
        "closure": scene.model.closure,
        "method": method,
        "series": v.series,
        "cells": v.cells,
        "grading": v.grading,
        "linearization": v.linearization,
        "relaxation": v.relaxation,
        "initial": v.initial,
        "linear_solver": v.linear_solver if method == "openfoam" else "",
    }


def measure_openfoam(v: Variant, root: Path, keep_cases: bool) -> dict[str, Any]:
    """Run one variant through the CLI (``v.repeats`` times) and evaluate it."""
    import numpy as np

    from fricoll.solvers.direct import replay_simple, solve_direct

    scene = scene_of(v)
    out = root / "runs" / v.run_id
    extra = {}
    if v.linear_solver != DEFAULT_U_SOLVER:
        extra["FRICOLL_FOAMCASE"] = str(_foamcase_variant(root, v.linear_solver))
    walls: list[float] = []
    timings: dict[str, list[float]] = {}
    summary = None
    rc, err = 0, ""
    for _ in range(v.repeats):
        wall, rc, err, summary = run_cli(scene, out, extra)
        if summary is None:
            break
        walls.append(wall)
        timings.setdefault("run_scene_wall_time_s", []).append(summary["wall_time_s"])
        for k, t in summary["timings_s"].items():
            timings.setdefault(k, []).append(t)
    row = _base_row(v, scene, "openfoam")
    row["repeats"] = len(walls) or 1
    case = out / "run" / "case"
    if (case / "log.simpleFoam").exists():
        shutil.copy2(case / "log.simpleFoam", out / "log.simpleFoam")
    if summary is None:
        row.update(
            converged=False,
            iterations=log_iterations(case / "log.simpleFoam"),
            total_wall_time_s=wall,
            error=_error_line(err, rc),
        )
    else:
        u, faces = _read_case(case)
        row.update(
            converged=bool(summary["converged"]),
            iterations=summary["iterations"],
            compiled=summary["compiled"],
            solver_wall_time_s=_median(timings["simpleFoam_s"]),
            total_wall_time_s=_median(walls),
            run_scene_wall_time_s=_median(timings["run_scene_wall_time_s"]),
            startup_exit_s=_median(
                [w - s for w, s in zip(walls, timings["run_scene_wall_time_s"], strict=True)]
            ),
            **{k: _median(timings[k]) for k in BREAKDOWN_KEYS if k in timings},
            **solution_errors(scene, u, faces),
        )
        d = solve_direct(scene, cells=len(u), grading=v.grading)
        row["direct_max_rel_diff"] = float(np.max(np.abs(u - d.u) / np.abs(d.u)))
        row["direct_discharge_rel_diff"] = (row["discharge_m2_s"] - d.discharge) / d.discharge
    if v.linear_solver == DEFAULT_U_SOLVER:  # the replay solves each linear system exactly
        rp = replay_simple(scene)
        row["replay_iterations"] = rp.iterations
        row["replay_converged"] = rp.converged
        row.setdefault("error", "")
    if not keep_cases and case.exists():
        shutil.rmtree(case, ignore_errors=True)
    return row


BREAKDOWN_KEYS = (
    "write_case_s",
    "library_s",
    "blockMesh_s",
    "simpleFoam_s",
    "read_results_s",
    "outputs_s",
)


def _best_time(fn, repeats: int) -> tuple[Any, float]:
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return result, _median(times)


def measure_in_process(v: Variant) -> list[dict[str, Any]]:
    """Direct solves (Newton from rest and from the theory, flux inversion) and the analytic
    profile on the grid of ``v``."""
    from fricoll.core.local_law import LocalLaw
    from fricoll.core.reference import graded_faces, reference
    from fricoll.solvers.direct import solve_by_flux_inversion, solve_direct

    scene = scene_of(v)
    rows = []
    for label, init, fn in (
        ("newton", "rest", lambda: solve_direct(scene, initial="rest")),
        ("newton", "theory", lambda: solve_direct(scene, initial="theory")),
        ("flux-inversion", "", lambda: solve_by_flux_inversion(scene)),
    ):
        sol, t = _best_time(fn, IN_PROCESS_REPEATS)
        row = _base_row(v, scene, "direct")
        row.update(linearization=label, relaxation="", initial=init, repeats=IN_PROCESS_REPEATS)
        row.update(
            converged=True,
            iterations=sol.iterations,
            solver_wall_time_s=t,
            total_wall_time_s=t,
            **solution_errors(scene, sol.u, sol.faces),
            error="",
        )
        rows.append(row)

    def analytic():
        ref = reference(scene)
        faces = graded_faces(scene.channel.depth, v.cells, v.grading)
        return faces, ref.cell_means(faces), ref.discharge

    (faces, u_th, _q), t = _best_time(analytic, 5 * IN_PROCESS_REPEATS)
    row = _base_row(v, scene, "analytic")
    row.update(linearization="", relaxation="", initial="", repeats=5 * IN_PROCESS_REPEATS)
    row.update(
        converged=True,
        iterations=0,
        solver_wall_time_s=t,
        total_wall_time_s=t,
        **solution_errors(scene, u_th, faces),
        error="",
    )
    # the bed stress of the theory is eq (23) by construction, not a one-sided difference of
    # its cell means; against the viscous law: the law's total stress at the theory's bed rate
    ref = reference(scene)
    law = LocalLaw.from_scene(scene)
    tau = float(law.total_stress(ref.bed_shear_rate, law.sigma_eff(0.0)))
    row["bed_shear_stress_rel_error"] = 0.0
    row["bed_shear_stress_rel_error_viscous"] = (tau - ref.bed_shear_stress) / ref.bed_shear_stress
    rows.append(row)
    return rows


def measure_breakdown(
    root: Path, quick: bool, other_meshes: tuple[tuple[int, float], ...] = ()
) -> dict[str, Any]:
    """Where the time of ``fricoll run`` (default scene, default mesh) goes; with
    ``other_meshes``, the default mesh and those meshes timed in alternation."""
    from fricoll.core.scene import default_scene
    from fricoll.foam.environment import find_openfoam

    env = find_openfoam()
    n = 2 if quick else 7
    py = _median([_timed([sys.executable, "-c", "pass"])[0] for _ in range(n)])
    imp = _median(
        [
            _timed([sys.executable, "-c", "import fricoll.cli, fricoll.foam.column"])[0]
            for _ in range(n)
        ]
    )
    help_t = _median([_timed([*_fricoll_command(), "--help"])[0] for _ in range(n)])
    mpl = _median(
        [
            _timed(
                [
                    sys.executable,
                    "-c",
                    "import matplotlib.figure, matplotlib.backends.backend_agg",
                ]
            )[0]
            for _ in range(n)
        ]
    )
    out: dict[str, Any] = {
        "python_start_s": py,
        "fricoll_imports_s": imp - py,
        "fricoll_help_s": help_t,
        "matplotlib_import_s": mpl - py,
    }
    if env.account is not None:
        out["runuser_s"] = _median([_timed(env.command(["true"]))[0] for _ in range(n)])
    # default `fricoll run`, with and without the plot
    d = root / "runs" / "breakdown"
    reps = 3 if quick else 5
    for plot in (True, False):
        walls: list[float] = []
        parts: dict[str, list[float]] = {}
        iterations = 0
        for _ in range(reps):
            wall, _rc, err, s = run_cli(default_scene(), d, plot=plot)
            if s is None:
                raise FricollError(f"fricoll run of the default scene failed: {err.strip()}")
            walls.append(wall)
            parts.setdefault("run_scene_wall_time_s", []).append(s["wall_time_s"])
            for k, t in s["timings_s"].items():
                parts.setdefault(k, []).append(t)
            iterations = s["iterations"]
        key = "fricoll_run" if plot else "fricoll_run_no_plot"
        out[key] = {
            "total_wall_time_s": _median(walls),
            "total_wall_time_s_all": walls,
            **{k: _median(v) for k, v in parts.items()},
            "iterations": iterations,
        }
    out["simpleFoam_phases"] = _simplefoam_phases(env, d / "run" / "case", reps)
    shutil.rmtree(d / "run" / "case", ignore_errors=True)
    if other_meshes:
        scene = default_scene()
        meshes = [(scene.mesh.cells, scene.mesh.grading), *other_meshes]
        times: dict[tuple[int, float], dict[str, list[float]]] = {m: {} for m in meshes}
        for _ in range(reps):  # alternate, so that drifts of the machine's load cancel
            for n, g in meshes:
                dm = root / "runs" / f"mesh-{n}-{g:g}"
                wall, _rc, err, s = run_cli(scene.replace(mesh={"cells": n, "grading": g}), dm)
                if s is None:
                    raise FricollError(f"fricoll run ({n} cells) failed: {err.strip()}")
                t = times[(n, g)]
                t.setdefault("total_wall_time_s", []).append(wall)
                t.setdefault("simpleFoam_s", []).append(s["timings_s"]["simpleFoam_s"])
                t.setdefault("blockMesh_s", []).append(s["timings_s"]["blockMesh_s"])
                t.setdefault("read_results_s", []).append(s["timings_s"]["read_results_s"])
                t.setdefault("outputs_s", []).append(s["timings_s"]["outputs_s"])
                shutil.rmtree(dm / "run" / "case", ignore_errors=True)
        out["mesh_comparison"] = [
            {"cells": n, "grading": g, **{k: _median(v) for k, v in times[(n, g)].items()}}
            for n, g in meshes
        ]
    return out


_PHASES = (
    ("Create time", "process_start_s"),  # exec, runuser, OpenFOAM shared libraries
    ("Starting time loop", "setup_s"),  # mesh, fields, models, fvOptions dictionaries
    ("Time = 1", "first_iteration_start_s"),  # function objects loaded
)


class _PhaseMarker:
    """simpleFoam monitor that timestamps the phases of a run from its output lines."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.marks: dict[str, float] = {}
        self.iterations = 0

    def __call__(self, line: str) -> None:
        now = time.perf_counter() - self.t0
        s = line.strip()
        for text, key in _PHASES:
            if s == text or (text == "Create time" and s.startswith(text)):
                self.marks.setdefault(key, now)
        if s.startswith("Time = "):
            self.iterations += 1
        if s.startswith("fricoll: converged"):
            self.marks["converged_s"] = now


def _simplefoam_phases(env, case: Path, repeats: int) -> dict[str, float]:
    """Re-run simpleFoam on a finished case with line-buffered output and timestamp its phases.

    ``stdbuf -oL`` makes OpenFOAM's stdout line-buffered so each line arrives when printed.
    """
    from fricoll.foam.runner import run_app

    # a fresh work folder of the solver account (as root), written while still ours, then
    # handed over; startFrom startTime, so each repeat starts from 0 and rewrites the last time
    work = env.new_work_case("bench-phases")
    scratch = None
    if work is None:
        scratch = Path(tempfile.mkdtemp(prefix="bench-phases-", dir=case.parent))
        work = scratch / "case"
    results: dict[str, list[float]] = {}
    try:
        for part in ("system", "constant", "0", "dynamicCode"):
            shutil.copytree(case / part, work / part, symlinks=True)
        env.hand_over(work)
        for _ in range(repeats):
            marker = _PhaseMarker()
            run_app(
                env,
                "simpleFoam",
                work,
                monitor=marker,
                launcher=("stdbuf", "-oL"),
                log_name="log.phases",
            )
            marks, iters = marker.marks, marker.iterations
            end = time.perf_counter() - marker.t0
            if "converged_s" not in marks:
                raise FricollError(f"instrumented simpleFoam run did not converge in {work}")
            ph = {
                "process_start_s": marks["process_start_s"],
                "setup_s": marks["setup_s"] - marks["process_start_s"],
                "function_objects_s": marks["first_iteration_start_s"] - marks["setup_s"],
                "iterations_s": marks["converged_s"] - marks["first_iteration_start_s"],
                "write_and_exit_s": end - marks["converged_s"],
                "total_s": end,
                "iterations": iters,
            }
            for k, x in ph.items():
                results.setdefault(k, []).append(x)
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
        else:
            env.discard(work)
    med = {k: _median(v) for k, v in results.items()}
    med["per_iteration_s"] = med["iterations_s"] / max(med["iterations"], 1)
    return med


def measure_cold_compile(root: Path) -> dict[str, Any]:
    """``fricoll run`` of the default scene with an empty library cache (compiles once)."""
    from fricoll.core.scene import default_scene

    cache = Path(tempfile.mkdtemp(prefix="fricoll-cold-cache-"))
    try:
        wall, _rc, err, s = run_cli(
            default_scene(), root / "runs" / "cold-compile", {"FRICOLL_CACHE": str(cache)}
        )
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    shutil.rmtree(root / "runs" / "cold-compile" / "run" / "case", ignore_errors=True)
    if s is None:
        return {"error": err.strip()[:300], "total_wall_time_s": wall}
    return {
        "total_wall_time_s": wall,
        "compiled": s["compiled"],
        "library_s": s["timings_s"]["library_s"],
        "run_scene_wall_time_s": s["wall_time_s"],
    }


RELAXATION_STUDY = (0.9, 0.7, 0.5)
RELAXATION_STUDY_CELLS = (10, 20, 40, 80)


def relaxation_study(quick: bool) -> list[dict[str, Any]]:
    """SIMPLE iterations against under-relaxation and cells, from the in-process replay (which
    reproduces simpleFoam's counts), without the iteration limit."""
    from fricoll.core.scene import default_scene
    from fricoll.solvers.direct import replay_simple

    out = []
    cells = RELAXATION_STUDY_CELLS[:2] if quick else RELAXATION_STUDY_CELLS
    for alpha in (1.0, *RELAXATION_STUDY):
        for n in cells:
            scene = default_scene().replace(
                mesh={"cells": n}, solver={"relaxation": alpha, "max_iterations": 10**6}
            )
            r = replay_simple(scene)
            out.append(
                {
                    "relaxation": alpha,
                    "cells": n,
                    "grading": scene.mesh.grading,
                    "iterations": r.iterations,
                    "converged": r.converged,
                    "n2_one_minus_alpha_over_alpha": n**2 * (1 - alpha) / alpha,
                }
            )
    return out

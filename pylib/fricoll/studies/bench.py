"""`fricoll bench`: run time against error: refinement series and solver settings.

Every OpenFOAM run is the real command, ``fricoll run SCENE.toml --out DIR --quiet``, started
as a subprocess and timed from outside (interpreter start and exit included); its
``summary.json`` gives the in-process breakdown (``timings_s``). Beside each grid the same
discrete equations are solved in-process (:mod:`fricoll.solvers.direct`: Newton from rest and
from the theory, and the iteration-free flux inversion), and the analytic profile is evaluated,
so that OpenFOAM's cost can be stated as a ratio to that limit.

Errors are given twice: against the theory of eqs (30)-(31), as ``fricoll run`` reports them,
and against the viscous reference (the same local law with the fluid viscosity kept,
:func:`fricoll.solvers.direct.viscous_reference`), whose difference to a discrete solution is the
pure discretisation error. Outputs in ``--out``: ``bench.csv`` (one row per run), ``bench.json``
(machine, observed orders, timing breakdown, overhead ratios, targets, recommendation),
``pareto.png``, ``convergence.png`` and ``runs/`` (per run: scene.toml, summary.json,
profile.csv, log.simpleFoam; the cases themselves only with ``--keep-cases``).

Heavy modules (numpy, scipy, matplotlib) are imported inside the functions that use them.
"""

from __future__ import annotations

import argparse
import csv
import itertools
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fricoll.base.errors import FricollError
from fricoll.base.jsonout import json_safe, machine_info
from fricoll.base.resources import data_dir

DEFAULT_OUT = "fricoll-out/bench"
DEFAULT_KEY = "default"
SCENE_DIR = data_dir("scenes")
FULL_SCENES = ("default", "dry-sand-chute", "debris-flow", "sedfoam-avalanche-mu-i")
QUICK_SCENES = ("default", "dry-sand-chute", "sedfoam-avalanche-mu-i")
FULL_CELLS = (10, 20, 40, 80, 160, 320, 640, 1280)
QUICK_CELLS = (10, 20, 40, 80, 160)
GRADINGS = (1.0, 0.2)  # uniform, and refined towards the free surface (the current default)
GRADING_SWEEP = (0.5, 0.1, 0.05)  # further gradings on the default scene (full run)
GRADING_SWEEP_CELLS = (40, 80, 160, 320, 640)
SETTINGS_CELLS = (40, 160, 640)
TIMING_REPEATS = 3  # `fricoll run` repeats for the default scene's series (median reported)
IN_PROCESS_REPEATS = 7  # direct solves and analytic evaluations (median reported)

# Targets of the benchmark issue.
TARGET_WALL_S = 2.0
TARGET_DISCHARGE = 1e-3
TARGET_ITERATIONS = 500
TARGET_ORDER = 1.8
# Recommendation rule for the default mesh (see docs/benchmarks.md): cheapest converged run of
# the default scene whose discretisation error (against the viscous reference) is at most a
# tenth of the discharge target and whose interior cells are within 0.2 % of the reference.
RECOMMEND_DISCHARGE = 1e-4
RECOMMEND_INTERIOR_MAX = 2e-3

_DEFAULT_U_SOLVER = "PBiCGStab-DILU"
_U_SOLVERS = {
    "GAMG-GaussSeidel": (
        "solver GAMG; smoother GaussSeidel; tolerance 1e-15; relTol 0.1; minIter 1;"
    ),
    "smoothSolver-symGaussSeidel": (
        "solver smoothSolver; smoother symGaussSeidel; tolerance 1e-15; relTol 0.1; minIter 1;"
    ),
}
_U_BLOCK = re.compile(r"(?ms)^    U\n    \{\n.*?^    \}\n")


@dataclass(frozen=True)
class Variant:
    """One OpenFOAM configuration of the benchmark."""

    scene: str  #: scene key: "default", a file stem of scenes/, or a TOML path
    cells: int
    grading: float
    series: str  #: "refinement", "grading" or "settings"
    linearization: str = "newton"
    relaxation: float = 1.0
    initial: str = "rest"
    linear_solver: str = _DEFAULT_U_SOLVER
    repeats: int = 1

    @property
    def run_id(self) -> str:
        stem = Path(self.scene).stem if self.scene.endswith(".toml") else self.scene
        return (
            f"{stem}-n{self.cells}-g{self.grading:g}-{self.linearization}-r{self.relaxation:g}"
            f"-{self.initial}-{self.linear_solver}"
        )

    @property
    def default_settings(self) -> bool:
        return (
            self.linearization == "newton"
            and self.relaxation == 1.0
            and self.initial == "rest"
            and self.linear_solver == _DEFAULT_U_SOLVER
        )


@dataclass
class Bench:
    """Everything measured; rows become bench.csv, the rest bench.json."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


# --- scenes and the plan ---------------------------------------------------------------------


def load_bench_scene(key: str):
    """Scene for a key: "default" (the embedded scene), a stem of scenes/, or a TOML path."""
    from fricoll.core.scene import default_scene, load_scene

    if key == DEFAULT_KEY:
        return default_scene()
    p = Path(key)
    if p.suffix == ".toml" and p.exists():
        return load_scene(p)
    return load_scene(SCENE_DIR / f"{key}.toml")


def plan(quick: bool, scenes: list[str]) -> list[Variant]:
    """The OpenFOAM runs: refinement series, grading sweep, solver settings."""
    out: list[Variant] = []
    if quick:
        for n in QUICK_CELLS:
            out.append(Variant(DEFAULT_KEY, n, 1.0, "refinement"))
        for n in (10, 40, 160):
            out.append(Variant(DEFAULT_KEY, n, 0.2, "refinement"))
        from fricoll.core.scene import Mesh

        mesh = Mesh()  # the default mesh, for the overhead and target rows
        if (mesh.cells, mesh.grading) not in {(v.cells, v.grading) for v in out}:
            out.append(Variant(DEFAULT_KEY, mesh.cells, mesh.grading, "refinement"))
        out += [Variant(s, 40, 1.0, "refinement") for s in scenes if s != DEFAULT_KEY]
        out.append(Variant(DEFAULT_KEY, 40, 0.2, "settings", initial="theory"))
        out.append(Variant(DEFAULT_KEY, 40, 0.2, "settings", linearization="picard"))
        return out
    for s in scenes:
        reps = TIMING_REPEATS if s == DEFAULT_KEY else 1
        for g in GRADINGS:
            out += [Variant(s, n, g, "refinement", repeats=reps) for n in FULL_CELLS]
    if DEFAULT_KEY in scenes:
        for g in GRADING_SWEEP:
            out += [Variant(DEFAULT_KEY, n, g, "grading") for n in GRADING_SWEEP_CELLS]
        settings: list[dict[str, Any]] = [
            {"linearization": "picard"},
            {"relaxation": 0.9},
            {"relaxation": 0.7},
            {"relaxation": 0.5},
            {"initial": "theory"},
            {"initial": "twice-theory"},
            *({"linear_solver": name} for name in _U_SOLVERS),
        ]
        for n in SETTINGS_CELLS:
            out += [Variant(DEFAULT_KEY, n, 0.2, "settings", **kw) for kw in settings]
    return out


def scene_of(v: Variant):
    scene = load_bench_scene(v.scene)
    return scene.replace(
        mesh={"cells": v.cells, "grading": v.grading},
        solver={
            "linearization": v.linearization,
            "relaxation": v.relaxation,
            "initial": v.initial,
        },
    )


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
    entries = "\n".join(f"        {e.strip()};" for e in _U_SOLVERS[name].split(";") if e.strip())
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


def _last_iteration(log: Path) -> int | None:
    if not log.exists():
        return None
    times = re.findall(r"(?m)^Time = (\d+)$", log.read_text())
    return int(times[-1]) if times else None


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
    if v.linear_solver != _DEFAULT_U_SOLVER:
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
            iterations=_last_iteration(case / "log.simpleFoam"),
            total_wall_time_s=wall,
            error=(err.strip().splitlines() or [f"exit status {rc}"])[0][:300],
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
            **{k: _median(timings[k]) for k in _BREAKDOWN_KEYS if k in timings},
            **solution_errors(scene, u, faces),
        )
        d = solve_direct(scene, cells=len(u), grading=v.grading)
        row["direct_max_rel_diff"] = float(np.max(np.abs(u - d.u) / np.abs(d.u)))
        row["direct_discharge_rel_diff"] = (row["discharge_m2_s"] - d.discharge) / d.discharge
    if v.linear_solver == _DEFAULT_U_SOLVER:  # the replay solves each linear system exactly
        rp = replay_simple(scene)
        row["replay_iterations"] = rp.iterations
        row["replay_converged"] = rp.converged
        row["error"] = ""
    if not keep_cases and case.exists():
        shutil.rmtree(case, ignore_errors=True)
    return row


_BREAKDOWN_KEYS = (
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
                    "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot",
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
    from fricoll.foam.fields import time_dirs
    from fricoll.foam.runner import run_app

    parent = env.work_root or case.parent
    work = Path(tempfile.mkdtemp(prefix="bench-phases-", dir=parent))
    results: dict[str, list[float]] = {}
    try:
        for part in ("system", "constant", "0", "dynamicCode"):
            shutil.copytree(case / part, work / part, symlinks=True)
        env.hand_over(work)
        for _ in range(repeats):
            for t, p in time_dirs(work):
                if t > 0:
                    shutil.rmtree(p)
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
        shutil.rmtree(work, ignore_errors=True)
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


# --- analysis --------------------------------------------------------------------------------


def observed_orders(cells: list[int], errors: list[float]) -> dict[str, Any]:
    """Pairwise orders log(e_k/e_k+1)/log(N_k+1/N_k), the finest pair's, and a fit of the last
    three points."""
    pts = sorted(
        (n, abs(e)) for n, e in zip(cells, errors, strict=True) if e is not None and e == e
    )
    pairs = []
    for (n0, e0), (n1, e1) in itertools.pairwise(pts):
        pairs.append(math.log(e0 / e1) / math.log(n1 / n0) if e0 > 0 and e1 > 0 else math.nan)
    fit = math.nan
    last = [(n, e) for n, e in pts[-3:] if e > 0]
    if len(last) >= 2:
        xs = [math.log(n) for n, _ in last]
        ys = [math.log(e) for _, e in last]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        fit = -sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sum(
            (x - mx) ** 2 for x in xs
        )
    return {
        "cells": [n for n, _ in pts],
        "errors": [e for _, e in pts],
        "pairwise": pairs,
        "finest_pair": pairs[-1] if pairs else math.nan,
        "fit_last3": fit,
    }


ORDER_METRICS = (
    "profile_l2_rel_error_interior_viscous",
    "profile_max_rel_error_interior_viscous",
    "discharge_rel_error_viscous",
    "profile_l2_rel_error_interior",
    "profile_max_rel_error_interior",
    "discharge_rel_error",
)


def analyse_orders(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for r in rows:
        if r["series"] != "refinement" or r["method"] not in ("openfoam", "direct"):
            continue
        if r["method"] == "direct" and (r["linearization"], r["initial"]) != ("newton", "rest"):
            continue
        if r["method"] == "openfoam" and not (r["converged"] and _default_settings(r)):
            continue
        key = f"{r['scene']}|{r['method']}|grading={r['grading']:g}"
        out.setdefault(key, []).append(r)
    result = {}
    for key, rs in out.items():
        if len({r["cells"] for r in rs}) < 2:
            continue
        result[key] = {
            m: observed_orders([r["cells"] for r in rs], [r.get(m) for r in rs])
            for m in ORDER_METRICS
        }
    return result


def _default_settings(r: dict[str, Any]) -> bool:
    return (
        r["linearization"] == "newton"
        and r["relaxation"] == 1.0
        and r["initial"] == "rest"
        and r["linear_solver"] == _DEFAULT_U_SOLVER
    )


def _find(rows, **kw) -> list[dict[str, Any]]:
    return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]


def analyse(bench: Bench, default_name: str, mesh_default: tuple[int, float]) -> None:
    """Orders, overhead ratios, targets and the recommended default mesh into ``bench.info``."""
    rows = bench.rows
    info = bench.info
    info["observed_orders"] = analyse_orders(rows)
    n0, g0 = mesh_default
    # overhead of OpenFOAM against the in-process limit, default scene and mesh
    ofr = [
        r
        for r in _find(rows, scene=default_name, method="openfoam", cells=n0, grading=g0)
        if r["converged"] and _default_settings(r)
    ]
    direct = {
        (r["linearization"], r["initial"]): r
        for r in _find(rows, scene=default_name, method="direct", cells=n0, grading=g0)
    }
    ana = _find(rows, scene=default_name, method="analytic", cells=n0, grading=g0)
    bd = info.get("breakdown", {})
    cli = bd.get("fricoll_run", {}).get(
        "total_wall_time_s", ofr[0]["total_wall_time_s"] if ofr else math.nan
    )
    if ofr and direct:
        newton = direct[("newton", "rest")]["solver_wall_time_s"]
        inv = direct[("flux-inversion", "")]["solver_wall_time_s"]
        info["overhead"] = {
            "mesh": {"cells": n0, "grading": g0},
            "fricoll_run_total_s": cli,
            "simpleFoam_s": ofr[0]["solver_wall_time_s"],
            "direct_newton_from_rest_s": newton,
            "direct_newton_from_theory_s": direct[("newton", "theory")]["solver_wall_time_s"],
            "direct_flux_inversion_s": inv,
            "analytic_evaluation_s": ana[0]["solver_wall_time_s"] if ana else math.nan,
            "ratio_fricoll_run_to_direct_newton": cli / newton,
            "ratio_simpleFoam_to_direct_newton": ofr[0]["solver_wall_time_s"] / newton,
            "ratio_fricoll_run_to_flux_inversion": cli / inv,
            "ratio_fricoll_run_to_analytic": cli / ana[0]["solver_wall_time_s"]
            if ana
            else math.nan,
            "iterations_openfoam": ofr[0]["iterations"],
            "iterations_direct_newton_from_rest": direct[("newton", "rest")]["iterations"],
        }
    # targets
    targets: dict[str, Any] = {}
    if ofr:
        r = ofr[0]
        targets["wall_time"] = {
            "target_s": TARGET_WALL_S,
            "measured_s": cli,
            "met": cli <= TARGET_WALL_S,
        }
        vis = [
            x
            for x in rows
            if x["scene"] == default_name and x["method"] == "analytic" and x.get("cells") == n0
        ]
        floor = vis[0]["discharge_rel_error_viscous"] if vis else math.nan
        best = min(
            (
                x
                for x in rows
                if x["scene"] == default_name and x["method"] == "openfoam" and x["converged"]
            ),
            key=lambda x: abs(x["discharge_rel_error"]),
        )
        targets["discharge"] = {
            "target_rel": TARGET_DISCHARGE,
            "measured_rel_at_default_mesh": r["discharge_rel_error"],
            "best_rel": best["discharge_rel_error"],
            "best_at": {"cells": best["cells"], "grading": best["grading"]},
            "model_difference_rel": -floor / (1.0 + floor) if floor == floor else math.nan,
            "discretisation_error_rel_at_default_mesh": r["discharge_rel_error_viscous"],
            "met": abs(r["discharge_rel_error"]) <= TARGET_DISCHARGE,
            "met_against_viscous_reference": abs(r["discharge_rel_error_viscous"])
            <= TARGET_DISCHARGE,
        }
    from_rest = [
        x
        for x in rows
        if x["scene"] == default_name
        and x["method"] == "openfoam"
        and x["initial"] == "rest"
        and x["converged"]
        and x["linearization"] == "newton"
        and x["relaxation"] == 1.0
        and x["linear_solver"] == _DEFAULT_U_SOLVER
    ]
    if from_rest:
        worst = max(from_rest, key=lambda x: x["iterations"])
        targets["iterations"] = {
            "target": TARGET_ITERATIONS,
            "max_from_rest_default_settings": worst["iterations"],
            "at": {"cells": worst["cells"], "grading": worst["grading"]},
            "at_default_mesh": ofr[0]["iterations"] if ofr else None,
            "met": worst["iterations"] <= TARGET_ITERATIONS,
        }
    key = f"{default_name}|openfoam|grading=1"
    if key in info["observed_orders"]:
        o = info["observed_orders"][key]["profile_l2_rel_error_interior_viscous"]
        targets["order"] = {
            "target": TARGET_ORDER,
            "metric": "interior L2 error against the viscous reference, uniform refinement",
            "observed_finest_pair": o["finest_pair"],
            "observed_fit_last3": o["fit_last3"],
            "met": o["finest_pair"] >= TARGET_ORDER,
        }
    info["targets"] = targets
    # recommendation: a mesh (cells, grading) of the refinement series, judged on every scene
    info["recommendation"] = recommend(rows, default_name)
    rec = info["recommendation"]
    for m in bd.get("mesh_comparison", []):
        if (m["cells"], m["grading"]) == (rec.get("cells"), rec.get("grading")):
            rec["fricoll_run_total_s_alternating"] = m["total_wall_time_s"]
        if (m["cells"], m["grading"]) == mesh_default:
            rec["default_mesh_fricoll_run_total_s_alternating"] = m["total_wall_time_s"]


def recommend(rows: list[dict[str, Any]], default_name: str) -> dict[str, Any]:
    """The fewest cells (then the smallest worst discharge error) such that on every scene of
    the refinement series the run converged, the discretisation error of the discharge (against
    the viscous reference) is at most RECOMMEND_DISCHARGE, the interior cells are within
    RECOMMEND_INTERIOR_MAX of the reference, and `fricoll run` of the default scene took at
    most TARGET_WALL_S. Cells, not the measured wall time, break ties: up to 1280 cells the wall
    time is flat within its run-to-run noise."""
    ref = [
        x
        for x in rows
        if x["method"] == "openfoam" and x["series"] == "refinement" and _default_settings(x)
    ]
    scenes = {x["scene"] for x in ref}
    table = []
    for mesh in sorted({(x["cells"], x["grading"]) for x in ref}):
        rs = [x for x in ref if (x["cells"], x["grading"]) == mesh]
        if {x["scene"] for x in rs} != scenes:
            continue
        ok = all(x["converged"] for x in rs)
        worst_q = max(abs(x["discharge_rel_error_viscous"]) for x in rs) if ok else math.inf
        worst_i = max(x["profile_max_rel_error_interior_viscous"] for x in rs) if ok else math.inf
        t = [x["total_wall_time_s"] for x in rs if x["scene"] == default_name]
        table.append(
            {
                "cells": mesh[0],
                "grading": mesh[1],
                "worst_discharge_rel_error_viscous": worst_q,
                "worst_profile_max_rel_error_interior_viscous": worst_i,
                "default_scene_total_wall_time_s": t[0] if t else math.nan,
                "meets": ok
                and worst_q <= RECOMMEND_DISCHARGE
                and worst_i <= RECOMMEND_INTERIOR_MAX
                and (not t or t[0] <= TARGET_WALL_S),
            }
        )
    rule = (
        f"fewest cells such that on every scene ({', '.join(sorted(scenes))}) the run "
        f"converged, |discharge error vs viscous reference| <= {RECOMMEND_DISCHARGE:g}, interior "
        f"max error vs viscous reference <= {RECOMMEND_INTERIOR_MAX:g}, and `fricoll run` of "
        f"the default scene <= {TARGET_WALL_S:g} s; ties: smallest worst discharge error"
    )
    cands = [t for t in table if t["meets"]]
    if not cands:
        return {"rule": rule, "note": "no mesh met the rule", "table": table}
    best = min(cands, key=lambda t: (t["cells"], t["worst_discharge_rel_error_viscous"]))
    return {"rule": rule, **best, "table": table}


# --- outputs ---------------------------------------------------------------------------------

CSV_COLUMNS = (
    "scene",
    "closure",
    "method",
    "series",
    "cells",
    "grading",
    "linearization",
    "relaxation",
    "initial",
    "linear_solver",
    "repeats",
    "converged",
    "compiled",
    "iterations",
    "solver_wall_time_s",
    "total_wall_time_s",
    "run_scene_wall_time_s",
    "startup_exit_s",
    *_BREAKDOWN_KEYS,
    "discharge_m2_s",
    "discharge_rel_error",
    "profile_max_rel_error_interior",
    "profile_l2_rel_error_interior",
    "profile_max_rel_error_all",
    "bed_shear_stress_rel_error",
    "discharge_rel_error_viscous",
    "profile_max_rel_error_interior_viscous",
    "profile_l2_rel_error_interior_viscous",
    "profile_max_rel_error_all_viscous",
    "bed_shear_stress_rel_error_viscous",
    "direct_max_rel_diff",
    "direct_discharge_rel_diff",
    "replay_converged",
    "replay_iterations",
    "error",
)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.10g}"
    return str(v)


def write_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for r in rows:
            w.writerow([_fmt(r.get(c)) for c in CSV_COLUMNS])
    return path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_FLOOR = 1e-13  # plotted in place of an error of exactly zero


def _front(points: list[tuple[float, float, Any]]) -> list[tuple[float, float, Any]]:
    """Pareto front (time, error, label): the runs that no faster run beats on error."""
    front, best = [], math.inf
    for t, e, lab in sorted(points, key=lambda p: (p[0], p[1])):
        if e < best:
            front.append((t, e, lab))
            best = e
    return front


def plot_pareto(rows: list[dict[str, Any]], path: Path, default_name: str) -> Path:
    """Error against wall time. Top: every scene and method (log time). Bottom: the default
    scene's `fricoll run` runs, linear time, with the Pareto front and its meshes labelled."""
    plt = _pyplot()
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    colors = {s: f"C{i}" for i, s in enumerate(scenes)}
    metrics = (
        ("discharge_rel_error_viscous", "|discharge error|", "discharge"),
        ("profile_l2_rel_error_interior_viscous", "interior L2 error", "interior (y/h <= 0.9)"),
    )
    fig, axes = plt.subplots(2, 2, figsize=(13, 11))

    def err(r: dict[str, Any], m: str) -> float:
        return max(abs(r[m]), _FLOOR)

    for col, (mv, label, title) in enumerate(metrics):
        ax = axes[0, col]
        for s in scenes:
            c = colors[s]
            of = [
                r for r in rows if r["scene"] == s and r["method"] == "openfoam" and r["converged"]
            ]
            dn = [
                r
                for r in rows
                if r["scene"] == s
                and r["method"] == "direct"
                and r["linearization"] == "newton"
                and r["initial"] == "rest"
            ]
            ax.loglog(
                [r["total_wall_time_s"] for r in of],
                [err(r, mv) for r in of],
                "o",
                color=c,
                ms=4,
                label=f"{s}: fricoll run",
            )
            ax.loglog(
                [r["solver_wall_time_s"] for r in of],
                [err(r, mv) for r in of],
                ".",
                color=c,
                ms=3,
                alpha=0.5,
                label=f"{s}: simpleFoam alone",
            )
            ax.loglog(
                [r["solver_wall_time_s"] for r in dn],
                [err(r, mv) for r in dn],
                "x",
                color=c,
                ms=4,
                label=f"{s}: direct Newton, in-process",
            )
            model = [
                abs(r[mv])
                for r in rows
                if r["scene"] == s and r["method"] == "analytic" and r["cells"] >= 160
            ]
            if model:
                ax.axhline(
                    statistics.median(model),
                    color=c,
                    ls="--",
                    lw=0.8,
                    label=f"{s}: (30)-(31) against the viscous reference",
                )
        ax.set_title(f"{title}: all scenes", fontsize=10)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(f"{label} against the viscous reference [-]")
        ax.grid(alpha=0.3, which="both")

        ax = axes[1, col]
        of = [
            r
            for r in rows
            if r["scene"] == default_name and r["method"] == "openfoam" and r["converged"]
        ]
        shown = [r for r in of if r["total_wall_time_s"] <= 3.0]
        for series, marker in (("refinement", "o"), ("grading", "s"), ("settings", "^")):
            rs = [r for r in shown if r["series"] == series]
            ax.semilogy(
                [r["total_wall_time_s"] for r in rs],
                [err(r, mv) for r in rs],
                marker,
                color="C0",
                mfc="none",
                ms=5,
                label=f"{series} series",
            )
        front = _front([(r["total_wall_time_s"], err(r, mv), r) for r in of])
        ax.step(
            [p[0] for p in front],
            [p[1] for p in front],
            where="post",
            color="C3",
            lw=1.2,
            label="Pareto front",
        )
        for t, e, r in front:
            ax.annotate(
                f"{r['cells']}/{r['grading']:g}",
                (t, e),
                fontsize=7,
                xytext=(3, 3),
                textcoords="offset points",
                color="C3",
            )
        off = len(of) - len(shown)
        ax.set_title(f"{title}: {default_name} (front labelled cells/grading)", fontsize=10)
        if off:
            ax.text(
                0.01,
                0.01,
                f"{off} run(s) beyond 3 s not shown",
                fontsize=7,
                transform=ax.transAxes,
            )
        ax.set_xlabel("wall time of `fricoll run` [s]")
        ax.set_ylabel(f"{label} against the viscous reference [-]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper right")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="center",
        ncol=4,
        fontsize=6.5,
        frameon=False,
        bbox_to_anchor=(0.5, 0.5),
    )
    fig.subplots_adjust(left=0.07, right=0.98, top=0.96, bottom=0.06, wspace=0.22, hspace=0.62)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_convergence(rows: list[dict[str, Any]], orders: dict[str, Any], path: Path) -> Path:
    """Error against cell count per scene, observed orders in the legend."""
    plt = _pyplot()
    scenes = list(dict.fromkeys(k.split("|")[0] for k in orders)) or ["(no refinement series)"]
    ncol = 2 if len(scenes) > 1 else 1
    nrow = math.ceil(len(scenes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.2 * ncol, 4.6 * nrow), squeeze=False)
    styles = (
        ("profile_l2_rel_error_interior_viscous", "o-", "L2 interior"),
        ("profile_max_rel_error_interior_viscous", "s--", "max interior"),
        ("discharge_rel_error_viscous", "^:", "|discharge|"),
    )
    for ax, s in zip(axes.ravel(), scenes, strict=False):
        for gi, g in enumerate(GRADINGS):
            key = f"{s}|openfoam|grading={g:g}"
            if key not in orders:
                continue
            for metric, style, label in styles:
                o = orders[key][metric]
                if not o["cells"]:
                    continue
                ax.loglog(
                    o["cells"],
                    [max(e, _FLOOR) for e in o["errors"]],
                    style,
                    color=f"C{gi}",
                    ms=4,
                    label=f"{label}, grading {g:g}: p = {o['finest_pair']:.2f}",
                )
        th = orders.get(f"{s}|openfoam|grading=1")
        if th is not None and th["discharge_rel_error"]["cells"]:
            ax.loglog(
                th["discharge_rel_error"]["cells"],
                th["discharge_rel_error"]["errors"],
                ":",
                color="0.5",
                label="|discharge| vs (31), grading 1",
            )
        ax.set_title(f"{s} (against the viscous reference)", fontsize=10)
        ax.set_xlabel("cells")
        ax.set_ylabel("relative error [-]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6.5, loc="lower left")
    for ax in axes.ravel()[len(scenes) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --- the command -----------------------------------------------------------------------------


def run_bench(
    out: Path,
    quick: bool = False,
    scenes: list[str] | None = None,
    keep_cases: bool = False,
    cold_compile: bool | None = None,
    log=None,
) -> Bench:
    """Run the benchmark into ``out``; return what was measured (also written to ``out``)."""
    from fricoll.core.scene import Mesh, default_scene
    from fricoll.foam.environment import find_openfoam

    def say(msg: str) -> None:
        if log is not None:
            print(msg, file=log, flush=True)

    env = find_openfoam()  # fails early, with the setup hint, when OpenFOAM is missing
    scenes = list(scenes or (QUICK_SCENES if quick else FULL_SCENES))
    for s in scenes:
        load_bench_scene(s)  # a bad scene key stops here, before any run
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    bench = Bench()
    bench.info["machine"] = machine_info()
    bench.info["openfoam_version"] = env.version
    bench.info["command"] = "fricoll bench" + (" --quick" if quick else "")
    bench.info["quick"] = quick
    bench.info["scenes"] = scenes
    mesh_default = (Mesh().cells, Mesh().grading)
    bench.info["default_mesh"] = {"cells": mesh_default[0], "grading": mesh_default[1]}
    default_name = default_scene().name

    # a warm cache: the first run compiles if needed, and is not counted
    wall, _rc, err, warm = run_cli(default_scene(), out / "runs" / "warm-up")
    if warm is None:
        raise FricollError(f"warm-up `fricoll run` failed: {err.strip()}")
    bench.info["warm_up"] = {"total_wall_time_s": wall, "compiled": warm["compiled"]}
    shutil.rmtree(out / "runs" / "warm-up" / "run" / "case", ignore_errors=True)

    variants = plan(quick, scenes)
    grids = list(
        dict.fromkeys(
            Variant(v.scene, v.cells, v.grading, v.series) for v in variants if v.default_settings
        )
    )
    for i, v in enumerate(variants, 1):
        row = measure_openfoam(v, out, keep_cases)
        bench.rows.append(row)
        say(
            f"bench [{i}/{len(variants)}] {row['scene']} {v.cells} cells grading {v.grading:g} "
            f"{v.linearization} relax {v.relaxation:g} from {v.initial} {v.linear_solver}: "
            + (
                f"{row['iterations']} it, {row['total_wall_time_s']:.2f} s, q error "
                f"{100 * row['discharge_rel_error']:+.4f} % (vs viscous "
                f"{100 * row['discharge_rel_error_viscous']:+.2e} %)"
                if row["converged"]
                else f"FAILED: {row['error']}"
            )
        )
    for v in grids:
        bench.rows.extend(measure_in_process(v))
    say("bench: timing breakdown of the default `fricoll run`")
    rec = recommend(bench.rows, default_name)
    others = []
    if not quick and "cells" in rec and (rec["cells"], rec["grading"]) != mesh_default:
        others.append((rec["cells"], rec["grading"]))
    bench.info["breakdown"] = measure_breakdown(out, quick, tuple(others))
    bench.info["relaxation_study"] = relaxation_study(quick)
    if cold_compile if cold_compile is not None else not quick:
        say("bench: cold compile (empty library cache)")
        bench.info["cold_compile"] = measure_cold_compile(out)
    analyse(bench, default_name, mesh_default)
    write_csv(bench.rows, out / "bench.csv")
    plot_pareto(bench.rows, out / "pareto.png", default_name)
    plot_convergence(bench.rows, bench.info["observed_orders"], out / "convergence.png")
    bench.info["bench_wall_time_s"] = time.perf_counter() - t_start
    (out / "bench.json").write_text(json.dumps(json_safe(bench.info), indent=2) + "\n")
    return bench


def cmd_bench(args: argparse.Namespace) -> int:
    out = Path(args.out)
    scenes = args.scenes.split(",") if args.scenes else None
    bench = run_bench(
        out,
        quick=args.quick,
        scenes=scenes,
        keep_cases=args.keep_cases,
        cold_compile=False if args.no_cold_compile else None,
        log=sys.stderr,
    )
    info = bench.info
    print(
        f"bench: {len(bench.rows)} rows in {out}/bench.csv; bench.json, pareto.png, convergence.png"
    )
    ov = info.get("overhead", {})
    if ov:
        print(
            f"  default scene, {ov['mesh']['cells']} cells grading {ov['mesh']['grading']:g}: "
            f"fricoll run {ov['fricoll_run_total_s']:.2f} s, simpleFoam "
            f"{ov['simpleFoam_s']:.3f} s, direct Newton {1e3 * ov['direct_newton_from_rest_s']:.2f}"
            f" ms (ratio {ov['ratio_fricoll_run_to_direct_newton']:.0f}), analytic "
            f"{1e6 * ov['analytic_evaluation_s']:.0f} us"
        )
    for name, t in info.get("targets", {}).items():
        print(f"  target {name}: {'met' if t.get('met') else 'NOT met'}")
    rec = info.get("recommendation", {})
    if "cells" in rec:
        print(f"  recommended default mesh: cells = {rec['cells']}, grading = {rec['grading']:g}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` sub-command."""
    p = sub.add_parser(
        "bench",
        help="run time against error: refinement series and solver settings",
        description="Refinement series (10 to 1280 cells, uniform and graded) of several "
        "scenes and a sweep of solver settings, each run as `fricoll run`, beside an "
        "in-process direct solve of the same discrete equations and the analytic profile. "
        "Writes bench.csv, bench.json, pareto.png and convergence.png.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a small real benchmark for CI (under a minute): default scene from 10 to 160 "
        "cells plus the default mesh, two other scenes at 40 cells",
    )
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT, help=f"default {DEFAULT_OUT}")
    p.add_argument(
        "--scenes",
        metavar="LIST",
        help="comma-separated scene keys: 'default', stems of scenes/*.toml, or TOML paths "
        f"(default {','.join(FULL_SCENES)}; --quick: {','.join(QUICK_SCENES)})",
    )
    p.add_argument("--keep-cases", action="store_true", help="keep every run's OpenFOAM case")
    p.add_argument(
        "--no-cold-compile",
        action="store_true",
        help="skip the cold-compile measurement of the full run (about 20 s)",
    )
    p.set_defaults(func=cmd_bench)

"""A channel cross-section: scene -> case -> (blockMesh) + checkMesh + simpleFoam -> evaluation
against the in-process 2-D reference (:mod:`fricoll.solvers.section`).

The case is the 1-D column's case (:mod:`fricoll.foam.case`: the same fvOptions, the same C++,
the same compiled library) with the section's files on top (``foamcase/section/template``:
``0/U`` and ``0/p`` with the patches ``bed``, ``walls``, ``surface``, ``symmetry``,
``upstream``/``downstream``, an ``Allrun`` that meshes, checks and runs serial or parallel) and
its mesh (:mod:`fricoll.foam.section_mesh`: a blockMeshDict, or ``constant/polyMesh`` made
with gmsh). A symmetric section is meshed as its half ``z >= 0``; discharges and forces of the
summary are for the whole section.
"""

from __future__ import annotations

import math
import re
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError
from fricoll.base.resources import foamcase_dir
from fricoll.core.numerics import discharge_tolerance, residual_tolerance, slip_velocity_floor
from fricoll.core.reference import Reference, reference
from fricoll.core.scene import Scene
from fricoll.core.section_geometry import WettedSection
from fricoll.core.section_scene import gmsh_cell_sizes, uses_gmsh, wetted_section
from fricoll.foam.case import CodedSource, _num, case_values, coded_source, write_case
from fricoll.foam.column import (
    INTERIOR_FRACTION,
    ConvergenceBar,
    SimpleMonitor,
    check_converged,
)
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import latest_time, read_field, read_points, read_vector_field
from fricoll.foam.library_cache import ensure_library
from fricoll.foam.runner import finish_case, run_app, run_solver
from fricoll.foam.section_mesh import (
    BlockSection,
    PlanarMesh,
    SectionMesh,
    SurveyedSection,
    extrude,
    mesh_polygon,
    mesh_values,
    write_block_mesh_dict,
    write_poly_mesh,
)
from fricoll.solvers.section import (
    SceneLaw,
    SectionSolution,
    scene_loading,
    solve_section,
    trapezoid_mesh,
)
from fricoll.solvers.section import SectionMesh as P1Mesh

SECTION_COLUMNS = ("y_m", "z_m", "u_foam_m_s", "u_reference_m_s", "shear_rate_1_s")
#: gmsh refines to the bed cell size along these patches: the no-slip boundaries and the free
#: surface, where the frictional-collisional profile has its log singularity (docs/model.md)
REFINED_PATCHES = ("bed", "walls", "surface")
#: the in-process reference is solved on a mesh this many times finer in each direction
REFERENCE_REFINEMENT = 2
_FORCES = re.compile(r"^fricoll: forces \[N\] (.*)$", re.M)
_TEMPLATE_FILES = ("0/U", "0/p", "Allrun", "Allclean", "system/fvSolution")


@dataclass(frozen=True)
class SectionPlan:
    """What a section scene becomes, computed once per run and passed on."""

    wetted: WettedSection  #: the whole wetted polygon
    mesh: SectionMesh  #: what the case's mesh is made from
    half: bool  #: only z >= 0 is meshed (symmetry plane at z = 0)
    planar: PlanarMesh | None  #: the gmsh mesh (surveyed, flat trapezoids), else None

    @property
    def factor(self) -> float:
        """Whole section / meshed part (2 for a half)."""
        return 2.0 if self.half else 1.0

    @property
    def length(self) -> float:
        """Length of the one cell down the slope [m]."""
        return self.mesh.slope_length()


def _gmsh_polygon(scene: Scene, wetted: WettedSection) -> tuple[np.ndarray, list[str], bool]:
    """The polygon gmsh meshes and its patch per edge: the half of a symmetric section."""
    half = wetted.symmetric
    poly = wetted.half() if half else wetted.polygon
    n = len(poly)
    bank = "walls" if scene.channel.shape == "trapezoidal" else "bed"
    if half:  # bed edges, the surface edge n-2 -> n-1, the symmetry edge n-1 -> 0
        edges = ["bed" if k == 0 else bank for k in range(n - 2)] + ["surface", "symmetry"]
    else:  # bed and banks, then the closing surface edge
        edges = ["bed" if 0 < k < n - 2 else bank for k in range(n - 1)] + ["surface"]
        if bank == "bed":
            edges = ["bed"] * (n - 1) + ["surface"]
    return poly, edges, half


def plan_section(scene: Scene) -> SectionPlan:
    """The section's polygon and mesh (gmsh runs here for surveyed and flat sections)."""
    c, m = scene.channel, scene.mesh
    wetted = wetted_section(c)
    if not uses_gmsh(c.shape or "rectangular", c.bank_angle):
        assert m.cells_across and m.cells_depth and m.grading_across and m.grading_depth
        block = BlockSection(
            shape="trapezoidal" if c.shape == "trapezoidal" else "rectangular",
            width=float(c.width or 0.0),
            depth=c.depth,
            bank_angle_deg=float(c.bank_angle or 90.0) if c.shape == "trapezoidal" else 90.0,
            cells_across=m.cells_across,
            cells_depth=m.cells_depth,
            grading_across=m.grading_across,
            grading_depth=m.grading_depth,
        )
        return SectionPlan(wetted, block, True, None)
    assert m.cells_depth and m.bed_cell_ratio
    size, bed_size = gmsh_cell_sizes(c.depth, m.cells_depth, m.bed_cell_ratio)
    poly, edges, half = _gmsh_polygon(scene, wetted)
    planar = mesh_polygon(poly, edges, size, bed_size, quads=True, refined=REFINED_PATCHES)
    surveyed = SurveyedSection(
        points=tuple(map(tuple, wetted.polygon.tolist())),
        depth=c.depth,
        cell_size=size,
        bed_cell_size=bed_size,
    )
    return SectionPlan(wetted, surveyed, half, planar)


def section_values(scene: Scene, plan: SectionPlan, ref: Reference) -> dict[str, str]:
    """The section's entries of ``system/sceneValues`` (beside the 1-D column's)."""
    c = scene.channel
    smooth = c.sidewall == "smooth"
    out = {
        "sectionLength": _num("sectionLength", plan.length),
        # the coded source's discharge is int(u) dV / bedArea: per meshed part [m^3/s]
        "bedArea": _num("bedArea", plan.length),
        "wallCondition": "noSlip" if c.sidewall == "rough" else "slip",
        "slidingPatches": "(walls)" if smooth else "()",
        "wallFriction": _num("wallFriction", (c.wall_friction or 0.0) if smooth else 0.0),
        "slipVelocityFloor": _num(
            "slipVelocityFloor", slip_velocity_floor(scene, ref) if smooth else 0.0
        ),
        "velocitySolver": "PBiCGStab",
        "velocityRelTol": "1e-6",
    }
    if isinstance(plan.mesh, BlockSection):
        out.update({k: v for k, v in mesh_values(plan.mesh).items() if k != "depth"})
    return out


_SECTION_GROUPS = (
    ("Cross-section: cell length down the slope [m]; blockMesh numbers", (
        "sectionLength", "bedHalfWidth", "surfaceHalfWidth", "cellsAcross", "cellsDepth",
        "gradingAcross", "gradingDepth")),
    ("Cross-section: sidewall condition for U, velocity solver", (
        "wallCondition", "velocitySolver", "velocityRelTol")),
)  # fmt: skip


def write_section_case(
    scene: Scene,
    case: Path,
    plan: SectionPlan,
    code: CodedSource | None = None,
    ref: Reference | None = None,
    parallel: int = 1,
) -> Path:
    """Write the section case of ``scene`` into ``case`` (the column case, the section's
    files on top, its mesh; a decomposeParDict for ``parallel`` > 1)."""
    ref = ref or reference(scene)
    values = case_values(scene, ref)
    values.update(section_values(scene, plan, ref))
    groups = [(t, tuple(k for k in keys if k in values)) for t, keys in _SECTION_GROUPS]
    write_case(scene, case, code, ref, values=values, extra_groups=groups, kind="section")
    template = foamcase_dir() / "section" / "template"
    for rel in _TEMPLATE_FILES:
        src, dst = template / rel, case / rel
        shutil.copyfile(src, dst)
        if src.stat().st_mode & 0o111:
            dst.chmod(0o755)
    if scene.solver.relaxation == 1.0:  # no relax(1): see the comment in fvSolution
        fv = case / "system" / "fvSolution"
        text = fv.read_text()
        line = "    equations   { U $relaxation; }\n"
        assert line in text, "the section fvSolution template has the equations line"
        fv.write_text(text.replace(line, "    // equations: none ([solver] relaxation = 1)\n"))
    (case / "system" / "blockMeshDict").unlink()
    if isinstance(plan.mesh, BlockSection):
        write_block_mesh_dict(case, plan.mesh)
    else:
        assert plan.planar is not None
        write_poly_mesh(case, extrude(plan.planar, plan.length))
    if parallel > 1:
        (case / "system" / "decomposeParDict").write_text(decompose_dict(parallel))
    return case


def decompose_dict(n: int) -> str:
    """``system/decomposeParDict`` for ``n`` subdomains: strips across the channel (method
    simple, z split in ``n``). Debian's v1912 loads a dummy scotch library, so the
    geometric methods are the ones that work here."""
    from fricoll.foam.case import foam_header

    return (
        foam_header("decomposeParDict", location="system")
        + f"\nnumberOfSubdomains {int(n)};\n\nmethod          simple;\n\n"
        "simpleCoeffs\n{\n"
        f"    n           (1 1 {int(n)});   // x down the slope, y up, z across\n"
        "    delta       0.001;\n}\n\n"
        "// ************************************************************************* //\n"
    )


@dataclass
class SectionRun:
    """A converged section run, evaluated against the in-process reference."""

    case: Path
    summary: dict[str, Any]
    table: dict[str, np.ndarray]  #: cell-wise columns, :data:`SECTION_COLUMNS`
    reference: SectionSolution
    plan: SectionPlan


def run_section(
    scene: Scene,
    case: Path,
    env: FoamEnvironment,
    progress: bool = False,
    timeout_s: float | None = None,
    vtk: bool = False,
    notify: Callable[[str], None] | None = None,
    collect: Callable[[Path], Path] | None = None,
    on_solve: Callable[[], None] | None = None,
    parallel: int = 1,
) -> SectionRun:
    """Write, mesh, check and run the section of ``scene`` in ``case``; solve the in-process
    reference while OpenFOAM runs; evaluate. Raise SolverError (case kept) on failure."""
    import threading

    timings: dict[str, float] = {}
    ref = reference(scene)
    code = coded_source()
    t = time.perf_counter()
    plan = plan_section(scene)
    timings["mesh_s"] = time.perf_counter() - t
    t = time.perf_counter()
    write_section_case(scene, case, plan, code, ref, parallel)
    timings["write_case_s"] = time.perf_counter() - t
    t = time.perf_counter()
    compiled = ensure_library(env, code, case, notify=notify)
    timings["library_s"] = time.perf_counter() - t
    env.hand_over(case)
    if on_solve is not None:
        on_solve()
    # the reference solve is numpy/scipy work that releases the GIL in its kernels: run it in
    # a thread beside OpenFOAM's processes
    box: dict[str, Any] = {}

    def solve_reference() -> None:
        try:
            t0 = time.perf_counter()
            box["solution"] = reference_solution(scene, plan, ref)
            box["time"] = time.perf_counter() - t0
        except BaseException as exc:  # reported after the OpenFOAM run
            box["error"] = exc

    worker = threading.Thread(target=solve_reference, name="fricoll-reference", daemon=True)
    worker.start()
    if isinstance(plan.mesh, BlockSection):
        timings["blockMesh_s"] = run_app(env, "blockMesh", case).wall_time_s
    check = run_app(env, "checkMesh", case, args=("-constant",))
    timings["checkMesh_s"] = check.wall_time_s
    tol = discharge_tolerance(scene)
    q_scale = ref.discharge * plan.wetted.surface_width / plan.factor
    bar = ConvergenceBar(tol, scene.solver.discharge_checks, scene.name) if progress else None
    monitor = SimpleMonitor(q_scale, tol, bar)
    try:
        solve = run_solver(env, "simpleFoam", case, parallel, monitor, timeout_s, timings)
    finally:
        if bar is not None:
            bar.close()
    timings["simpleFoam_s"] = solve.wall_time_s
    check_converged(scene, monitor, solve, tol, case)
    if parallel > 1:
        timings["reconstructPar_s"] = run_app(
            env, "reconstructPar", case, args=("-latestTime",)
        ).wall_time_s
    iterations = int(float(solve.last_time)) if solve.last_time else 0
    local, vtk_rel = finish_case(env, case, vtk, collect, timings)
    t = time.perf_counter()
    worker.join()
    timings["reference_wait_s"] = time.perf_counter() - t
    if "error" in box:
        raise FricollError(f"the in-process reference solve failed: {box['error']}")
    solution: SectionSolution = box["solution"]
    timings["reference_s"] = box["time"]
    t = time.perf_counter()
    summary, table = evaluate_section(scene, local, plan, ref, solution)
    timings["read_results_s"] = time.perf_counter() - t
    summary.update(
        {
            "converged": True,
            "iterations": iterations,
            "compiled": compiled,
            "parallel": parallel,
            "discharge_tolerance_used": tol,
            "residual_tolerance_used": residual_tolerance(scene),
            "mesh_max_non_orthogonality_deg": _check_value(check.log, _NON_ORTHO),
            "mesh_max_skewness": _check_value(check.log, _SKEW),
            "openfoam_version": env.version,
            "solver_wall_time_s": timings["simpleFoam_s"],
        }
    )
    if vtk_rel is not None:
        summary["vtk_file"] = str(local / vtk_rel)
    summary["timings_s"] = timings
    return SectionRun(local, summary, table, solution, plan)


_NON_ORTHO = re.compile(r"Mesh non-orthogonality Max: ([-+.\deE]+)")
_SKEW = re.compile(r"Max skewness = ([-+.\deE]+)")


def _check_value(log: Path, pattern: re.Pattern[str]) -> float:
    m = pattern.search(log.read_text(errors="replace")) if log.is_file() else None
    return float(m.group(1).rstrip(".")) if m else math.nan


# --- the in-process reference ----------------------------------------------------------------


def reference_mesh(scene: Scene, plan: SectionPlan) -> P1Mesh:
    """A P1 triangulation of the meshed part (z >= 0 for a half), :data:`REFERENCE_REFINEMENT`
    times finer than the case: the same grading for blockMesh sections, gmsh triangles of the
    same polygon otherwise."""
    r = REFERENCE_REFINEMENT
    mesh = plan.mesh
    if isinstance(mesh, BlockSection):
        m = trapezoid_mesh(
            mesh.width,
            mesh.depth,
            mesh.bank_angle_deg,
            r * mesh.cells_across,
            r * mesh.cells_depth,
            surface_grading=mesh.grading_depth,
            wall_grading=mesh.grading_across,
            half=True,
        )
        pts = m.points * np.array([-1.0, 1.0])  # solvers.section meshes z <= 0: mirror
        tri = m.triangles[:, ::-1]  # keep them counter-clockwise
        return P1Mesh(pts, tri, m.edges, m.tags)
    poly, edges, _half = _gmsh_polygon(scene, plan.wetted)
    assert isinstance(mesh, SurveyedSection)
    bed = mesh.bed_cell_size or mesh.cell_size
    planar = mesh_polygon(
        poly, edges, mesh.cell_size / r, bed / r, quads=False, refined=REFINED_PATCHES
    )
    names = {"bed": "bed", "walls": "wall", "surface": "surface", "symmetry": "symmetry"}
    e = np.array(list(planar.boundary.keys()), dtype=np.int64)
    tags = tuple(names[planar.boundary[k]] for k in planar.boundary)
    return P1Mesh(planar.nodes, np.array(planar.elements, dtype=np.int64), e, tags)


def reference_solution(scene: Scene, plan: SectionPlan, ref: Reference) -> SectionSolution:
    """The in-process 2-D solution of the scene's law on :func:`reference_mesh`."""
    from fricoll.core.local_law import LocalLaw

    c = scene.channel
    smooth = c.sidewall == "smooth"
    return solve_section(
        reference_mesh(scene, plan),
        SceneLaw(LocalLaw.from_scene(scene, ref)),
        scene_loading(scene),
        sidewall=c.sidewall or "rough",
        wall_friction=c.wall_friction if smooth else None,
        slip_regularization=slip_velocity_floor(scene, ref) if smooth else None,
    )


# --- evaluation ------------------------------------------------------------------------------


def section_cells(case: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z, y, area) of each cell from its face on the ``upstream`` patch (each cell of the
    one-cell-thick mesh has exactly one there): centroid and area of that polygon [m, m^2]."""
    d = case / "constant" / "polyMesh"
    pts = read_points(case)
    faces = _read_faces(d / "faces")
    owner = _read_labels(d / "owner")
    start, n = _patch_range(d / "boundary", "upstream")
    cells = owner[start : start + n]
    ncell = int(np.max(owner)) + 1
    z = np.empty(ncell)
    y = np.empty(ncell)
    a = np.empty(ncell)
    seen = np.zeros(ncell, dtype=bool)
    for f, c in zip(range(start, start + n), cells, strict=True):
        p = pts[faces[f]][:, [2, 1]]  # (z, y)
        zz, yy = p[:, 0], p[:, 1]
        cross = zz * np.roll(yy, -1) - np.roll(zz, -1) * yy
        area = 0.5 * float(np.sum(cross))
        z[c] = float(np.sum((zz + np.roll(zz, -1)) * cross)) / (6 * area)
        y[c] = float(np.sum((yy + np.roll(yy, -1)) * cross)) / (6 * area)
        a[c] = abs(area)
        seen[c] = True
    if not seen.all():
        raise FricollError(f"{case}: {int((~seen).sum())} cells have no face on 'upstream'")
    return z, y, a


def _strip(raw: str) -> str:
    raw = re.sub(r"/\*.*?\*/", "", raw, flags=re.S)
    raw = re.sub(r"//[^\n]*", "", raw)
    return raw[raw.index("}", raw.index("FoamFile")) + 1 :]


def _read_faces(path: Path) -> list[list[int]]:
    body = _strip(path.read_text())
    body = body[body.index("(") + 1 :]
    return [list(map(int, m.group(1).split())) for m in re.finditer(r"\d+\(([\d ]+)\)", body)]


def _read_labels(path: Path) -> np.ndarray:
    body = _strip(path.read_text())
    body = body[body.index("(") + 1 : body.rindex(")")]
    return np.array(body.split(), dtype=np.int64)


def _patch_range(path: Path, name: str) -> tuple[int, int]:
    body = _strip(path.read_text())
    m = re.search(rf"\b{name}\s*\{{([^}}]*)\}}", body)
    if m is None:
        raise FricollError(f"{path}: no patch {name}")
    n = re.search(r"nFaces\s+(\d+);", m.group(1))
    s = re.search(r"startFace\s+(\d+);", m.group(1))
    if n is None or s is None:
        raise FricollError(f"{path}: patch {name} has no nFaces/startFace")
    return int(s.group(1)), int(n.group(1))


def read_forces(log: Path) -> dict[str, float]:
    """The last ``fricoll: forces [N] weight W <patch> F ...`` line of the solver log [N]."""
    found = _FORCES.findall(log.read_text(errors="replace"))
    if not found:
        raise FricollError(f"{log}: no 'fricoll: forces' line")
    words = found[-1].split()
    return {words[i]: float(words[i + 1]) for i in range(0, len(words) - 1, 2)}


def evaluate_section(
    scene: Scene,
    case: Path,
    plan: SectionPlan,
    ref: Reference,
    solution: SectionSolution,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The summary numbers and the cell table of a finished section case."""
    c, m = scene.channel, scene.material
    z, y, area = section_cells(case)
    last = latest_time(case)
    u = read_vector_field(last / "U")[:, 0]
    gd = read_field(last / "shearRate").ravel()
    if u.size != z.size:
        raise FricollError(f"{case}: {u.size} velocities for {z.size} cells")
    f = plan.factor
    q = f * float(np.sum(u * area))
    q_ref = f * solution.discharge
    u_ref = _interpolate(solution, z, y)
    interior = y <= INTERIOR_FRACTION * c.depth
    forces = read_forces(case / "log.simpleFoam")
    weight = forces.pop("weight")
    bed = forces.pop("bed", 0.0)
    walls = float(sum(forces.values()))
    total = bed + walls
    width = plan.wetted.surface_width
    q1 = ref.discharge
    out: dict[str, Any] = {
        "scene": scene.name,
        "closure": scene.model.closure,
        "kind": "section",
        "shape": c.shape,
        "sidewall": c.sidewall,
        "width_m": float(c.width) if c.width is not None else width,
        "surface_width_m": width,
        "depth_m": c.depth,
        "area_m2": plan.wetted.area,
        "wetted_perimeter_m": plan.wetted.wetted_perimeter,
        "half_section": plan.half,
        "cells": int(u.size),
        "discharge_foam_m3_s": q,
        "discharge_per_width_m2_s": q / width,
        "discharge_reference_m3_s": q_ref,
        "discharge_rel_error": (q - q_ref) / q_ref,
        "discharge_1d_m2_s": q1,
        "discharge_per_width_over_1d": q / width / q1,
        "mean_velocity_m_s": q / plan.wetted.area,
        "max_velocity_foam_m_s": float(np.max(u)),
        "velocity_max_rel_error": float(np.max(np.abs(u - u_ref)) / np.max(np.abs(u_ref))),
        # below the top 10 %: the free surface's log singularity meets the banks there
        "velocity_max_rel_error_interior": float(
            np.max(np.abs(u - u_ref)[interior]) / np.max(np.abs(u_ref))
        ),
        "weight_downslope_N_per_m": f * weight / plan.length,
        "bed_force_N_per_m": f * bed / plan.length,
        "wall_force_N_per_m": f * walls / plan.length,
        "wall_load_share": walls / total,
        "force_balance_rel_error": abs(total - weight) / weight,
        "reference_cells": int(solution.mesh.triangles.shape[0]),
        "reference_nodes": int(solution.mesh.points.shape[0]),
        "reference_wall_load_share": solution.wall_load_share,
        "reference_force_balance_rel_error": solution.force_balance_rel_error,
        "reference_newton_iterations": solution.iterations,
    }
    if c.sidewall == "smooth":
        # Jop, Forterre & Pouliquen (2005): width-averaged basal friction, for a rectangle
        rho_b_g_cos = m.buoyant_density * c.gravity * math.cos(c.theta)
        mu_b = f * bed / plan.length / width / (rho_b_g_cos * c.depth)
        jop = m.mixture_density / m.buoyant_density * math.tan(c.theta) - (
            (c.wall_friction or 0.0) * c.depth / width
        )
        out["basal_friction"] = mu_b
        out["jop_basal_friction"] = jop
        out["jop_deviation"] = mu_b - jop
    table = {
        "y_m": y,
        "z_m": z,
        "u_foam_m_s": u,
        "u_reference_m_s": u_ref,
        "shear_rate_1_s": gd,
    }
    return out, table


def _interpolate(solution: SectionSolution, z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P1 interpolation of the reference at (z, y) (matplotlib's exact linear interpolator)."""
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    p = solution.mesh.points
    tri = Triangulation(p[:, 0], p[:, 1], solution.mesh.triangles)
    out = np.asarray(LinearTriInterpolator(tri, solution.u)(z, y).filled(np.nan), dtype=float)
    if np.isnan(out).any():  # a cell centre outside the reference's polygon (round-off)
        bad = np.isnan(out)
        out[bad] = solution.velocity_at(z[bad], y[bad])
    return out


def section_csv(table: dict[str, np.ndarray]) -> bytes:
    """``section.csv``: :data:`SECTION_COLUMNS`, one row per cell of the case."""
    import io

    buf = io.StringIO()
    data = np.column_stack([table[k] for k in SECTION_COLUMNS])
    np.savetxt(buf, data, delimiter=",", header=",".join(SECTION_COLUMNS), comments="", fmt="%.12g")
    return buf.getvalue().encode()

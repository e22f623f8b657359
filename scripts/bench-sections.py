#!/usr/bin/env python3
"""Cross-section benchmark: converged discharges, OpenFOAM's run time against its error, the
sidewall curve q(W/h)/q_1D and the parallel speed-up.

Usage: .venv/bin/python scripts/bench-sections.py [--out DIR] [--img DIR] [--quick]

1. Converged reference values: the in-process P1 discharge (fricoll.solvers.section) of
   ``flume-rough-walls`` on n x n rectangles (n = 20..320, the default gradings) and of
   ``surveyed-gully`` on gmsh triangle meshes of element size depth/N (bed and surface
   depth/(2N), as the run's reference mesh), each solve timed; Richardson extrapolation where
   the last three values converge monotonically, else the last value with the last difference
   as its uncertainty.
2. OpenFOAM refinement series (``fricoll.api.run``, one run per mesh): cells, iterations,
   simpleFoam_s, wall_time_s, reference_s, the error against the converged value of step 1
   and the run's own ``discharge_rel_error``; the figure ``section-refinement.png``.
3. The recommendation: the cheapest mesh (least simpleFoam time) whose error against the
   converged value, plus that value's uncertainty, is at most 0.2 %.
4. The sidewall curve of the default scene with rough walls, W/h = 0.5..50, in-process only
   (each W/h on a wall-graded half-section mesh and once refined), and three OpenFOAM points;
   the figure ``section-width.png``.
5. Parallel speed-up: a large rectangle and the default one, serial and ``parallel=2`` one
   right after the other.

Every timed row records the machine's load: ``other_cores`` is the CPU time that processes
other than this script and its children used during the row, per second of wall time (0: the
machine was ours; 1: another job held a whole core of the two). The in-process reference of
each run is solved in a thread beside OpenFOAM (``reference_s``), so it competes with the
solver for the cores, as in a user's ``fricoll run``.

Writes ``DIR/sections.csv`` (one row per solve or run), ``DIR/sections.json`` (the tables, the
estimates, the recommendation, the machine), the runs under ``DIR/runs/`` and the two figures
into ``--img`` (default ``docs/img``; with ``--quick``, DIR). ``--quick``: 2-3 points per step,
no large parallel run, under 2 minutes.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import math
import os
import resource
import shutil
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

import fricoll
import fricoll.foam.environment  # imported now: the checkout may change meanwhile
from fricoll import api
from fricoll.base.errors import SceneError
from fricoll.base.jsonout import json_safe, machine_info
from fricoll.base.resources import foamcase_dir
from fricoll.core.local_law import LocalLaw
from fricoll.core.reference import reference
from fricoll.core.scene import SECTION_MESH_DEFAULTS, Scene, parse_scene
from fricoll.core.section_scene import wetted_section
from fricoll.foam.case import coded_source
from fricoll.foam.section import REFINED_PATCHES, _gmsh_polygon
from fricoll.foam.section_mesh import mesh_polygon
from fricoll.solvers.section import (
    SceneLaw,
    SectionMesh,
    SectionSolution,
    rectangle_mesh,
    scene_loading,
    solve_section,
)

RECT, GULLY, WIDE = "flume-rough-walls", "surveyed-gully", "glass-beads-water"
BOUND = 0.002  #: step 3: |error against the converged value| + its uncertainty <= 0.2 %
ISSUE_BOUND = 0.005  #: the issue's bound on discharge_rel_error (against the run's reference)
#: cells_across = cells_depth (W/2)/h ACROSS: the default's 40 across for 60 deep at W/2 = h
ACROSS = 2.0 / 3.0
RUN_TIMEOUT_S = 1200.0
#: step 4's OpenFOAM points: at 1efe41f the section default (newton, secant_blend 0.1) did not
#: converge in 2000 iterations at W/h = 4 and 16 (112 s and 618 s): cap it, then try picard
WIDTH_MAX_ITERATIONS = 500
CPU_TICK = os.sysconf("SC_CLK_TCK")

ROWS: list[dict[str, Any]] = []  #: every measured row, in order (sections.csv)
NOTES: list[str] = []  #: what the run met on the way (sections.json "notes")


def say(msg: str) -> None:
    print(msg, flush=True)


# --- measuring ---------------------------------------------------------------------------------


def _busy_cpu_s() -> float:
    """CPU time the whole machine spent busy since boot [s] (/proc/stat, all cores)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return (sum(v) - v[3] - v[4]) / CPU_TICK  # less idle and iowait


def _own_cpu_s() -> float:
    """CPU time of this process and its waited-for children (OpenFOAM, mpirun, ...) [s]."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


@contextlib.contextmanager
def measured(row: dict[str, Any]) -> Iterator[None]:
    """Time the block into ``row``: wall_s, own_cpu_s, other_cores, load1 before/after."""
    t, busy, own, load = time.perf_counter(), _busy_cpu_s(), _own_cpu_s(), os.getloadavg()[0]
    try:
        yield
    finally:
        wall = time.perf_counter() - t
        d_own = _own_cpu_s() - own
        other = max(0.0, _busy_cpu_s() - busy - d_own)
        row.update(
            wall_s=wall,
            own_cpu_s=d_own,
            other_cores=other / wall if wall > 0 else math.nan,
            load1_before=load,
            load1_after=os.getloadavg()[0],
        )


def record(row: dict[str, Any]) -> dict[str, Any]:
    ROWS.append(row)
    return row


def _git(*argv: str) -> str:
    import subprocess

    root = Path(__file__).resolve().parents[1]
    done = subprocess.run(["git", *argv], cwd=root, capture_output=True, text=True)
    return done.stdout if done.returncode == 0 else ""


def source_state() -> dict[str, Any]:
    """The commit, the files changed in the checkout and a hash of those changes."""
    import hashlib

    return {
        "commit": _git("rev-parse", "HEAD").strip(),
        "changed_files": _git("status", "--porcelain").splitlines(),
        "diff_sha1": hashlib.sha1(_git("diff", "HEAD").encode()).hexdigest(),
    }


def freeze_foamcase(out: Path) -> dict[str, Any]:
    """Copy the case template and the C++ to ``out`` and point FRICOLL_FOAMCASE at the copy:
    every run of the benchmark uses the sources as they were at its start."""
    src = foamcase_dir()
    dst = out / "foamcase-snapshot"
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst, symlinks=True)
    os.environ["FRICOLL_FOAMCASE"] = str(dst.resolve())
    solver = fricoll.load_scene(RECT).solver
    return {
        "foamcase": str(dst),
        "coded_source_sha1": coded_source().sha1,
        "section_solver": {k: getattr(solver, k, None) for k in ("linearization", "secant_blend")},
    }


# --- scenes ------------------------------------------------------------------------------------


def variant(scene: Scene, values: dict[str, Any]) -> Scene:
    """``scene.with_values(values)``; for a surveyed scene where it fails (before 9694a22
    ``to_dict`` held the section as tuples, which the loader rejects), the same through a
    mapping with lists."""
    try:
        return scene.with_values(values)
    except SceneError:
        if scene.channel.shape != "surveyed":
            raise
    data = scene.to_dict()
    for dotted, _ in scene.defaults_used:
        table, _, key = dotted.partition(".")
        data.get(table, {}).pop(key, None)
    data["channel"]["section"] = [list(p) for p in data["channel"]["section"]]
    for dotted, value in values.items():
        table, _, key = dotted.partition(".")
        data.setdefault(table, {})[key] = value
    return parse_scene(data, source=scene.source)


def law_of(scene: Scene) -> SceneLaw:
    return SceneLaw(LocalLaw.from_scene(scene))


def gully_mesh(scene: Scene, size: float, bed_size: float) -> tuple[SectionMesh, bool]:
    """The P1 triangles of the gully's polygon (as fricoll.foam.section.reference_mesh)."""
    poly, edges, half = _gmsh_polygon(scene, wetted_section(scene.channel))
    planar = mesh_polygon(poly, edges, size, bed_size, quads=False, refined=REFINED_PATCHES)
    names = {"bed": "bed", "walls": "wall", "surface": "surface", "symmetry": "symmetry"}
    e = np.array(list(planar.boundary.keys()), dtype=np.int64)
    tags = tuple(names[planar.boundary[k]] for k in planar.boundary)
    return SectionMesh(planar.nodes, np.array(planar.elements, dtype=np.int64), e, tags), half


def interpolated(prev: SectionSolution, mesh: SectionMesh) -> np.ndarray:
    """``prev`` interpolated to the nodes of ``mesh`` (a start for Newton), 0 outside."""
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    p = prev.mesh.points
    f = LinearTriInterpolator(Triangulation(p[:, 0], p[:, 1], prev.mesh.triangles), prev.u)
    return np.asarray(f(mesh.points[:, 0], mesh.points[:, 1]).filled(0.0), dtype=float)


# --- step 1: converged reference values --------------------------------------------------------


def estimate(n: list[int], q: list[float], nested: bool) -> dict[str, Any]:
    """Converged value of ``q`` on meshes of n cells per direction (doubling): Richardson from
    the last three when they converge monotonically (nested meshes, order in [0.5, 4]), with
    1.25 times its correction as the uncertainty; else the last value, last difference."""
    out: dict[str, Any] = {
        "last_two": {"value": q[-1], "uncertainty": abs(q[-1] - q[-2])},
    }
    method = "last_two"
    if len(q) >= 3:
        d1, d2 = q[-2] - q[-3], q[-1] - q[-2]
        r = n[-1] / n[-2]
        monotone = d1 * d2 > 0 and abs(d2) < abs(d1)
        out["monotone_last_three"] = monotone
        if monotone:
            p = math.log(d1 / d2) / math.log(r)
            q_inf = q[-1] + d2 / (r**p - 1.0)
            out["richardson"] = {
                "value": q_inf,
                "order": p,
                "uncertainty": 1.25 * abs(q_inf - q[-1]),
            }
            if nested and 0.5 <= p <= 4.0:
                method = "richardson"
    best = out[method]
    out.update(method=method, value=best["value"], uncertainty=best["uncertainty"])
    out["rel_uncertainty"] = best["uncertainty"] / abs(best["value"])
    diffs = np.diff(q)
    out["monotone_sequence"] = bool(np.all(diffs > 0) or np.all(diffs < 0))
    return out


def step1_rectangle(ns: list[int]) -> dict[str, Any]:
    sc = fricoll.load_scene(RECT)
    W, h = float(sc.channel.width or 0.0), sc.channel.depth
    m = sc.mesh
    law, load = law_of(sc), scene_loading(sc)
    rows = []
    for n in ns:
        row: dict[str, Any] = {
            "step": 1,
            "scene": RECT,
            "solver": "p1",
            "label": f"{n}x{n}",
            "cells_across": n,
            "cells_depth": n,
            "grading_across": m.grading_across,
            "grading_depth": m.grading_depth,
        }
        with measured(row):
            mesh = rectangle_mesh(W, h, n, n, m.grading_depth, m.grading_across, half=True)
            s = solve_section(mesh, law, load, sidewall=sc.channel.sidewall or "rough")
        row.update(
            triangles=int(mesh.triangles.shape[0]),
            nodes=int(mesh.points.shape[0]),
            newton_iterations=s.iterations,
            discharge_m3_s=2.0 * s.discharge,
        )
        say(f"  P1 {RECT} {n}x{n}: Q = {row['discharge_m3_s']:.9g} m^3/s, {s.iterations} Newton, "
            f"{row['wall_s']:.1f} s (other cores {row['other_cores']:.2f})")  # fmt: skip
        rows.append(record(row))
    est = estimate(ns, [r["discharge_m3_s"] for r in rows], nested=True)
    for r in rows:
        r["rel_to_converged"] = r["discharge_m3_s"] / est["value"] - 1.0
    return {"scene": RECT, "meshes": "n x n half-section rectangles", "estimate": est}


def step1_gully(ns: list[int], bed_ratio: float) -> dict[str, Any]:
    sc = fricoll.load_scene(GULLY)
    h = sc.channel.depth
    law, load = law_of(sc), scene_loading(sc)
    rows, prev = [], None
    for n in ns:
        row: dict[str, Any] = {
            "step": 1,
            "scene": GULLY,
            "solver": "p1",
            "label": f"h/{n}",
            "element_size_m": h / n,
            "bed_cell_ratio": bed_ratio,
        }
        with measured(row):
            t = time.perf_counter()
            mesh, half = gully_mesh(sc, h / n, bed_ratio * h / n)
            row["gmsh_s"] = time.perf_counter() - t
            start = interpolated(prev, mesh) if prev is not None else None
            s = solve_section(mesh, law, load, sidewall="rough", initial=start)
        prev = s
        row.update(
            triangles=int(mesh.triangles.shape[0]),
            nodes=int(mesh.points.shape[0]),
            newton_iterations=s.iterations,
            newton_start="previous mesh" if start is not None else "rest",
            discharge_m3_s=(2.0 if half else 1.0) * s.discharge,
        )
        say(f"  P1 {GULLY} size h/{n}: Q = {row['discharge_m3_s']:.9g} m^3/s, {s.iterations} "
            f"Newton, {row['wall_s']:.1f} s (gmsh {row['gmsh_s']:.1f} s; other cores "
            f"{row['other_cores']:.2f})")  # fmt: skip
        rows.append(record(row))
    est = estimate(ns, [r["discharge_m3_s"] for r in rows], nested=False)
    for r in rows:
        r["rel_to_converged"] = r["discharge_m3_s"] / est["value"] - 1.0
    return {
        "scene": GULLY,
        "meshes": f"gmsh triangles, element size h/N, bed and surface {bed_ratio} h/N; Newton "
        "started from the previous mesh's solution",
        "estimate": est,
    }


# --- step 2: OpenFOAM ----------------------------------------------------------------------


def _kept_case(exc: BaseException) -> Path | None:
    for note in getattr(exc, "__notes__", []):
        if note.startswith("case kept at: "):
            return Path(note.removeprefix("case kept at: "))
    case = getattr(exc, "case", None)
    return Path(case) if case is not None else None


def _salvage(sc: Scene, case: Path) -> dict[str, Any]:
    """OpenFOAM's discharge from a kept case whose run failed after the solver finished."""
    from fricoll.foam.fields import latest_time, read_vector_field
    from fricoll.foam.section import plan_section, section_cells

    _z, _y, area = section_cells(case)
    last = latest_time(case)
    u = read_vector_field(last / "U")[:, 0]
    return {
        "discharge_foam_m3_s": plan_section(sc).factor * float(np.sum(u * area)),
        "cells": int(u.size),
        "iterations": int(float(last.name)),
    }


def foam_run(
    base: Scene, values: dict[str, Any], runs: Path, label: str, step: int, parallel: int = 1
) -> dict[str, Any]:
    sc = variant(base, values)
    m = sc.mesh
    row: dict[str, Any] = {
        "step": step,
        "scene": base.name,
        "solver": "openfoam",
        "label": label,
        "parallel": parallel,
        "width_m": sc.channel.width,
    }
    if sc.channel.shape == "surveyed":
        row.update(cells_depth=m.cells_depth, bed_cell_ratio=m.bed_cell_ratio)
    else:
        row.update(
            cells_across=m.cells_across,
            cells_depth=m.cells_depth,
            grading_across=m.grading_across,
            grading_depth=m.grading_depth,
        )
    out = runs / label.replace(" ", "_").replace("/", "")
    s: dict[str, Any] = {}
    with measured(row):
        try:
            s = api.run(sc, out=out, plot=False, parallel=parallel, timeout_s=RUN_TIMEOUT_S).summary
        except Exception as exc:
            row["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}"
            case = _kept_case(exc)
            if case is not None and (case / "constant" / "polyMesh").is_dir():
                with contextlib.suppress(Exception):
                    row.update(_salvage(sc, case))
            NOTES.append(f"step {step} {base.name} {label}: {row['error']}")
    t = s.get("timings_s", {})
    row.update(
        cells=s.get("cells", row.get("cells")),
        iterations=s.get("iterations", row.get("iterations")),
        simpleFoam_s=t.get("simpleFoam_s"),
        reference_s=t.get("reference_s"),
        reference_wait_s=t.get("reference_wait_s"),
        wall_time_s=s.get("wall_time_s"),
        discharge_foam_m3_s=s.get("discharge_foam_m3_s", row.get("discharge_foam_m3_s")),
        discharge_reference_m3_s=s.get("discharge_reference_m3_s"),
        discharge_rel_error=s.get("discharge_rel_error"),
        discharge_per_width_over_1d=s.get("discharge_per_width_over_1d"),
        reference_cells=s.get("reference_cells"),
        reference_newton_iterations=s.get("reference_newton_iterations"),
        max_non_orthogonality_deg=s.get("mesh_max_non_orthogonality_deg"),
        max_skewness=s.get("mesh_max_skewness"),
        linearization=sc.solver.linearization,
        secant_blend=getattr(sc.solver, "secant_blend", None),
    )
    if row["simpleFoam_s"] is None:  # a failed run: its whole wall time stands in
        row["simpleFoam_s"] = row["wall_s"]
    err = row.get("discharge_rel_error")
    say(f"  OpenFOAM {base.name} {label} (np {parallel}): {row['cells']} cells, "
        f"{row['iterations']} it, simpleFoam {_f(row['simpleFoam_s'])} s, run "
        f"{_f(row['wall_time_s'])} s, reference {_f(row['reference_s'])} s, Q "
        f"{_g(row['discharge_foam_m3_s'])}, vs ref {_pct(err)} (other cores "
        f"{row['other_cores']:.2f}){'  FAILED' if 'error' in row else ''}")  # fmt: skip
    return record(row)


def _f(v: Any) -> str:
    return "-" if v is None else f"{v:.1f}"


def _g(v: Any) -> str:
    return "-" if v is None else f"{v:.6g}"


def _pct(v: Any) -> str:
    return "-" if v is None else f"{100 * v:+.3f} %"


def against(rows: list[dict[str, Any]], est: dict[str, Any]) -> None:
    """The error of each run's discharge (and of its reference) against the converged value."""
    q, u = est["value"], est["rel_uncertainty"]
    for r in rows:
        if r.get("discharge_foam_m3_s") is not None:
            r["error_vs_converged"] = r["discharge_foam_m3_s"] / q - 1.0
            r["error_vs_converged_uncertainty"] = u
        if r.get("discharge_reference_m3_s") is not None:
            r["reference_error_vs_converged"] = r["discharge_reference_m3_s"] / q - 1.0


def rect_values(cd: int, factor: float = ACROSS, **grading: float) -> dict[str, Any]:
    v: dict[str, Any] = {"mesh.cells_depth": cd, "mesh.cells_across": max(2, round(cd * factor))}
    v.update({f"mesh.{k}": g for k, g in grading.items()})
    return v


def rect_label(v: dict[str, Any]) -> str:
    d = SECTION_MESH_DEFAULTS
    ga = v.get("mesh.grading_across", d["grading_across"])
    gd = v.get("mesh.grading_depth", d["grading_depth"])
    return f"{v['mesh.cells_across']}x{v['mesh.cells_depth']} ga{ga:g} gd{gd:g}"


def step2(
    runs: Path, quick: bool, rect_est: dict[str, Any], gully_est: dict[str, Any]
) -> dict[str, list[dict[str, Any]]]:
    rect = fricoll.load_scene(RECT)
    W, h = float(rect.channel.width or 0.0), rect.channel.depth
    factor = ACROSS * (W / 2) / h
    depths = (20, 40) if quick else (20, 40, 60, 80, 120)
    plan = [rect_values(cd, factor) for cd in depths]
    if not quick:
        for cd in (60, 80):
            plan += [
                rect_values(cd, factor, grading_depth=1.0),
                rect_values(cd, factor, grading_across=1.0),
                rect_values(cd, 1.5 * factor),
                rect_values(cd, 0.75 * factor),
            ]
    rect_rows = [foam_run(rect, v, runs / "refinement", rect_label(v), 2) for v in plan]
    against(rect_rows, rect_est)
    gully = fricoll.load_scene(GULLY)
    g_plan = [(cd, 0.5) for cd in ((15, 20) if quick else (15, 20, 30, 45, 60))]
    if not quick:
        g_plan += [(cd, 1.0) for cd in (15, 20, 30, 45, 60)]
        g_plan += [(cd, 0.25) for cd in (30, 45, 60)]
    gully_rows = [
        foam_run(
            gully,
            {"mesh.cells_depth": cd, "mesh.bed_cell_ratio": br},
            runs / "refinement",
            f"gully cd{cd} br{br:g}",
            2,
        )
        for cd, br in g_plan
    ]
    against(gully_rows, gully_est)
    return {RECT: rect_rows, GULLY: gully_rows}


# --- step 3: recommendation --------------------------------------------------------------------


def _passes(r: dict[str, Any]) -> bool:
    return (
        "error" not in r
        and r.get("error_vs_converged") is not None
        and abs(r["error_vs_converged"]) + r["error_vs_converged_uncertainty"] <= BOUND
    )


def _finer(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """``b`` is at least as fine as ``a`` in every direction, with the same depth (surface and
    bed) grading: cells_depth, cells_across (rectangles) not fewer; any across grading."""
    same = ("grading_depth", "bed_cell_ratio")
    return (
        b is not a
        and all(a.get(k) == b.get(k) for k in same)
        and b["cells_depth"] >= a["cells_depth"]
        and (a.get("cells_across") is None or b["cells_across"] >= a["cells_across"])
    )


def _pick(r: dict[str, Any], keys: tuple[str, ...], rows: list[dict[str, Any]]) -> dict[str, Any]:
    finer = [x for x in rows if _finer(r, x)]
    out = {k: r[k] for k in keys}
    out.update(
        label=r["label"],
        cells=r["cells"],
        iterations=r["iterations"],
        simpleFoam_s=r["simpleFoam_s"],
        error_vs_converged=r["error_vs_converged"],
        converged_uncertainty=r["error_vs_converged_uncertainty"],
        discharge_rel_error=r["discharge_rel_error"],
        within_issue_bound=r["discharge_rel_error"] is not None
        and abs(r["discharge_rel_error"]) <= ISSUE_BOUND,
        finer_meshes={x["label"]: x.get("error_vs_converged") for x in finer},
    )
    return out


def recommend(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> dict[str, Any]:
    """The cheapest passing mesh (least simpleFoam time), and the cheapest passing mesh every
    finer mesh of whose series passes too (not a lucky cancellation of errors)."""
    ok = sorted((r for r in rows if _passes(r)), key=lambda r: r["simpleFoam_s"])
    if not ok:
        return {"found": False, "reason": f"no mesh of the series within {100 * BOUND:g} %"}
    robust = [r for r in ok if all(_passes(x) for x in rows if _finer(r, x))]
    cheapest = _pick(ok[0], keys, rows)
    out: dict[str, Any] = {
        "found": True,
        "cheapest": cheapest,
        "robust": _pick(robust[0], keys, rows) if robust else None,
        "passing": [r["label"] for r in ok],
        "fewest_cells_passing": min(ok, key=lambda r: r["cells"])["label"],
        "rule": (
            f"pass: |error against the converged value| + its uncertainty <= {100 * BOUND:g} %; "
            "cheapest: least simpleFoam time; robust: also every run of the series at least "
            "as fine in each direction with the same depth grading (bed_cell_ratio) passes"
        ),
    }
    return out


# --- step 4: the sidewall curve ---------------------------------------------------------------


def wall_mesh(half_width: float, h: float, level: int) -> tuple[int, int, float]:
    """(cells across the half, cells deep, wall/centre cell width) of a half section whose wall
    cell is min(h, W/2)/80 and whose cells grow by 8 % a cell towards the centreline, 60 cells
    deep graded 0.2; ``level`` 2: every cell halved (twice the cells in each direction, the
    same gradings)."""
    dw, lam = min(h, half_width) / 80.0, 1.08
    n = max(4, math.ceil(math.log(1.0 + half_width * (lam - 1.0) / dw) / math.log(lam)))
    grading = 1.0 / lam ** (n - 1)
    return n * level, 60 * level, grading


def step4(runs: Path, quick: bool) -> dict[str, Any]:
    base = fricoll.load_scene(WIDE)
    h = base.channel.depth
    ref = reference(base)
    q1 = ref.discharge
    ratios = (1.0, 5.0, 50.0) if quick else (0.5, 1.0, 2.0, 4.0, 5.0, 10.0, 16.0, 20.0, 50.0)
    table = []
    for r in ratios:
        W = r * h
        sc = variant(base, {"channel.width": W, "channel.sidewall": "rough"})
        law, load = law_of(sc), scene_loading(sc)
        entry: dict[str, Any] = {"W_over_h": r, "width_m": W}
        for level in (1, 2):
            nz, ny, wg = wall_mesh(W / 2, h, level)
            row: dict[str, Any] = {
                "step": 4,
                "scene": WIDE,
                "solver": "p1",
                "label": f"W/h {r:g} L{level}",
                "width_m": W,
                "cells_across": nz,
                "cells_depth": ny,
                "grading_across": wg,
                "grading_depth": 0.2,
            }
            with measured(row):
                mesh = rectangle_mesh(W, h, nz, ny, 0.2, wg, half=True)
                s = solve_section(mesh, law, load, sidewall="rough")
            ratio = s.discharge / (W / 2) / q1
            p = mesh.points
            axis = (p[:, 0] == 0.0) & (p[:, 1] <= 0.9 * h)
            u31 = ref.velocity(p[axis, 1])
            dev = float(np.max(np.abs(s.u[axis] - u31) / np.max(u31)))
            row.update(
                triangles=int(mesh.triangles.shape[0]),
                newton_iterations=s.iterations,
                discharge_m3_s=2.0 * s.discharge,
                ratio_to_1d=ratio,
                wall_load_share=s.wall_load_share,
                centreline_max_rel_dev=dev,
            )
            record(row)
            entry[f"level{level}"] = {
                k: row[k]
                for k in (
                    "cells_across",
                    "cells_depth",
                    "grading_across",
                    "ratio_to_1d",
                    "centreline_max_rel_dev",
                    "wall_load_share",
                    "newton_iterations",
                    "wall_s",
                )
            }
        a, b = entry["level1"]["ratio_to_1d"], entry["level2"]["ratio_to_1d"]
        entry.update(
            ratio_to_1d=b,
            refinement_rel_change=b / a - 1.0,
            centreline_max_rel_dev=entry["level2"]["centreline_max_rel_dev"],
            wall_load_share=entry["level2"]["wall_load_share"],
            one_minus_ratio_times_W_over_h=(1.0 - b) * r,
        )
        say(f"  P1 W/h = {r:g}: (Q/W)/q_1D = {b:.5f} (refinement {100 * (b / a - 1):+.3f} %), "
            f"centreline max dev {100 * entry['centreline_max_rel_dev']:.3f} %, wall share "
            f"{entry['wall_load_share']:.3f}")  # fmt: skip
        table.append(entry)
    # OpenFOAM points: cells_across grows with W so the centre cell width stays the default's
    foam = []
    d = SECTION_MESH_DEFAULTS
    per_h = d["cells_across"] / 1.0  # default: 40 cells across the half width h (W/h = 2)
    for r in (1.0,) if quick else (1.0, 4.0, 16.0):
        W = r * h
        v = {
            "channel.width": W,
            "channel.sidewall": "rough",
            "mesh.cells_across": max(2, round(per_h * r / 2)),
        }
        label = f"W/h {r:g} ca{v['mesh.cells_across']}"
        v["solver.max_iterations"] = WIDTH_MAX_ITERATIONS
        tries = [foam_run(base, v, runs / "width", label, 4)]
        if "error" in tries[0]:  # the section default did not converge: the secant iteration
            v["solver.linearization"] = "picard"
            tries.append(foam_run(base, v, runs / "width", label + " picard", 4))
        p1 = next(e for e in table if e["W_over_h"] == r)
        for row in tries:
            q = row.get("discharge_foam_m3_s")
            row["ratio_to_1d"] = q / W / q1 if q else None
            if q:
                row["ratio_rel_to_p1"] = row["ratio_to_1d"] / p1["ratio_to_1d"] - 1.0
        foam += tries
    return {
        "scene": WIDE,
        "sidewall": "rough",
        "q_1d_m2_s": q1,
        "q_1d_is": "fricoll.core.reference.reference(scene).discharge (eq 31, no fluid viscosity)",
        "law": "SceneLaw(LocalLaw.from_scene(scene)): fluid viscosity included, as in OpenFOAM",
        "centreline_dev_is": "max |u(0, y) - u_31(y)| / max u_31 over the nodes y <= 0.9 h",
        "p1": table,
        "openfoam": [
            {
                k: row.get(k)
                for k in (
                    "label",
                    "linearization",
                    "secant_blend",
                    "error",
                    "width_m",
                    "cells_across",
                    "cells_depth",
                    "cells",
                    "iterations",
                    "simpleFoam_s",
                    "ratio_to_1d",
                    "ratio_rel_to_p1",
                    "discharge_rel_error",
                    "other_cores",
                )
            }
            | {"W_over_h": row["width_m"] / h}
            for row in foam
        ],
    }


# --- step 5: parallel -----------------------------------------------------------------------


def step5(runs: Path, quick: bool) -> dict[str, Any]:
    rect = fricoll.load_scene(RECT)
    out: dict[str, Any] = {}
    cases = [("default", {}, 1 if quick else 2)]
    if not quick:
        cases.insert(0, ("large", {"mesh.cells_across": 160, "mesh.cells_depth": 240}, 1))
    for name, values, rounds in cases:
        pairs = []
        for k in range(rounds):
            pair = {}
            for np_ in (1, 2):
                label = f"{name} np{np_} r{k + 1}"
                pair[np_] = foam_run(rect, values, runs / "parallel", label, 5, parallel=np_)
            pairs.append(pair)
        res = []
        for pair in pairs:
            a, b = pair[1], pair[2]
            if "error" in a or "error" in b:
                res.append({"error": a.get("error") or b.get("error")})
                continue
            res.append(
                {
                    "cells": a["cells"],
                    "serial_simpleFoam_s": a["simpleFoam_s"],
                    "parallel_simpleFoam_s": b["simpleFoam_s"],
                    "speedup_simpleFoam": a["simpleFoam_s"] / b["simpleFoam_s"],
                    "serial_wall_time_s": a["wall_time_s"],
                    "parallel_wall_time_s": b["wall_time_s"],
                    "speedup_wall_time": a["wall_time_s"] / b["wall_time_s"],
                    "serial_iterations": a["iterations"],
                    "parallel_iterations": b["iterations"],
                    "serial_reference_s": a["reference_s"],
                    "parallel_reference_s": b["reference_s"],
                    "discharge_rel_difference": b["discharge_foam_m3_s"] / a["discharge_foam_m3_s"]
                    - 1.0,
                    "other_cores_serial": a["other_cores"],
                    "other_cores_parallel": b["other_cores"],
                }
            )
            if name == "large" and a["simpleFoam_s"] < 60.0:
                NOTES.append(
                    f"step 5: the large mesh took {a['simpleFoam_s']:.0f} s serial (< 60 s)"
                )
        out[name] = {"values": values, "rounds": res}
    return out


# --- figures ---------------------------------------------------------------------------------


def _plain(ax: Any, axes: str = "xy") -> None:
    """Log axes labelled 0.5, 1, 2 rather than 5 x 10^-1."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    fmt = FuncFormatter(lambda v, _pos: f"{v:g}")
    for name in axes:
        axis = ax.xaxis if name == "x" else ax.yaxis
        lo, hi = ax.get_xlim() if name == "x" else ax.get_ylim()
        axis.set_major_formatter(fmt)
        axis.set_minor_formatter(fmt if hi / lo < 20 else NullFormatter())
        axis.set_tick_params(which="minor", labelsize=7)


def figure_refinement(series: dict[str, list[dict[str, Any]]], path: Path) -> None:
    from fricoll.post.mpl import new_figure, save

    fig = new_figure(11.0, 4.8)
    axes = fig.subplots(1, 2)
    for ax, (scene, rows) in zip(axes, series.items(), strict=True):
        groups: dict[str, list[dict[str, Any]]] = {}
        for r in rows:
            if r.get("error_vs_converged") is None or not r.get("simpleFoam_s"):
                continue
            groups.setdefault(_group(scene, r), []).append(r)
        for i, (name, rs) in enumerate(groups.items()):
            rs.sort(key=lambda r: r["cells"])
            x = [r["simpleFoam_s"] for r in rs]
            y = [max(abs(100 * r["error_vs_converged"]), 1e-4) for r in rs]
            line = "-" if i == 0 else ":"
            ax.plot(x, y, line, marker="os^vDP"[i % 6], label=name)
            for r, xi, yi in zip(rs, x, y, strict=True):
                sign = "+" if r["error_vs_converged"] > 0 else "-"
                text = _short(scene, r) + f" ({sign})" + (" fail" if "error" in r else "")
                ax.annotate(text, (xi, yi), textcoords="offset points", xytext=(4, 3), fontsize=7)
        ax.axhline(100 * BOUND, color="0.4", lw=0.8, ls="--", label=f"{100 * BOUND:g} % bound")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("simpleFoam wall time [s] (2 cores, shared)")
        ax.set_ylabel("|Q_OpenFOAM / Q_converged - 1| [%]")
        ax.set_title(f"{scene}: error against the converged P1 discharge")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7)
        _plain(ax)
    save(fig, path)


def _group(scene: str, r: dict[str, Any]) -> str:
    if scene == GULLY:
        return f"bed_cell_ratio {r['bed_cell_ratio']:g}"
    d = SECTION_MESH_DEFAULTS
    tags = []
    if r["grading_depth"] != d["grading_depth"]:
        tags.append(f"grading_depth {r['grading_depth']:g}")
    if r["grading_across"] != d["grading_across"]:
        tags.append(f"grading_across {r['grading_across']:g}")
    ratio = r["cells_across"] / r["cells_depth"]
    if not tags and abs(ratio - ACROSS) > 0.05:
        tags.append(f"cells_across/cells_depth {ratio:.2f}")
    return ", ".join(tags) or "default gradings, across/depth 2/3"


def _short(scene: str, r: dict[str, Any]) -> str:
    if scene == GULLY:
        return f"cd{r['cells_depth']}"
    return f"{r['cells_across']}x{r['cells_depth']}"


def figure_width(width: dict[str, Any], path: Path) -> None:
    from fricoll.post.mpl import new_figure, save

    fig = new_figure(7.5, 4.8)
    ax = fig.subplots()
    p1 = width["p1"]
    x = [e["W_over_h"] for e in p1]
    ax.plot(x, [e["ratio_to_1d"] for e in p1], "-o", label="in-process P1 (refined mesh)")
    foam = [e for e in width["openfoam"] if e.get("ratio_to_1d") and not e.get("error")]
    if foam:
        ax.plot(
            [e["W_over_h"] for e in foam],
            [e["ratio_to_1d"] for e in foam],
            "s",
            ms=9,
            mfc="none",
            mew=1.6,
            label="OpenFOAM (centre cells as the default mesh)",
        )
        for e in foam:
            ax.annotate(
                f"{e['linearization']}, {e['cells']} cells",
                (e["W_over_h"], e["ratio_to_1d"]),
                textcoords="offset points",
                xytext=(8, -10),
                fontsize=7,
            )
    ax.axhline(1.0, color="0.4", lw=0.8, ls="--", label="infinitely wide: eq (31)")
    ax.set_xscale("log")
    ax.set_xlabel("W/h [-] (width / depth)")
    ax.set_ylabel("(Q/W) / q_1D [-]")
    ax.set_title(f"{width['scene']}, rough sidewalls: discharge per unit width / eq (31)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8, loc="lower right")
    _plain(ax, "x")
    save(fig, path)


# --- output ----------------------------------------------------------------------------------


def write_csv(path: Path) -> None:
    keys: list[str] = []
    for r in ROWS:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in ROWS:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in keys})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("fricoll-out/bench-sections"))
    ap.add_argument("--img", type=Path, help="the figures' folder (default docs/img; --quick: OUT)")
    ap.add_argument("--quick", action="store_true", help="2-3 points per step, under 2 minutes")
    args = ap.parse_args()
    t0 = time.perf_counter()
    out: Path = args.out
    img: Path = args.img or (out if args.quick else Path("docs/img"))
    runs = out / "runs"
    if runs.exists():
        shutil.rmtree(runs)
    out.mkdir(parents=True, exist_ok=True)
    img.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "quick": args.quick,
        "machine": machine_info(),
        "current_defaults": dict(SECTION_MESH_DEFAULTS),
        "source": source_state() | freeze_foamcase(out),
    }
    say("step 1: converged in-process discharges")
    rect_ns = [20, 40, 80] if args.quick else [20, 40, 80, 160, 320]
    gully_ns = [30, 60] if args.quick else [30, 60, 120, 240]
    s1 = {"rectangle": step1_rectangle(rect_ns), "gully": step1_gully(gully_ns, 0.5)}
    result["step1_converged"] = s1
    for v in s1.values():
        e = v["estimate"]
        say(f"  converged {v['scene']}: {e['value']:.9g} m^3/s +- {100 * e['rel_uncertainty']:.4f}"
            f" % ({e['method']})")  # fmt: skip
    say("step 2: OpenFOAM refinement series")
    s2 = step2(runs, args.quick, s1["rectangle"]["estimate"], s1["gully"]["estimate"])
    result["step2_refinement"] = s2
    figure_refinement(s2, img / "section-refinement.png")
    result["recommendation"] = {
        "bound_vs_converged": BOUND,
        "rectangle": recommend(
            s2[RECT], ("cells_across", "cells_depth", "grading_across", "grading_depth")
        ),
        "gmsh": recommend(s2[GULLY], ("cells_depth", "bed_cell_ratio")),
        "current_defaults": dict(SECTION_MESH_DEFAULTS),
    }
    say(f"step 3: recommendation {json.dumps(json_safe(result['recommendation']))}")
    say("step 4: the sidewall curve")
    result["step4_width"] = step4(runs, args.quick)
    figure_width(result["step4_width"], img / "section-width.png")
    say("step 5: parallel")
    result["step5_parallel"] = step5(runs, args.quick)
    if source_state()["diff_sha1"] != result["source"]["diff_sha1"]:
        NOTES.append(
            "the checkout changed during the benchmark: the runs used the Python imported and "
            "the foamcase copied at its start"
        )
    result["notes"] = NOTES
    result["total_s"] = time.perf_counter() - t0
    result["figures"] = [str(img / "section-refinement.png"), str(img / "section-width.png")]
    write_csv(out / "sections.csv")
    (out / "sections.json").write_text(json.dumps(json_safe(result), indent=2) + "\n")
    say(f"done in {result['total_s']:.0f} s: {out / 'sections.json'}, {out / 'sections.csv'}, "
        f"{img / 'section-refinement.png'}, {img / 'section-width.png'}")  # fmt: skip


if __name__ == "__main__":
    main()

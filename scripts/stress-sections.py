#!/usr/bin/env python3
"""Stress test of the cross-sections: try to break the 2-D OpenFOAM runs.

Usage: .venv/bin/python scripts/stress-sections.py [--out DIR] [--quick | --long] [--only ID,...]

One-factor-at-a-time variations around six base scenes, plus combinations chosen because they
look dangerous (docs/stability.md, "Cross-sections"). Every run is ``fricoll.api.run(scene,
plot=False)`` from rest; a failed run is a row (status ``failed`` with the first line of the
SolverError, the case kept under ``DIR/runs/<id>/failed/``), never a crash.

Bases (coarse meshes where the point is robustness: 30 cells deep, 20 across the half width;
the gully 20 deep):

* ``fc``: flume-rough-walls, glass beads in water, frictional-collisional, W/h = 2, rough walls;
* ``mui``: flume-smooth-walls, mu(I), W/h = 5, smooth walls (mu_w = 0.2);
* ``sed``: sedfoam-avalanche-mu-i (mu(I), scaled units) in a rough-walled W/h = 2 channel;
* ``gully``: surveyed-gully, the debris-flow material in the surveyed section;
* ``newt``: newtonian verification closure (2 Pa s) in the W/h = 2 flume;
* ``bing``: bingham verification closure (2 Pa s), yield stress 0.5 tau_c (tau_c: the open
  rectangle's arrest, fricoll.core.open_channel.bingham_critical_yield_stress).

Axes: walls (rough, smooth mu_w 0.1 / 0.3, frictionless), shapes (W/h = 0.5, 2, 10, trapezoid
60 deg on blockMesh and 30 deg on gmsh, the gully), numerics (secant_blend 0.05, 0.1, 0.3 (the
section default since commit 9694a22; 0.1 before), 1; picard; regularization 1e-3, 1e-4, 1e-6;
viscosity_cap 10, 100, 1e4), mesh (coarse, default, fine), slopes 0.25 and 1 deg above theta1
(mu(I): theta_s) and 0.25 deg below theta2; then a setting that fixes each failure, where one
does. ``--long`` adds three fine-mesh runs near theta1 (3 to 5 minutes each).

Writes ``DIR/stress.csv`` (one row per run, written as the sweep goes), ``DIR/stress.md`` (the
markdown table, also printed) and ``DIR/runs/<id>/``; the case of a successful run is deleted
unless ``--keep``. For a failed run the ``diagnosis`` column reads the kept log.simpleFoam: the
discharge the coded source printed each iteration, NaN or not, the contraction per iteration
over the last quarter of the iterations, the fraction of sign changes of the discharge change
(oscillation) and the iterations still needed at that rate.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import re
import shutil
import sys
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import fricoll
from fricoll import api
from fricoll.base.errors import SceneError, SolverError
from fricoll.base.jsonout import machine_info
from fricoll.core import open_channel as oc
from fricoll.core.numerics import discharge_tolerance
from fricoll.core.scene import Scene, k_of, steady_window

COLUMNS = (
    "id",
    "group",
    "base",
    "variation",
    "closure",
    "shape",
    "width_over_depth",
    "bank_angle_deg",
    "sidewall",
    "wall_friction",
    "slope_deg",
    "slope_label",
    "yield_stress_ratio",
    "cells_depth",
    "cells_across",
    "grading_across",
    "grading_depth",
    "bed_cell_ratio",
    "linearization",
    "secant_blend",
    "regularization",
    "viscosity_cap",
    "max_iterations",
    "status",
    "error",
    "iterations",
    "discharge_rel_error",
    "force_balance_rel_error",
    "velocity_max_rel_error_interior",
    "wall_time_s",
    "cells",
    "discharge_per_width_over_1d",
    "reference_per_width_over_1d",
    "mesh_max_non_orthogonality_deg",
    "load1",
    "diagnosis",
    "log",
)


# --- the sweep ---------------------------------------------------------------------------------


def block(cells_depth: int, cells_across: int | None = None, **extra: Any) -> dict[str, Any]:
    """blockMesh keys: ``cells_across`` defaults to 2/3 of ``cells_depth`` (as 40 / 60)."""
    across = cells_across if cells_across is not None else round(cells_depth * 2 / 3)
    return {"mesh.cells_depth": cells_depth, "mesh.cells_across": across, **extra}


def gmsh(cells_depth: int) -> dict[str, Any]:
    return {"mesh.cells_depth": cells_depth}


def tau_c(width: float, depth: float, scene: Scene) -> float:
    """The open rectangle's Bingham arrest yield stress [Pa] (Cheeger: G r)."""
    m, c = scene.material, scene.channel
    g_drive = m.mixture_density * c.gravity * math.sin(c.theta)
    return oc.bingham_critical_yield_stress(width, depth, g_drive)


@dataclass(frozen=True)
class Base:
    scene: str
    values: dict[str, Any]
    mesh: dict[str, Any]


DELETE = object()  #: a value that removes the key from the base scene


def scene_from(name: str, values: dict[str, Any]) -> Scene:
    """The shipped scene ``name`` (its TOML tables) with dotted keys set or deleted.

    Not ``Scene.with_values``, which cannot remove a key (the mu(I) flume with rough or
    frictionless walls must drop ``wall_friction``)."""
    data = tomllib.loads(fricoll.example_scenes()[name].read_text())
    for dotted, value in values.items():
        if dotted == "name":
            data["name"] = value
            continue
        table, _, key = dotted.partition(".")
        if value is DELETE:
            data.get(table, {}).pop(key, None)
        else:
            data.setdefault(table, {})[key] = value
    return fricoll.load_scene(data)


GW = "glass-beads-water"
BASES: dict[str, Base] = {
    "fc": Base("flume-rough-walls", {}, block(30)),
    "mui": Base("flume-smooth-walls", {}, block(30)),
    "sed": Base("sedfoam-avalanche-mu-i", {"channel.width": 1.0}, block(30)),
    "gully": Base("surveyed-gully", {}, gmsh(20)),
    "newt": Base(
        GW, {"channel.width": 0.2, "model.closure": "newtonian", "model.viscosity": 2.0}, block(30)
    ),
    "bing": Base(
        GW, {"channel.width": 0.2, "model.closure": "bingham", "model.viscosity": 2.0}, block(30)
    ),
}
BINGHAM_RATIO = 0.5  #: the bingham base's yield stress / tau_c: well below the arrest


@dataclass(frozen=True)
class Spec:
    """One run: ``values`` change the base (mesh keys replace the base's mesh when given)."""

    id: str
    group: str
    base: str
    variation: str
    values: dict[str, Any] = field(default_factory=dict)
    slope: tuple[str, float] | None = None  #: ("theta1" | "theta2", offset in deg)
    yield_ratio: float = BINGHAM_RATIO  #: bingham: yield stress / tau_c of the (bed) rectangle
    quick: bool = False
    long: bool = False  #: only with --long (a run of several minutes)


def _width(base: str, w_over_h: float) -> dict[str, Any]:
    depth = scene_from(BASES[base].scene, {}).channel.depth  # no base changes the depth
    return {"channel.width": w_over_h * depth}


def sweep() -> list[Spec]:
    s: list[Spec] = []

    def add(*args: Any, **kw: Any) -> None:
        s.append(Spec(*args, **kw))

    # bases
    for b, what in (
        ("fc", "flume-rough-walls, 30 x 20 cells"),
        ("mui", "flume-smooth-walls, 30 x 20 cells"),
        ("sed", "sedfoam mu(I), W/h = 2, rough, 30 x 20"),
        ("gully", "surveyed-gully, cells_depth 20"),
        ("newt", "newtonian 2 Pa s, W/h = 2, 30 x 20"),
        ("bing", "bingham 2 Pa s, tau_y = 0.5 tau_c, W/h = 2"),
    ):
        add(b, "base", b, what, quick=True)
    # walls
    smooth = "channel.sidewall", "channel.wall_friction"
    for b in ("fc", "mui", "newt", "bing", "sed"):
        walls: list[tuple[str, dict[str, Any]]] = [
            ("smooth 0.1", {smooth[0]: "smooth", smooth[1]: 0.1}),
            ("smooth 0.3", {smooth[0]: "smooth", smooth[1]: 0.3}),
            ("frictionless", {smooth[0]: "frictionless"}),
        ]
        if b == "mui":
            walls.insert(0, ("rough", {smooth[0]: "rough", smooth[1]: DELETE}))
            walls[-1][1][smooth[1]] = DELETE  # frictionless
        if b in ("newt", "bing", "sed"):
            walls = walls[1:]
        for label, v in walls:
            key = label.replace(" ", "")
            add(f"{b}-{key}", "walls", b, label, v, quick=(b, key) == ("fc", "smooth0.1"))
    # shapes
    for b in ("fc", "mui", "newt", "bing"):
        ratios = (0.5, 2.0, 10.0) if b == "mui" else (0.5, 10.0)
        for r in ratios:
            mesh = block(30, 40) if r == 10.0 else {}
            add(f"{b}-wh{r:g}", "shape", b, f"W/h = {r:g}", {**_width(b, r), **mesh})
        add(
            f"{b}-trap60",
            "shape",
            b,
            "trapezoid 60 deg (blockMesh)",
            {"channel.shape": "trapezoidal", "channel.bank_angle": 60.0},
        )
        if b != "bing":
            add(
                f"{b}-trap30",
                "shape",
                b,
                "trapezoid 30 deg (gmsh)",
                {"channel.shape": "trapezoidal", "channel.bank_angle": 30.0, **gmsh(30)},
                quick=b == "fc",
            )
    # numerics
    numerics: list[tuple[str, str, dict[str, Any]]] = [
        ("blend0.05", "secant_blend 0.05", {"solver.secant_blend": 0.05}),
        ("blend0.1", "secant_blend 0.1", {"solver.secant_blend": 0.1}),
        ("blend1", "secant_blend 1", {"solver.secant_blend": 1.0}),
        ("picard", "picard", {"solver.linearization": "picard"}),
        ("reg1e-3", "regularization 1e-3", {"solver.regularization": 1e-3}),
        ("reg1e-6", "regularization 1e-6", {"solver.regularization": 1e-6}),
        ("cap10", "viscosity_cap 10", {"solver.viscosity_cap": 10.0}),
        ("cap1e4", "viscosity_cap 1e4", {"solver.viscosity_cap": 1e4}),
    ]
    for b in ("fc", "mui", "gully"):
        for key, label, v in numerics:
            add(f"{b}-{key}", "numerics", b, label, v, quick=f"{b}-{key}" == "fc-picard")
    for key, label, v in numerics[4:]:
        add(f"bing-{key}", "numerics", "bing", label, v, quick=key == "reg1e-6")
    add(
        "fc-blend0", "numerics", "fc", "secant_blend 0 (pure tangent)", {"solver.secant_blend": 0.0}
    )
    add(
        "fc-blend0-default",
        "numerics",
        "fc",
        "secant_blend 0, default mesh 60 x 40 (docs/model.md: no), max_iterations 500",
        {"solver.secant_blend": 0.0, **block(60), "solver.max_iterations": 500},
    )
    # meshes
    for b in ("fc", "mui"):
        for key, mesh in (("coarse", block(20)), ("default", block(60)), ("fine", block(120))):
            cd, ca = mesh["mesh.cells_depth"], mesh["mesh.cells_across"]
            add(f"{b}-{key}", "mesh", b, f"{key}: {cd} x {ca}", mesh)
    for key, cd in (("coarse", 12), ("default", 30), ("fine", 60)):
        add(f"gully-{key}", "mesh", "gully", f"{key}: cells_depth {cd}", gmsh(cd))
    # slopes
    for b in ("fc", "mui", "gully", "sed"):
        t1 = "theta_s" if b in ("mui", "sed") else "theta1"
        for which, off, lab in (
            ("theta1", 0.25, f"{t1} + 0.25"),
            ("theta1", 1.0, f"{t1} + 1"),
            ("theta2", -0.25, "theta2 - 0.25"),
        ):
            tag = f"t1p{off:g}" if which == "theta1" else f"t2m{-off:g}"
            add(f"{b}-{tag}", "slope", b, lab, slope=(which, off), quick=f"{b}-{tag}" == "fc-t1p1")
    # dangerous combinations
    combos: list[tuple[str, str, str, dict[str, Any], tuple[str, float] | None, float]] = [
        ("fc-smooth0.3-reg1e-6", "fc", "smooth 0.3 + regularization 1e-6",
         {smooth[0]: "smooth", smooth[1]: 0.3, "solver.regularization": 1e-6}, None, 0.5),
        ("mui-smooth0.3-reg1e-6", "mui", "smooth 0.3 + regularization 1e-6",
         {smooth[1]: 0.3, "solver.regularization": 1e-6}, None, 0.5),
        ("mui-blend0.05-reg1e-6", "mui", "secant_blend 0.05 + regularization 1e-6",
         {"solver.secant_blend": 0.05, "solver.regularization": 1e-6}, None, 0.5),
        ("bing-reg1e-6-cap1e4", "bing", "regularization 1e-6 + viscosity_cap 1e4",
         {"solver.regularization": 1e-6, "solver.viscosity_cap": 1e4}, None, 0.5),
        ("bing0.8-reg1e-6", "bing", "tau_y = 0.8 tau_c + regularization 1e-6",
         {"solver.regularization": 1e-6}, None, 0.8),
        ("bing0.8-reg1e-6-cap1e4", "bing", "tau_y = 0.8 tau_c + reg 1e-6 + cap 1e4",
         {"solver.regularization": 1e-6, "solver.viscosity_cap": 1e4}, None, 0.8),
        ("fc-wh10-coarse", "fc", "W/h = 10, 10 x 5 cells",
         {**_width("fc", 10.0), **block(10, 5)}, None, 0.5),
        ("fc-wh10-uniform", "fc", "W/h = 10, 20 x 10 cells, no grading",
         {**_width("fc", 10.0),
          **block(20, 10, **{"mesh.grading_across": 1.0, "mesh.grading_depth": 1.0})},
         None, 0.5),
        ("mui-wh10-coarse", "mui", "W/h = 10, 10 x 5 cells",
         {**_width("mui", 10.0), **block(10, 5)}, None, 0.5),
        ("newt-wh10-coarse", "newt", "W/h = 10, 10 x 5 cells",
         {**_width("newt", 10.0), **block(10, 5)}, None, 0.5),
        ("fc-wh0.5-smooth0.3", "fc", "W/h = 0.5 + smooth 0.3",
         {**_width("fc", 0.5), smooth[0]: "smooth", smooth[1]: 0.3}, None, 0.5),
        ("fc-trap30-coarse", "fc", "trapezoid 30 deg, cells_depth 10",
         {"channel.shape": "trapezoidal", "channel.bank_angle": 30.0, **gmsh(10)}, None, 0.5),
        ("fc-t1-frictionless", "fc", "theta1 + 0.25 + frictionless",
         {smooth[0]: "frictionless"}, ("theta1", 0.25), 0.5),
        ("fc-t1-smooth0.1", "fc", "theta1 + 0.25 + smooth 0.1",
         {smooth[0]: "smooth", smooth[1]: 0.1}, ("theta1", 0.25), 0.5),
        ("fc-t1-wh10", "fc", "theta1 + 0.25 + W/h = 10",
         {**_width("fc", 10.0), **block(30, 40)}, ("theta1", 0.25), 0.5),
        ("fc-t1-trap30", "fc", "theta1 + 0.25 + trapezoid 30 deg",
         {"channel.shape": "trapezoidal", "channel.bank_angle": 30.0, **gmsh(30)},
         ("theta1", 0.25), 0.5),
        ("fc-t1-reg1e-6", "fc", "theta1 + 0.25 + regularization 1e-6",
         {"solver.regularization": 1e-6}, ("theta1", 0.25), 0.5),
        ("fc-t1-picard", "fc", "theta1 + 0.25 + picard",
         {"solver.linearization": "picard"}, ("theta1", 0.25), 0.5),
        ("fc-t1-default", "fc", "theta1 + 0.25 + default mesh 60 x 40",
         block(60), ("theta1", 0.25), 0.5),
        ("mui-t1-frictionless", "mui", "theta_s + 0.25 + frictionless",
         {smooth[0]: "frictionless", smooth[1]: DELETE}, ("theta1", 0.25), 0.5),
        ("gully-t1-blend0.05", "gully", "theta1 + 0.25 + secant_blend 0.05",
         {"solver.secant_blend": 0.05}, ("theta1", 0.25), 0.5),
        ("fc-t2-wh10", "fc", "theta2 - 0.25 + W/h = 10",
         {**_width("fc", 10.0), **block(30, 40)}, ("theta2", -0.25), 0.5),
        ("fc-blend0-frictionless", "fc", "secant_blend 0 + frictionless",
         {"solver.secant_blend": 0.0, smooth[0]: "frictionless"}, None, 0.5),
        ("fc-trap30-smooth0.3", "fc", "trapezoid 30 deg + smooth 0.3",
         {"channel.shape": "trapezoidal", "channel.bank_angle": 30.0, **gmsh(30),
          smooth[0]: "smooth", smooth[1]: 0.3}, None, 0.5),
        ("mui-trap60-smooth0.3", "mui", "trapezoid 60 deg + smooth 0.3",
         {"channel.shape": "trapezoidal", "channel.bank_angle": 60.0, smooth[1]: 0.3},
         None, 0.5),
        # the section default before commit 9694a22 was secant_blend 0.1
        ("bing-wh10-blend0.1", "bing", "W/h = 10 + secant_blend 0.1 (max_iterations 300)",
         {**_width("bing", 10.0), **block(30, 40), "solver.secant_blend": 0.1,
          "solver.max_iterations": 300}, None, 0.5),
        ("bing-smooth0.3-blend0.1", "bing", "smooth 0.3 + secant_blend 0.1 (max_iterations 300)",
         {smooth[0]: "smooth", smooth[1]: 0.3, "solver.secant_blend": 0.1,
          "solver.max_iterations": 300}, None, 0.5),
        ("mui-trap30-mu0.3-blend0.1", "mui", "trapezoid 30 deg, smooth 0.3 + secant_blend 0.1 "
         "(max_iterations 150)",
         {"channel.shape": "trapezoidal", "channel.bank_angle": 30.0, **gmsh(30),
          smooth[1]: 0.3, "solver.secant_blend": 0.1, "solver.max_iterations": 150}, None, 0.5),
        ("fc-t1-blend0.1", "fc", "theta1 + 0.25 + secant_blend 0.1",
         {"solver.secant_blend": 0.1}, ("theta1", 0.25), 0.5),
    ]  # fmt: skip
    for cid, b, label, v, slope, ratio in combos:
        add(cid, "combination", b, label, v, slope=slope, yield_ratio=ratio,
            quick=cid in ("bing0.8-reg1e-6", "fc-wh10-coarse"))  # fmt: skip
    # does the mismatch near theta1 (and of the sedfoam section) shrink with the mesh?
    for cid, b, label, v, slope in (
        ("gully-t1-default", "gully", "theta1 + 0.25, cells_depth 30", gmsh(30),
         ("theta1", 0.25)),
        ("sed-default", "sed", "default 60 x 40", block(60), None),
        ("sed-fine", "sed", "fine 120 x 80", block(120), None),
    ):  # fmt: skip
        add(cid, "refinement", b, label, v, slope=slope)
    blend01 = {"solver.secant_blend": 0.1}
    for cid, b, label, v in (
        ("gully-t1-fine", "gully", "theta1 + 0.25, cells_depth 60", gmsh(60)),
        ("gully-t1-fine-blend0.1", "gully", "theta1 + 0.25, cells_depth 60, secant_blend 0.1",
         {**gmsh(60), **blend01}),
        ("fc-t1-fine-blend0.1", "fc", "theta1 + 0.25, fine 120 x 80, secant_blend 0.1",
         {**block(120), **blend01}),
    ):  # fmt: skip
        add(cid, "refinement (--long)", b, label, v, slope=("theta1", 0.25), long=True)
    # a setting that fixes (or not) each failure of the sweep above
    by_id = {x.id: x for x in s}
    bing_checks = {"solver.discharge_checks": 50}
    for fid, of, label, extra in (
        ("bing-fix-tol", "bing", "solver.tolerance 1e-6", {"solver.tolerance": 1e-6}),
        ("bing-fix-checks", "bing", "discharge_checks 50", bing_checks),
        ("bing-frictionless-fix", "bing-frictionless", "discharge_checks 50", bing_checks),
        ("bing-wh0.5-fix", "bing-wh0.5", "discharge_checks 50", bing_checks),
        ("bing-trap60-fix", "bing-trap60", "discharge_checks 50", bing_checks),
        ("bing-cap10-fix", "bing-cap10", "discharge_checks 50", bing_checks),
        ("bing-wh10-fix", "bing-wh10", "discharge_checks 50", {"solver.discharge_checks": 50}),
        ("bing-smooth0.3-fix", "bing-smooth0.3", "discharge_checks 50",
         {"solver.discharge_checks": 50}),
        ("mui-trap30-fix-rough", "mui-trap30", "rough banks",
         {smooth[0]: "rough", smooth[1]: DELETE}),
        ("mui-trap30-fix", "mui-trap30", "wall_friction 0.3", {smooth[1]: 0.3}),
        ("fc-t1-default-fix", "fc-t1-default", "secant_blend 0.1", blend01),
        ("fc-t1-picard-fix", "fc-t1-picard", "max_iterations 6000",
         {"solver.max_iterations": 6000}),
    ):  # fmt: skip
        o = by_id[of]
        v = dict(o.values)
        if not any(k.startswith("mesh.") for k in v):
            v.update(BASES[o.base].mesh)
        v.update(extra)
        add(fid, "fix", o.base, f"{of} + {label}", v, slope=o.slope, yield_ratio=o.yield_ratio,
            quick=fid == "bing-fix-checks")  # fmt: skip
    ids = [x.id for x in s]
    assert len(ids) == len(set(ids)), "duplicate run ids"
    return s


# --- building and running a scene ------------------------------------------------------------


def build_scene(spec: Spec) -> Scene:
    """The base scene with the spec's values (SceneError if refused)."""
    base = BASES[spec.base]
    values = {**base.values, "name": f"stress-{spec.id}"}
    if not any(k.startswith("mesh.") for k in spec.values):
        values.update(base.mesh)
    values.update(spec.values)
    if values.get("model.closure") == "bingham":
        probe = scene_from(base.scene, {k: v for k, v in values.items() if k[:6] != "model."})
        c = probe.channel
        values["model.yield_stress"] = spec.yield_ratio * tau_c(c.width, c.depth, probe)
    if spec.slope is not None:
        first = scene_from(base.scene, values)
        lo, hi = steady_window(first.material, first.model, k_of(first.material, first.model))
        which, off = spec.slope
        values["channel.slope"] = round((lo if which == "theta1" else hi) + off, 6)
    return scene_from(base.scene, values)


_Q = re.compile(r"^fricoll: discharge (\S+) relative change (\S+)", re.M)
_UX = re.compile(r"Solving for Ux, Initial residual = (\S+),")
STALLED = 0.999  #: a contraction per iteration above this is no convergence


def diagnose(log: Path | None, tolerance: float) -> tuple[int | None, str]:
    """(iterations run, what the discharge did) from a kept log.simpleFoam."""
    if log is None or not log.is_file():
        return None, "no log"
    text = log.read_text(errors="replace")
    q = np.array([float(a) for a, _ in _Q.findall(text)])
    ux = _UX.findall(text)
    res = f", last Ux residual {float(ux[-1]):.2g}" if ux else ""
    n = int(q.size)
    if n == 0:
        return 0, "no iteration printed a discharge"
    bad = ~np.isfinite(q)
    if bad.any():
        k = int(np.argmax(bad)) + 1
        return n, f"non-finite discharge ({q[k - 1]}) first at iteration {k}{res}"
    if n < 8:
        return n, f"{n} iterations only; last discharge {q[-1]:.6g}{res}"
    scale = abs(q[-1]) if q[-1] != 0 else 1.0
    dq = np.diff(q) / scale
    tail = dq[-max(6, dq.size // 4) :]
    nz = np.abs(tail) > 0
    flips = float(np.mean(np.sign(tail[1:]) != np.sign(tail[:-1])))
    rate = math.nan
    if nz.sum() >= 3:
        rate = math.exp(np.polyfit(np.arange(tail.size)[nz], np.log(np.abs(tail[nz])), 1)[0])
    last = abs(float(dq[-1]))
    qs = q[-tail.size :]
    swing = float((qs.max() - qs.min()) / scale)
    facts = (
        f"{n} iterations, last |dq|/q {last:.2g}, contraction {rate:.4f} per iteration over "
        f"the last {tail.size}, sign changes of dq {flips:.0%}, q range {swing:.2g} of q{res}"
    )
    if math.isfinite(rate) and rate < STALLED:
        kind = "decaying oscillation" if flips > 0.3 else "slow monotone convergence"
        if last > tolerance:
            more = math.log(tolerance / last) / math.log(rate)
            facts += f"; ~{more:.3g} more iterations to {tolerance:g} at that rate"
    elif flips >= 0.9:
        kind = "period-2 limit cycle (q alternates between two values)"
    elif flips > 0.3:
        kind = "oscillation, not decaying"
    else:
        kind = "no contraction (drift or stagnation)"
    if abs(q).max() > 1e3 * np.median(abs(q)):
        kind += (
            f"; |q| grew to {abs(q).max():.3g}, {abs(q).max() / np.median(abs(q)):.2g} x its median"
        )
    return n, f"{kind}: {facts}"


def reference_ratio(sc: Scene) -> str:
    """The in-process reference's discharge per surface width / the 1-D q (failed runs)."""
    from fricoll.core.reference import reference
    from fricoll.foam.section import plan_section, reference_solution

    try:
        ref = reference(sc)
        plan = plan_section(sc)
        sol = reference_solution(sc, plan, ref)
        return f"{plan.factor * sol.discharge / plan.wetted.surface_width / ref.discharge:.6g}"
    except Exception as exc:  # the reference's own failure is a finding too
        return f"reference failed: {type(exc).__name__}: {str(exc).splitlines()[0][:120]}"


def describe(spec: Spec, sc: Scene | None) -> dict[str, Any]:
    """The swept values of a run (from the validated scene: defaults filled in)."""
    row: dict[str, Any] = {
        "id": spec.id,
        "group": spec.group,
        "base": spec.base,
        "variation": spec.variation,
    }
    if spec.slope is not None:
        which, off = spec.slope
        row["slope_label"] = f"{which}{off:+g}"
    if sc is None:
        return row
    c, m, s, mo = sc.channel, sc.mesh, sc.solver, sc.model
    row.update(
        closure=mo.closure,
        shape=c.shape,
        width_over_depth=(c.width / c.depth) if c.width is not None else "",
        bank_angle_deg=c.bank_angle if c.bank_angle is not None else "",
        sidewall=c.sidewall if c.shape != "surveyed" else "(bed)",
        wall_friction=c.wall_friction if c.wall_friction is not None else "",
        slope_deg=c.slope,
        cells_depth=m.cells_depth,
        cells_across=m.cells_across if m.cells_across is not None else "",
        grading_across=m.grading_across if m.grading_across is not None else "",
        grading_depth=m.grading_depth if m.grading_depth is not None else "",
        bed_cell_ratio=m.bed_cell_ratio if m.bed_cell_ratio is not None else "",
        linearization=s.linearization,
        secant_blend=s.secant_blend if s.secant_blend is not None else "",
        regularization=s.regularization,
        viscosity_cap=s.viscosity_cap,
        max_iterations=s.max_iterations,
    )
    if mo.closure == "bingham":
        row["yield_stress_ratio"] = spec.yield_ratio
    return row


def run_one(spec: Spec, out: Path, env: Any, timeout_s: float, keep: bool) -> dict[str, Any]:
    row = describe(spec, None)
    row["load1"] = round(os.getloadavg()[0], 2)
    try:
        sc = build_scene(spec)
    except SceneError as exc:
        row.update(status="invalid", error=str(exc).splitlines()[0])
        return row
    row.update(describe(spec, sc))
    run_dir = out / "runs" / spec.id
    shutil.rmtree(run_dir, ignore_errors=True)
    t = time.perf_counter()
    try:
        result = api.run(sc, out=run_dir, plot=False, env=env, timeout_s=timeout_s)
    except SolverError as exc:
        row["wall_time_s"] = time.perf_counter() - t
        row.update(status="failed", error=str(exc).splitlines()[0], log=str(exc.log or ""))
        row["iterations"], row["diagnosis"] = diagnose(exc.log, discharge_tolerance(sc))
        row["reference_per_width_over_1d"] = reference_ratio(sc)
        return row
    except Exception as exc:  # not the solver's: a bug or the machinery, still a row
        row["wall_time_s"] = time.perf_counter() - t
        first = str(exc).splitlines()[0] if str(exc) else ""
        row.update(status="error", error=f"{type(exc).__name__}: {first}")
        failed = sorted((run_dir / "failed").glob("*/case/log.simpleFoam"))
        if failed:
            row["log"] = str(failed[-1])
            row["iterations"], row["diagnosis"] = diagnose(failed[-1], discharge_tolerance(sc))
        return row
    s = result.summary
    row.update(
        status="ok" if s.get("converged") else "not converged",
        error="",
        **{
            k: s.get(k)
            for k in (
                "iterations",
                "discharge_rel_error",
                "force_balance_rel_error",
                "velocity_max_rel_error_interior",
                "wall_time_s",
                "cells",
                "discharge_per_width_over_1d",
                "mesh_max_non_orthogonality_deg",
            )
        },
    )
    if s.get("discharge_reference_m3_s") and s.get("surface_width_m"):
        ratio = s["discharge_reference_m3_s"] / s["surface_width_m"] / s["discharge_1d_m2_s"]
        row["reference_per_width_over_1d"] = ratio
    if not keep:
        shutil.rmtree(run_dir / "case", ignore_errors=True)
    return row


# --- output ------------------------------------------------------------------------------------


def _g(v: Any, fmt: str) -> str:
    if v is None or v == "":
        return "-"
    try:
        return format(float(v), fmt)
    except (TypeError, ValueError):
        return str(v)


def _ratio(r: dict[str, Any]) -> str:
    """OpenFOAM's q per surface width / the 1-D q; for a failed run the reference's ("ref")."""
    if r.get("discharge_per_width_over_1d") not in (None, ""):
        return _g(r["discharge_per_width_over_1d"], ".3f")
    ref = r.get("reference_per_width_over_1d")
    try:
        return f"ref {float(ref):.3f}"
    except (TypeError, ValueError):
        return "-"


def markdown(rows: list[dict[str, Any]]) -> str:
    """The table, one block per group, and the failures with their diagnosis."""
    head = (
        "| id | variation | status | iterations | q error | force balance | u error (int.) "
        "| q/W / q_1D | cells | wall [s] |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    out: list[str] = []
    for group in dict.fromkeys(r["group"] for r in rows):
        out += [f"\n**{group}**\n", head]
        for r in rows:
            if r["group"] != group:
                continue
            status = r["status"] if r["status"] == "ok" else f"**{r['status']}**"
            out.append(
                f"| {r['id']} | {r['variation']} | {status} | {_g(r.get('iterations'), '.0f')} "
                f"| {_g(r.get('discharge_rel_error'), '+.2%')} "
                f"| {_g(r.get('force_balance_rel_error'), '.1e')} "
                f"| {_g(r.get('velocity_max_rel_error_interior'), '.2%')} | {_ratio(r)} "
                f"| {_g(r.get('cells'), '.0f')} | {_g(r.get('wall_time_s'), '.1f')} |"
            )
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        out.append("\n**failures**\n")
        for r in bad:
            out.append(f"* `{r['id']}` ({r['status']}): {r.get('error', '')}")
            if r.get("diagnosis"):
                out.append(f"  - log: {r['diagnosis']}")
    return "\n".join(out).lstrip("\n") + "\n"


def summary_line(rows: list[dict[str, Any]], total_s: float) -> str:
    ok = [r for r in rows if r["status"] == "ok"]
    fb = [float(r["force_balance_rel_error"]) for r in ok]
    it = [int(r["iterations"]) for r in ok]
    qe = [abs(float(r["discharge_rel_error"])) for r in ok]
    parts = [f"{len(ok)}/{len(rows)} ok", f"total {total_s:.0f} s"]
    if ok:
        parts += [
            f"force_balance_rel_error {min(fb):.1e} ... {max(fb):.1e}",
            f"iterations {min(it)} ... {max(it)}",
            f"|discharge_rel_error| {min(qe):.1e} ... {max(qe):.1e}",
        ]
    return "; ".join(parts)


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k, "")) for k in COLUMNS})
    tmp.replace(path)


def git_state() -> str:
    """The checkout's commit, "+ edits" if the sources differ from it (read-only git calls)."""
    import subprocess

    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--", "pylib", "foamcase"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return f"{head} + edits in pylib/ or foamcase/" if dirty else head


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("fricoll-out/stress-sections"))
    p.add_argument("--quick", action="store_true", help="a subset, under 3 minutes")
    p.add_argument("--long", action="store_true", help="add three runs of 3-5 minutes each")
    p.add_argument("--only", default="", help="comma-separated run ids (after --quick)")
    p.add_argument("--timeout", type=float, default=300.0, help="per simpleFoam run [s]")
    p.add_argument("--keep", action="store_true", help="keep the cases of successful runs")
    args = p.parse_args(argv)

    from fricoll.foam.environment import find_openfoam

    specs = [x for x in sweep() if args.long or not x.long]
    if args.quick:
        specs = [x for x in specs if x.quick]
    if args.only:
        wanted = set(args.only.split(","))
        unknown = wanted - {x.id for x in specs}
        if unknown:
            p.error(f"unknown run ids: {', '.join(sorted(unknown))}")
        specs = [x for x in specs if x.id in wanted]
    args.out.mkdir(parents=True, exist_ok=True)
    env = find_openfoam()
    info = machine_info()
    info["git"] = git_state()
    say: Callable[[str], None] = lambda m: print(m, flush=True)  # noqa: E731
    say(
        f"# stress-sections: {len(specs)} runs, {info['date_utc']}, {info['cpu_model']}, "
        f"nproc {info['nproc']}, OpenFOAM {env.version}, checkout {info['git']}"
    )
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for i, spec in enumerate(specs, 1):
        row = run_one(spec, args.out, env, args.timeout, args.keep)
        rows.append(row)
        write_csv(args.out / "stress.csv", rows)
        extra = f" {row.get('error', '')}" if row["status"] != "ok" else ""
        say(
            f"[{i}/{len(specs)}] {spec.id}: {row['status']}, "
            f"{_g(row.get('iterations'), '.0f')} it, {_g(row.get('wall_time_s'), '.1f')} s{extra}"
        )
    total = time.perf_counter() - t0
    table = markdown(rows)
    line = summary_line(rows, total)
    (args.out / "stress.md").write_text(
        f"{info['date_utc']}, {info['cpu_model']}, nproc {info['nproc']}, OpenFOAM {env.version}, "
        f"checkout {info['git']}\n\n{table}\n{line}\n"
    )
    say("\n" + table)
    say(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())

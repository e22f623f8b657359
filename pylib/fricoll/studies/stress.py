"""``fricoll stress``: a sweep that tries to break the OpenFOAM solver, reported as a table.

Axes (issue "stress"): slopes 0.25 deg and 1 deg above theta1, mid-window, 1 deg and 0.25 deg
below theta2; h/R from 20 to 20 000; a dry (air) and a water-saturated material; extreme but
valid A and C; 20 to 1280 cells; no grading and strong grading; regularization and viscosity
cap x0.1, x1, x10; initial field from rest, from the theory and from twice the theory.

The full factorial is far too big, so the sweep is made of *points* (every parameter but the
initial field and the regularization) in groups:

``factorial``  material x slope x h/R, the hardest axes, at the default numerics;
``model``      extreme A and C (each slope of the window that is valid), h/R = 200;
``mesh``       cells 20 ... 1280 x grading (none, default, strong, extreme), mid-window;
``cap``        viscosity cap x0.1, x1, x10 (mid-window);
``picard``     the secant linearization (mid-window);
``corners``    cells x grading x h/R x window edges, each at its extremes;
``edge``       beyond the issue's axes: slopes 0.01 to 1e-8 deg above theta1 and at theta2
               exactly (the window is closed there), on three meshes;
``controls``   configurations that cannot converge, each expected to fail with its documented
               cause (iteration limit, divergence, residual not reached, wall-clock timeout,
               invalid scene).

Every point is run from the three initial fields at x0.1, x1 and x10 the default
regularization (``RUNS_PER_POINT`` = 9 runs), so each point gives the spread of the discharge
across initial fields and its change for a 10x change of the regularization. Outputs in
``--out``: ``stress.csv`` (one row per run), ``stress.md`` (tables and the target checks),
``runs/<id>/`` the cases of the failed runs (successful ones are deleted unless ``--keep``).
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import shutil
import sys
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from fricoll.base.jsonout import machine_info
from fricoll.core.scene import Scene, default_scene, parse_scene

# --- targets (issue "stress") ------------------------------------------------------------------
INITIAL_SPREAD_TOL = 1e-6  #: same discharge from every initial field, relative
REGULARIZATION_TOL = 5e-3  #: discharge change for a 10x change of the regularization

# --- axes ----------------------------------------------------------------------------------------
SLOPES = ("theta1+0.25", "theta1+1", "mid", "theta2-1", "theta2-0.25")
H_OVER_R = (20.0, 200.0, 2000.0, 20000.0)
INITIALS = ("rest", "theory", "twice-theory")
CELLS = (20, 40, 80, 160, 320, 640, 1280)
GRADINGS = (1.0, 0.2, 0.01, 0.001)  #: none, default, strong, the scene's extreme
STRONG_GRADING = 0.01
REG_BASE = 1e-4  #: default [solver] regularization
CAP_BASE = 100.0  #: default [solver] viscosity_cap
FACTORS = (0.1, 1.0, 10.0)
# extreme but valid (A, C): the window's width 1/(A^2 C) spans 1e4 ... 1e-6
MODEL_EXTREMES = ((0.1, 0.01), (0.1, 100.0), (10.0, 0.01), (10.0, 100.0), (10.0, 1e4))
# beyond the issue's axes: slopes much closer to the window's ends (the solver's limits)
EDGE_SLOPES = ("theta1+0.01", "theta1+0.0001", "theta1+1e-06", "theta1+1e-08", "theta2")
EDGE_MESHES = ((160, 0.2), (20, 1.0), (1280, STRONG_GRADING))
OFAT_H_OVER_R = 200.0
DEFAULT_TIMEOUT_S = 60.0

# Dry sand in air (scenes/dry-sand-chute.toml) and glass beads in water (the default scene).
DRY_SCENE: dict[str, Any] = {
    "name": "dry-sand-chute",
    "material": {
        "particle_density": 2650.0,
        "fluid_density": 1.2,
        "fluid_viscosity": 1.8e-5,
        "particle_diameter": 1.0e-3,
        "solid_fraction": 0.58,
        "friction_angle": 32.0,
    },
    "model": {"A": 0.8, "C": 0.6},
    "channel": {"slope": 34.0, "depth": 0.05},
}
MATERIALS = ("dry", "water")


def base_scene(material: str) -> Scene:
    if material == "dry":
        return parse_scene(DRY_SCENE, source="<stress: dry>")
    if material == "water":
        return default_scene()
    raise ValueError(f"unknown material {material!r}")


@dataclass(frozen=True)
class Spec:
    """One run of the sweep. ``A``/``C`` None: the material's own constants."""

    group: str
    material: str
    slope: str  #: one of SLOPES
    h_over_R: float
    A: float | None = None
    C: float | None = None
    cells: int = 160
    grading: float = 0.2
    regularization: float = REG_BASE
    viscosity_cap: float = CAP_BASE
    initial: str = "rest"
    linearization: str = "newton"
    control: str = ""  #: name of a negative control ("" for a run that must converge)

    def point(self) -> tuple:
        """Everything but the initial field and the regularization."""
        d = asdict(self)
        d.pop("initial")
        d.pop("regularization")
        return tuple(d.values())


# Negative controls: (name, solver/mesh overrides, expected cause prefix, timeout_s or None)
CONTROLS: tuple[tuple[str, dict[str, dict[str, Any]], str, float | None], ...] = (
    ("iteration-limit", {"solver": {"max_iterations": 3}}, "not converged: iteration limit", None),
    (
        "no-projection",
        {"solver": {"unidirectional": False}, "mesh": {"grading": 0.05}},
        "diverged",
        None,
    ),
    (
        "loose-discharge-tolerance",
        {"solver": {"discharge_tolerance": 0.5, "discharge_checks": 1}},
        "not converged: the discharge is steady but the Ux residual",
        None,
    ),
    (
        # relaxation 1e-6: each iteration moves U by 1e-6 of the way, q creeps for ~1e11
        # iterations; with a 10-million-iteration limit only the wall clock stops it
        "never-steady",
        {"solver": {"relaxation": 1e-6, "max_iterations": 9_999_999}},
        "timed out",
        3.0,
    ),
    ("slope-at-theta1", {"channel": {"slope": "theta1"}}, "invalid scene", None),
    ("slope-above-theta2", {"channel": {"slope": "theta2+0.01"}}, "invalid scene", None),
)


def _window(material: str, A: float | None, C: float | None) -> tuple[float, float]:
    """(theta1, theta2) [deg] of ``material`` with A and C changed (None: unchanged)."""
    from fricoll.core.scene import k_of, steady_window

    sc = base_scene(material)
    model = replace(sc.model, A=sc.model.A if A is None else A, C=sc.model.C if C is None else C)
    return steady_window(sc.material, model, k_of(sc.material, model))


def slope_of(label: str, lo: float, hi: float) -> float:
    """Slope [deg] for a label of SLOPES (or theta1 / theta2+x for the controls)."""
    if label == "mid":
        return 0.5 * (lo + hi)
    m = re.fullmatch(r"theta([12])([+-][0-9.]+(?:e-?[0-9]+)?)?", label)
    if m is None:
        raise ValueError(f"bad slope label {label!r}")
    ref = lo if m.group(1) == "1" else hi
    return ref + (float(m.group(2)) if m.group(2) else 0.0)


def build_scene(spec: Spec, extra: dict[str, dict[str, Any]] | None = None) -> Scene:
    """The validated scene of ``spec`` (raises SceneError when the combination is invalid)."""
    base = base_scene(spec.material)
    lo, hi = _window(spec.material, spec.A, spec.C)
    extra = {k: dict(v) for k, v in (extra or {}).items()}
    slope_label = extra.get("channel", {}).pop("slope", spec.slope)
    model = {k: v for k, v in (("A", spec.A), ("C", spec.C)) if v is not None}
    tables: dict[str, Any] = {
        "name": f"stress-{spec.material}",
        "model": model,
        "channel": {
            "slope": slope_of(slope_label, lo, hi),
            "depth": spec.h_over_R * base.material.radius,
        },
        "mesh": {"cells": spec.cells, "grading": spec.grading},
        "solver": {
            "regularization": spec.regularization,
            "viscosity_cap": spec.viscosity_cap,
            "initial": spec.initial,
            "linearization": spec.linearization,
        },
    }
    for table, values in extra.items():
        tables.setdefault(table, {}).update(values)
    return base.replace(**tables)


def _point_runs(**kw: Any) -> list[Spec]:
    """The runs of one point: each initial field at x0.1, x1 and x10 the regularization."""
    reg = kw.pop("regularization", REG_BASE)
    return [Spec(**kw, regularization=reg * f, initial=i) for f in FACTORS for i in INITIALS]


RUNS_PER_POINT = len(INITIALS) * len(FACTORS)


def plan(quick: bool = False) -> list[Spec]:
    """Every run of the sweep (``quick``: the hardest few, well under a minute)."""
    runs: list[Spec] = []
    if quick:
        for mat in MATERIALS:
            for sl in ("theta1+0.25", "theta2-0.25"):
                for hr in (20.0, 20000.0):
                    runs += _point_runs(group="factorial", material=mat, slope=sl, h_over_R=hr)
            runs += _point_runs(
                group="corners",
                material=mat,
                slope="theta1+0.25",
                h_over_R=20000.0,
                cells=1280,
                grading=STRONG_GRADING,
            )
            runs += _point_runs(
                group="model", material=mat, slope="mid", h_over_R=200.0, A=10.0, C=1e4
            )
            for sl in ("theta1+0.0001", "theta1+1e-06"):
                runs += _point_runs(
                    group="edge",
                    material=mat,
                    slope=sl,
                    h_over_R=200.0,
                    cells=1280,
                    grading=STRONG_GRADING,
                )
        runs += _controls(("iteration-limit", "never-steady", "slope-at-theta1"))
        return runs
    for mat in MATERIALS:
        for sl in SLOPES:
            for hr in H_OVER_R:
                runs += _point_runs(group="factorial", material=mat, slope=sl, h_over_R=hr)
    for mat in MATERIALS:
        for A, C in MODEL_EXTREMES:
            for sl in SLOPES:
                runs += _point_runs(
                    group="model", material=mat, slope=sl, h_over_R=OFAT_H_OVER_R, A=A, C=C
                )
    for mat in MATERIALS:
        for n in CELLS:
            for gr in GRADINGS:
                if n == 160 and gr == 0.2:
                    continue  # the factorial's point
                runs += _point_runs(
                    group="mesh",
                    material=mat,
                    slope="mid",
                    h_over_R=OFAT_H_OVER_R,
                    cells=n,
                    grading=gr,
                )
        for f in FACTORS:
            if f != 1.0:
                runs += _point_runs(
                    group="cap",
                    material=mat,
                    slope="mid",
                    h_over_R=OFAT_H_OVER_R,
                    viscosity_cap=CAP_BASE * f,
                )
        runs += _point_runs(
            group="picard",
            material=mat,
            slope="mid",
            h_over_R=OFAT_H_OVER_R,
            linearization="picard",
        )
    for mat in MATERIALS:
        for sl in ("theta1+0.25", "theta2-0.25"):
            for hr in (20.0, 20000.0):
                for n in (20, 1280):
                    for gr in (1.0, STRONG_GRADING):
                        runs += _point_runs(
                            group="corners",
                            material=mat,
                            slope=sl,
                            h_over_R=hr,
                            cells=n,
                            grading=gr,
                        )
    for mat in MATERIALS:
        for sl in EDGE_SLOPES:
            for n, gr in EDGE_MESHES:
                runs += _point_runs(
                    group="edge",
                    material=mat,
                    slope=sl,
                    h_over_R=OFAT_H_OVER_R,
                    cells=n,
                    grading=gr,
                )
    runs += _controls(tuple(c[0] for c in CONTROLS))
    return runs


def _controls(names: tuple[str, ...]) -> list[Spec]:
    return [
        Spec(group="controls", material="water", slope="mid", h_over_R=OFAT_H_OVER_R, control=n)
        for n in names
    ]


# --- a reference with the fluid viscosity -------------------------------------------------------


def viscous_discharge(scene: Scene) -> float:
    """q [m^2/s] of the local law *with* the fluid viscosity that (31) neglects.

    With s = h - y, tau - k sigma' = c1 s and the collisional coefficient b = B rho s^3/R, the
    stress balance b gd^2 + mu gd = c1 s gives gd(s); q = int_0^h s gd(s) ds (by parts). The
    Coulomb regularization (a relative 1e-8 effect) is left out.
    """
    from scipy.integrate import quad

    m, c, mod = scene.material, scene.channel, scene.model
    rho, rho_b = m.mixture_density, m.buoyant_density
    k = scene.friction_coefficient
    c1 = c.gravity * math.cos(c.theta) * (rho * math.tan(c.theta) - k * rho_b)
    a = 4.0 * rho * c1 / (mod.A**2 * m.radius)  # 4 b c1 / s^4
    mu = m.fluid_viscosity
    h = c.depth

    def integrand(s: float) -> float:
        return 2.0 * c1 * s * s / (mu + math.sqrt(mu * mu + a * s**4))

    # the integrand turns from ~ s^2 to ~ const at s* = sqrt(mu / sqrt(a))
    s_star = math.sqrt(mu / math.sqrt(a))
    pts = [p for p in (s_star, 10 * s_star) if 0 < p < h]
    val, _ = quad(integrand, 0.0, h, points=pts or None, limit=200, epsabs=0, epsrel=1e-12)
    return val


# --- running ------------------------------------------------------------------------------------

COLUMNS = (
    "id",
    "group",
    "control",
    "material",
    "slope",
    "slope_deg",
    "theta1_deg",
    "theta2_deg",
    "h_over_R",
    "depth_m",
    "yield_excess",
    "A",
    "C",
    "cells",
    "grading",
    "regularization",
    "viscosity_cap",
    "initial",
    "linearization",
    "expected",
    "outcome",
    "as_expected",
    "cause",
    "iterations",
    "wall_time_s",
    "discharge_foam_m2_s",
    "discharge_theory_m2_s",
    "discharge_rel_error",
    "discharge_viscous_m2_s",
    "discharge_rel_error_viscous",
    "profile_max_rel_error_interior",
    "bed_shear_stress_rel_error",
    "q_spread_initial",
    "q_change_reg_x10",
)


def _last_iteration(case: Path) -> int | None:
    log = case / "log.simpleFoam"
    if not log.is_file():
        return None
    last = None
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("Time = "):
            last = line[7:].strip()
    return int(float(last)) if last is not None else None


def run_one(spec: Spec, rid: str, root: Path, timeout_s: float, keep: bool) -> dict[str, Any]:
    """Run one spec; every outcome (converged, SolverError, invalid scene) becomes a row."""
    from fricoll.base.errors import SceneError, SolverError
    from fricoll.core.flow import channel_flow
    from fricoll.core.numerics import yield_excess
    from fricoll.foam.column import run_scene

    row: dict[str, Any] = {c: "" for c in COLUMNS}
    row.update({k.name: getattr(spec, k.name) for k in fields(spec)})
    row["id"] = rid
    extra: dict[str, dict[str, Any]] = {}
    expected = "converged"
    if spec.control:
        _, extra, expected, ctl_timeout = next(c for c in CONTROLS if c[0] == spec.control)
        timeout_s = ctl_timeout or timeout_s
    row["expected"] = expected
    lo, hi = _window(spec.material, spec.A, spec.C)
    row["theta1_deg"], row["theta2_deg"] = lo, hi
    if spec.A is None or spec.C is None:
        b = base_scene(spec.material)
        row["A"] = spec.A if spec.A is not None else b.model.A
        row["C"] = spec.C if spec.C is not None else b.model.C
    t0 = time.perf_counter()
    try:
        scene = build_scene(spec, extra)
    except SceneError as exc:
        row.update(outcome="invalid", cause=f"invalid scene: {exc.problems[0]}")
        row["as_expected"] = expected == "invalid scene"
        return row
    row["slope_deg"] = scene.channel.slope
    row["yield_excess"] = yield_excess(scene)
    row["depth_m"] = scene.channel.depth
    row["grading"] = scene.mesh.grading
    row["discharge_theory_m2_s"] = channel_flow(scene).discharge
    q_visc = viscous_discharge(scene)
    row["discharge_viscous_m2_s"] = q_visc
    out = root / rid
    try:
        s = run_scene(scene, out, progress=False, plot=False, timeout_s=timeout_s)
    except SolverError as exc:
        row.update(
            outcome="failed",
            cause=exc.cause,
            iterations=_last_iteration(exc.case),
            wall_time_s=time.perf_counter() - t0,
        )
        row["as_expected"] = exc.cause.startswith(expected)
        if row["as_expected"] and not keep:
            shutil.rmtree(out, ignore_errors=True)
        return row
    q = s["discharge_foam_m2_s"]
    row.update(
        outcome="converged" if math.isfinite(q) else "nan",
        iterations=s["iterations"],
        wall_time_s=time.perf_counter() - t0,
        discharge_foam_m2_s=q,
        discharge_rel_error=s["discharge_rel_error"],
        discharge_rel_error_viscous=(q - q_visc) / q_visc,
        profile_max_rel_error_interior=s["profile_max_rel_error_interior"],
        bed_shear_stress_rel_error=s["bed_shear_stress_rel_error"],
    )
    row["as_expected"] = row["outcome"] == expected
    if row["as_expected"] and not keep:
        shutil.rmtree(out, ignore_errors=True)
    return row


def derive(rows: list[dict[str, Any]]) -> None:
    """Fill q_spread_initial and q_change_reg_x10 from the runs of each point."""
    by_point: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        if r["control"]:
            continue
        key = tuple(
            r[c]
            for c in (
                "group",
                "material",
                "slope",
                "h_over_R",
                "A",
                "C",
                "cells",
                "grading",
                "viscosity_cap",
                "linearization",
            )
        )
        by_point.setdefault(key, []).append(r)
    for runs in by_point.values():
        ok = [r for r in runs if r["outcome"] == "converged"]
        regs = {r["regularization"] for r in runs}
        for reg in regs:
            same = [r for r in ok if r["regularization"] == reg]
            q_rest = next((r["discharge_foam_m2_s"] for r in same if r["initial"] == "rest"), None)
            if len(same) >= 2 and q_rest:
                qs = [r["discharge_foam_m2_s"] for r in same]
                spread = (max(qs) - min(qs)) / abs(q_rest)
                for r in same:
                    r["q_spread_initial"] = spread
        for r in ok:
            up = next(
                (
                    o
                    for o in ok
                    if o["initial"] == r["initial"]
                    and math.isclose(o["regularization"], 10 * r["regularization"], rel_tol=1e-9)
                ),
                None,
            )
            if up is not None:
                r["q_change_reg_x10"] = (up["discharge_foam_m2_s"] - r["discharge_foam_m2_s"]) / r[
                    "discharge_foam_m2_s"
                ]


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k, "")) for k in COLUMNS})


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.10g}"
    return v


# --- report -------------------------------------------------------------------------------------


def _num(v: Any) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def _max(vals: list[float]) -> float:
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals) if vals else math.nan


def _fmt(v: float, spec: str = ".2e") -> str:
    return "-" if not math.isfinite(v) else format(v, spec)


BEYOND_GROUPS = ("edge",)  #: groups beyond the issue's axes: reported, not part of the targets


def checks(rows: list[dict[str, Any]], beyond: bool = False) -> dict[str, Any]:
    """The target checks of the issue over its axes (``beyond``: over the edge group)."""
    rows = [r for r in rows if (r["group"] in BEYOND_GROUPS) == beyond]
    valid = [r for r in rows if not r["control"] and r["outcome"] != "invalid"]
    conv = [r for r in valid if r["outcome"] == "converged"]
    spreads = [_num(r["q_spread_initial"]) for r in conv]
    regch = [abs(_num(r["q_change_reg_x10"])) for r in conv]
    controls = [r for r in rows if r["control"]]
    causes = [str(r["cause"]) for r in valid if r["outcome"] == "failed"]
    return {
        "runs": len(rows),
        "invalid_skipped": sum(1 for r in rows if not r["control"] and r["outcome"] == "invalid"),
        "valid": len(valid),
        "converged": len(conv),
        "not_converged": len(valid) - len(conv),
        "nan": sum(1 for r in valid if r["outcome"] == "nan")
        + sum(1 for c in causes if "diverged" in c or "Floating point" in c),
        "iteration_limit": sum(1 for c in causes if "iteration limit" in c),
        "timeouts": sum(1 for c in causes if c.startswith("timed out")),
        "max_q_spread_initial": _max(spreads),
        "spread_over_tol": sum(1 for v in spreads if math.isfinite(v) and v > INITIAL_SPREAD_TOL),
        "max_q_change_reg_x10": _max(regch),
        "reg_over_tol": sum(1 for v in regch if math.isfinite(v) and v > REGULARIZATION_TOL),
        "max_iterations": _max([_num(r["iterations"]) for r in conv]),
        "max_wall_time_s": _max([_num(r["wall_time_s"]) for r in rows]),
        "controls": len(controls),
        "controls_as_expected": sum(1 for r in controls if r["as_expected"] is True),
    }


def targets_met(c: dict[str, Any]) -> bool:
    return (
        c["not_converged"] == 0
        and c["spread_over_tol"] == 0
        and c["reg_over_tol"] == 0
        and c["controls_as_expected"] == c["controls"]
    )


AXES = (
    ("group", "group"),
    ("material", "material"),
    ("slope", "slope"),
    ("h_over_R", "h/R"),
    ("A", "A"),
    ("C", "C"),
    ("cells", "cells"),
    ("grading", "grading"),
    ("regularization", "regularization"),
    ("viscosity_cap", "viscosity cap (x bed viscosity)"),
    ("initial", "initial field"),
    ("linearization", "linearization"),
)


def _rel(v: float) -> str:
    return _fmt(100 * v, "+.3f") + " %" if math.isfinite(v) else "-"


TABLE_HEAD = (
    "| runs | converged | failed | max iterations | max q spread (init) "
    "| max abs q change (reg x10) | q error vs (31) | q error vs viscous | max interior "
    "profile error |"
)


def _stats(sel: list[dict[str, Any]]) -> str:
    conv = [r for r in sel if r["outcome"] == "converged"]
    return (
        f"| {len(sel)} | {len(conv)} | {len(sel) - len(conv)} "
        f"| {_fmt(_max([_num(r['iterations']) for r in conv]), '.0f')} "
        f"| {_fmt(_max([_num(r['q_spread_initial']) for r in conv]))} "
        f"| {_fmt(_max([abs(_num(r['q_change_reg_x10'])) for r in conv]))} "
        f"| {_rel(_absmax([_num(r['discharge_rel_error']) for r in conv]))} "
        f"| {_rel(_absmax([_num(r['discharge_rel_error_viscous']) for r in conv]))} "
        f"| {_rel(_max([_num(r['profile_max_rel_error_interior']) for r in conv]))} |"
    )


def _target_table(c: dict[str, Any]) -> list[str]:
    def verdict(bad: bool) -> str:
        return "FAIL" if bad else "pass"

    return [
        "| check | target | measured | |",
        "|---|---|---|---|",
        f"| valid runs converged | all | {c['converged']} / {c['valid']} "
        f"| {verdict(c['not_converged'] > 0)} |",
        f"| NaN / divergence | 0 | {c['nan']} | {verdict(c['nan'] > 0)} |",
        f"| iteration limit reached | 0 | {c['iteration_limit']} "
        f"| {verdict(c['iteration_limit'] > 0)} |",
        f"| wall-clock timeouts (hangs) | 0 | {c['timeouts']} | {verdict(c['timeouts'] > 0)} |",
        f"| q spread across initial fields | <= {INITIAL_SPREAD_TOL:g} "
        f"| max {_fmt(c['max_q_spread_initial'])} ({c['spread_over_tol']} over) "
        f"| {verdict(c['spread_over_tol'] > 0)} |",
        f"| q change for 10x regularization | <= {REGULARIZATION_TOL:g} "
        f"| max {_fmt(c['max_q_change_reg_x10'])} ({c['reg_over_tol']} over) "
        f"| {verdict(c['reg_over_tol'] > 0)} |",
        f"| impossible configurations fail with the documented cause | all "
        f"| {c['controls_as_expected']} / {c['controls']} "
        f"| {verdict(c['controls_as_expected'] != c['controls'])} |",
    ]


def report(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    """Markdown: the target checks, a table per axis, the edge group, failures, controls."""
    c = checks(rows)
    lines = [
        "# fricoll stress: stability sweep",
        "",
        f"Command: `{meta['command']}`  ",
        f"Machine: {meta['machine']}  ",
        f"Total wall time: {meta['wall_time_s']:.0f} s for {len(rows)} runs "
        f"(per-run timeout {meta['timeout_s']:g} s).",
        "",
        "## Target checks (the issue's axes)",
        "",
        *_target_table(c),
        "",
        f"Invalid combinations skipped (scene validation refuses them, e.g. a slope outside a "
        f"narrow window; one CSV row each): {c['invalid_skipped']}. Largest iteration count of "
        f"a converged run: {_fmt(c['max_iterations'], '.0f')}; slowest run "
        f"{_fmt(c['max_wall_time_s'], '.2f')} s.",
        "",
        f"**Overall: {'all targets met' if targets_met(c) else 'targets NOT met'}.**",
        "",
        "## Per axis",
        "",
        "Valid runs of the issue's axes (controls and the edge group excluded). Errors against "
        "(31) are signed, the largest in magnitude; `vs viscous` compares with the same local "
        "law including the fluid viscosity, which (31) neglects.",
        "",
        "| axis | value " + TABLE_HEAD,
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    valid = [
        r
        for r in rows
        if not r["control"] and r["outcome"] != "invalid" and r["group"] not in BEYOND_GROUPS
    ]
    for key, label in AXES:
        values: list[Any] = []
        for r in valid:
            if r[key] not in values:
                values.append(r[key])
        if key in ("h_over_R", "A", "C", "cells", "grading", "regularization", "viscosity_cap"):
            values.sort(key=float)
        for v in values:
            lines.append(f"| {label} | {_cell(v)} " + _stats([r for r in valid if r[key] == v]))
    edge = [r for r in rows if r["group"] in BEYOND_GROUPS and r["outcome"] != "invalid"]
    if edge:
        ce = checks(rows, beyond=True)
        lines += [
            "",
            "## Beyond the issue's axes: the window's very ends",
            "",
            "Slopes 0.01 to 1e-8 deg above theta1 (E = tan(theta)/tan(theta1) - 1 is the "
            "relative excess of the driving stress over the yield stress) and exactly at "
            "theta2, each on three meshes, every initial field and regularization. Not part of "
            "the targets above; the same checks:",
            "",
            *_target_table(ce),
            "",
            "| material | slope | E " + TABLE_HEAD,
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        keys: list[tuple[str, str]] = []
        for r in edge:
            if (r["material"], r["slope"]) not in keys:
                keys.append((r["material"], r["slope"]))
        for mat, sl in keys:
            sel = [r for r in edge if r["material"] == mat and r["slope"] == sl]
            lines.append(
                f"| {mat} | {sl} | {_fmt(_num(sel[0]['yield_excess']), '.2e')} " + _stats(sel)
            )
    failed = [r for r in rows if not r["control"] and r["outcome"] not in ("converged", "invalid")]
    lines += ["", "## Valid runs that did not converge", ""]
    if not failed:
        lines.append("None.")
    else:
        lines += [
            "| id | group | material | slope | h/R | A | C | cells | grading | reg | cap | initial "
            "| iterations | cause |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in failed:
            lines.append(
                f"| {r['id']} | {r['group']} | {r['material']} | {r['slope']} "
                f"| {_cell(r['h_over_R'])} | {_cell(r['A'])} | {_cell(r['C'])} | {r['cells']} "
                f"| {_cell(r['grading'])} | {_cell(r['regularization'])} "
                f"| {_cell(r['viscosity_cap'])} | {r['initial']} | {r['iterations']} "
                f"| {_md(r['cause'])} |"
            )
    lines += [
        "",
        "## Impossible configurations (controls)",
        "",
        "| control | expected cause | outcome | iterations | wall time [s] | cause |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["control"]:
            lines.append(
                f"| {r['control']} | `{r['expected']}` | "
                f"{'as expected' if r['as_expected'] is True else 'UNEXPECTED: ' + r['outcome']} "
                f"| {r['iterations']} | {_fmt(_num(r['wall_time_s']), '.2f')} | {_md(r['cause'])} |"
            )
    return "\n".join(lines) + "\n"


def _absmax(vals: list[float]) -> float:
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals, key=abs) if vals else math.nan


def _md(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")[:300]


# --- command ------------------------------------------------------------------------------------


def machine() -> str:
    """One line describing the machine (for stress.md)."""
    m = machine_info()
    return (
        f"{m['cpu_model']}, {m['nproc']} cores, run on core(s) "
        f"{','.join(map(str, m['cpu_affinity']))}; {m['os']}, Linux {m['kernel']}, "
        f"Python {m['python']}"
    )


def sweep(
    out: Path,
    quick: bool = False,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    keep: bool = False,
    command: str = "fricoll stress",
    log=sys.stderr,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Run the sweep; write ``stress.csv`` and ``stress.md`` into ``out``; return rows, checks."""
    from fricoll.foam.environment import find_openfoam

    env = find_openfoam()
    specs = plan(quick)
    out.mkdir(parents=True, exist_ok=True)
    root = out / "runs"
    if root.exists():
        shutil.rmtree(root)
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    width = len(str(len(specs)))
    invalid: set[tuple] = set()
    for i, spec in enumerate(specs, 1):
        if not spec.control and spec.point() in invalid:
            continue  # an invalid combination is recorded once, not once per initial field
        rid = f"{i:0{width}d}"
        row = run_one(spec, rid, root, timeout_s, keep)
        rows.append(row)
        if row["outcome"] == "invalid" and not spec.control:
            invalid.add(spec.point())
        if log is not None:
            print(
                f"[{rid}/{len(specs)}] {spec.group} {spec.control or ''} {spec.material} "
                f"{spec.slope} h/R={spec.h_over_R:g} A={row['A']} C={row['C']} "
                f"cells={spec.cells} grading={spec.grading:g} reg={spec.regularization:g} "
                f"cap={spec.viscosity_cap:g} {spec.initial} {spec.linearization}: "
                f"{row['outcome']} it={row['iterations']} "
                f"{_fmt(_num(row['wall_time_s']), '.2f')} s {row['cause'][:120]}",
                file=log,
                flush=True,
            )
    derive(rows)
    meta = {
        "command": command,
        "machine": machine() + f"; OpenFOAM {env.version}",
        "wall_time_s": time.perf_counter() - t0,
        "timeout_s": timeout_s,
    }
    write_csv(rows, out / "stress.csv")
    (out / "stress.md").write_text(report(rows, meta))
    if root.exists() and not any(root.iterdir()):
        root.rmdir()
    return rows, {**checks(rows), "edge": checks(rows, beyond=True), **meta, "rows": len(rows)}


def cmd_stress(args: argparse.Namespace) -> int:
    out = Path(args.out)
    command = "fricoll stress" + (" --quick" if args.quick else "") + f" --out {args.out}"
    _rows, c = sweep(
        out,
        quick=args.quick,
        timeout_s=args.timeout,
        keep=args.keep,
        command=command,
        log=None if args.quiet else sys.stderr,
    )
    e = c["edge"]
    print(
        f"stress: {c['rows']} runs in {c['wall_time_s']:.0f} s; the issue's axes: "
        f"{c['converged']}/{c['valid']} valid runs converged ({c['invalid_skipped']} invalid "
        f"combinations skipped), max q spread across initial fields "
        f"{_fmt(c['max_q_spread_initial'])}, max q change for 10x regularization "
        f"{_fmt(c['max_q_change_reg_x10'])}, controls as expected "
        f"{c['controls_as_expected']}/{c['controls']}: "
        f"{'all targets met' if targets_met(c) else 'targets NOT met'}"
    )
    if e["runs"]:
        print(
            f"  beyond the axes (edge): {e['converged']}/{e['valid']} converged, max q spread "
            f"{_fmt(e['max_q_spread_initial'])}, max q change for 10x regularization "
            f"{_fmt(e['max_q_change_reg_x10'])} ({e['reg_over_tol']} runs over "
            f"{REGULARIZATION_TOL:g})"
        )
    print(f"  results in {out}/ (stress.csv, stress.md)")
    return 0 if targets_met(c) else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``stress`` sub-command."""
    p = sub.add_parser(
        "stress",
        help="stability sweep that tries to break the solver (table of converged/failed runs)",
        description="Run the stability sweep (docs/stability.md): every valid run must converge "
        "to the same discharge from every initial field; impossible configurations must fail "
        "with their documented cause. Exit status 1 when a target is missed.",
    )
    p.add_argument("--quick", action="store_true", help="a small subset of the hardest cases")
    p.add_argument(
        "--out",
        default="fricoll-out/stress",
        metavar="DIR",
        help="output folder (default fricoll-out/stress)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall-clock limit of each simpleFoam run (default {DEFAULT_TIMEOUT_S:g} s)",
    )
    p.add_argument("--keep", action="store_true", help="keep the cases of successful runs")
    p.add_argument("--quiet", action="store_true", help="no line per run on stderr")
    p.set_defaults(func=cmd_stress)

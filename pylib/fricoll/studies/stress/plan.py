"""What `fricoll stress` runs: the targets, the axes, the runs of each point, the controls."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, replace
from typing import Any

from fricoll.core.scene import Scene, default_scene, load_scene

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
# beyond the axes: slopes much closer to the window's ends (the solver's limits)
EDGE_SLOPES = ("theta1+0.01", "theta1+0.0001", "theta1+1e-06", "theta1+1e-08", "theta2")
EDGE_MESHES = ((160, 0.2), (20, 1.0), (1280, STRONG_GRADING))
OFAT_H_OVER_R = 200.0
DEFAULT_TIMEOUT_S = 60.0

MATERIALS = ("dry", "water")
DRY_SCENE_NAME = "dry-sand-chute"  #: the shipped scene of the dry material (sand in air)


def base_scene(material: str) -> Scene:
    """The scene of ``material``: "dry" (scenes/dry-sand-chute.toml, sand in air) or "water"
    (the default scene, glass beads in water)."""
    from fricoll.base.resources import example_scenes

    if material == "dry":
        return load_scene(example_scenes()[DRY_SCENE_NAME])
    if material == "water":
        return default_scene()
    raise ValueError(f"material {material!r}: allowed {', '.join(MATERIALS)}")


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


def window(material: str, A: float | None, C: float | None) -> tuple[float, float]:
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
    lo, hi = window(spec.material, spec.A, spec.C)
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

"""What `fricoll bench` runs: scene keys, the refinement and settings series, the targets."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fricoll.core.scene import Scene


DEFAULT_OUT = "fricoll-out/bench"
DEFAULT_KEY = "default"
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

DEFAULT_U_SOLVER = "PBiCGStab-DILU"
U_SOLVERS = {
    "GAMG-GaussSeidel": (
        "solver GAMG; smoother GaussSeidel; tolerance 1e-15; relTol 0.1; minIter 1;"
    ),
    "smoothSolver-symGaussSeidel": (
        "solver smoothSolver; smoother symGaussSeidel; tolerance 1e-15; relTol 0.1; minIter 1;"
    ),
}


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
    linear_solver: str = DEFAULT_U_SOLVER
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
            and self.linear_solver == DEFAULT_U_SOLVER
        )


@dataclass
class Bench:
    """Everything measured; rows become bench.csv, the rest bench.json."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


# --- scenes and the plan ---------------------------------------------------------------------


def load_bench_scene(key: str) -> Scene:
    """Scene for a key: "default" (the embedded scene), a shipped example's name (a stem of
    scenes/), or a TOML path."""
    from fricoll.base.errors import FricollError
    from fricoll.base.resources import example_scenes
    from fricoll.core.scene import default_scene, load_scene

    if key == DEFAULT_KEY:
        return default_scene()
    p = Path(key)
    if p.suffix == ".toml":
        return load_scene(p)
    examples = example_scenes()
    if key not in examples:
        raise FricollError(
            f"--scenes: unknown scene key {key!r}: allowed 'default', a shipped example "
            f"({', '.join(examples)}) or a path ending in .toml"
        )
    return load_scene(examples[key])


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
            *({"linear_solver": name} for name in U_SOLVERS),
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

"""Write a scene as a complete, self-describing OpenFOAM case directory.

The files come from ``foamcase/template`` with ``{{key}}`` placeholders. Every placeholder is
filled with a number formatted here or with a word from a fixed vocabulary, never with text
taken from the scene, so a scene cannot inject anything into the dictionaries or the C++. The
C++ of the granular stress (``foamcase/granularStress``) is inlined unchanged: its text, and so
the compiled library, is the same for every scene.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from fricoll import __version__
from fricoll.base.resources import foamcase_dir
from fricoll.core.numerics import discharge_tolerance, residual_tolerance, shear_rate_floor
from fricoll.core.reference import Reference, graded_faces, reference
from fricoll.core.scene import Scene, scene_to_toml

CODE_NAME = "fricollGranularStress"
COLUMN_WIDTH = 1.0  # m, along-slope length and width of the 1-D column
_PLACEHOLDER = re.compile(r"\{\{([a-z_0-9A-Z]+)\}\}")
_CLOSURE_WORDS = {"frictional-collisional": "frictionalCollisional", "mu-i": "muI"}


@dataclass(frozen=True)
class CodedSource:
    """The C++ entries of the coded fvOption and their hash."""

    include: str
    add_sup: str
    correct: str

    @property
    def sha1(self) -> str:
        h = hashlib.sha1()
        for part in (CODE_NAME, self.include, self.add_sup, self.correct):
            h.update(part.encode())
            h.update(b"\0")
        return h.hexdigest()


def coded_source() -> CodedSource:
    d = foamcase_dir() / "granularStress"
    return CodedSource(
        include=(d / "granularStressLaw.H").read_text(),
        add_sup=(d / "granularStressAddSup.C").read_text(),
        correct=(d / "granularStressCorrect.C").read_text(),
    )


def _num(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"non-finite number {x!r} cannot go into an OpenFOAM dictionary")
    return repr(float(x))


def initial_field(scene: Scene, ref: Reference) -> str:
    """``internalField`` entry of 0/U for the scene's ``[solver] initial``."""
    mode = scene.solver.initial
    if mode == "rest":
        return "uniform (0 0 0)"
    faces = graded_faces(scene.channel.depth, scene.mesh.cells, scene.mesh.grading)
    u = ref.cell_means(faces) * (2.0 if mode == "twice-theory" else 1.0)
    body = "\n".join(f"({v:.17g} 0 0)" for v in u)
    return f"nonuniform List<vector>\n{len(u)}\n(\n{body}\n)"


def case_values(scene: Scene, code: CodedSource) -> dict[str, str]:
    """Every placeholder's text for ``scene``."""
    m, c, mod, s = scene.material, scene.channel, scene.model, scene.solver
    ref = reference(scene)
    return {
        "scene_name": scene.name,
        "max_iterations": str(s.max_iterations),
        "column_width": _num(COLUMN_WIDTH),
        "tolerance": _num(residual_tolerance(scene)),
        "discharge_tolerance": _num(discharge_tolerance(scene)),
        "discharge_checks": str(s.discharge_checks),
        "bed_area": _num(COLUMN_WIDTH**2),
        "relaxation": _num(s.relaxation),
        "depth": _num(c.depth),
        "cells": str(scene.mesh.cells),
        "grading": _num(scene.mesh.grading),
        "fluid_viscosity": _num(m.fluid_viscosity),
        "mixture_density": _num(m.mixture_density),
        "fluid_kinematic_viscosity": _num(m.fluid_viscosity / m.mixture_density),
        "initial": s.initial,
        "initial_field": initial_field(scene, ref),
        "gravity_downslope": _num(c.gravity * math.sin(c.theta)),
        "code_name": CODE_NAME,
        "closure": _CLOSURE_WORDS[mod.closure],
        "linearization": s.linearization,
        "unidirectional": "yes" if s.unidirectional else "no",
        "buoyant_density": _num(m.buoyant_density),
        "particle_density": _num(m.particle_density),
        "particle_diameter": _num(m.particle_diameter),
        "gravity": _num(c.gravity),
        "slope": _num(c.slope),
        "friction_coefficient": _num(scene.friction_coefficient),
        "collisional_coefficient": _num(1.0 / mod.A**2),
        "mu_s": _num(mod.mu_s),
        "mu_2": _num(mod.mu_2),
        "I_0": _num(mod.I_0),
        "shear_rate_floor": _num(shear_rate_floor(scene, ref)),
        "viscosity_cap": _num(s.viscosity_cap * ref.bed_viscosity),
        "code_include": code.include.rstrip("\n"),
        "code_add_sup": code.add_sup.rstrip("\n"),
        "code_correct": code.correct.rstrip("\n"),
    }


def render(text: str, values: dict[str, str], where: str) -> str:
    def sub(mt: re.Match[str]) -> str:
        key = mt.group(1)
        if key not in values:
            raise KeyError(f"template {where}: no value for placeholder {{{{{key}}}}}")
        return values[key]

    return _PLACEHOLDER.sub(sub, text)


def write_case(scene: Scene, case: Path, code: CodedSource | None = None) -> Path:
    """Write ``scene`` as an OpenFOAM case in ``case`` (created; must not hold another case)."""
    code = code or coded_source()
    values = case_values(scene, code)
    template = foamcase_dir() / "template"
    case.mkdir(parents=True, exist_ok=True)
    for src in sorted(template.rglob("*")):
        if src.is_file():
            rel = src.relative_to(template)
            dst = case / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_text(render(src.read_text(), values, str(rel)))
    (case / "scene.toml").write_text(scene_to_toml(scene))
    ref = reference(scene)
    meta = {
        "fricoll_version": __version__,
        "scene": scene.name,
        "closure": scene.model.closure,
        "code_name": CODE_NAME,
        "code_sha1": code.sha1,
        "theory_discharge_m2_s": ref.discharge,
        "theory_bed_shear_stress_Pa": ref.bed_shear_stress,
        "column_width_m": COLUMN_WIDTH,
    }
    (case / "fricoll-case.json").write_text(json.dumps(meta, indent=2) + "\n")
    (case / "case.foam").touch()
    return case

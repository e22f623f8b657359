"""Write a scene as a complete, self-describing OpenFOAM case directory.

The case is ``foamcase/template`` (a valid OpenFOAM case in the layout of the tutorials, with
``Allrun`` and ``Allclean``) plus three generated files:

* ``system/sceneValues``: every number of the scene, as dictionary entries that the other
  dictionaries pull in with ``#include "$FOAM_CASE/system/sceneValues"`` and ``$name``;
* ``system/granularStressCode``: the C++ of the granular stress (``foamcase/granularStress``)
  as the ``codeInclude``/``codeAddSup``/``codeCorrect`` entries of the coded fvOption, pulled
  into ``system/fvOptions`` by ``#include``. Its text, and so OpenFOAM's code hash and the
  compiled library, is the same for every scene;
* ``scene.toml`` and ``fricoll-case.json``: what made the case.

Every value is a number formatted here (finite, within OpenFOAM's range, else an error naming
the entry) or a word from a fixed vocabulary, never text taken from the scene.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from fricoll import __version__
from fricoll.base.errors import FricollError
from fricoll.base.resources import foamcase_dir
from fricoll.core.numerics import (
    discharge_tolerance,
    residual_tolerance,
    shear_rate_floor,
    viscosity_cap,
)
from fricoll.core.reference import Reference, graded_faces, reference
from fricoll.core.scene import VISCOUS_CLOSURES, Scene, scene_to_toml

CODE_NAME = "fricollGranularStress"
COLUMN_WIDTH = 1.0  # m, along-slope length and width of the 1-D column
VALUES_FILE = "system/sceneValues"
CODE_FILE = "system/granularStressCode"
_CLOSURE_WORDS = {
    "frictional-collisional": "frictionalCollisional",
    "mu-i": "muI",
    "newtonian": "newtonian",
    "bingham": "bingham",
}
#: magnitudes OpenFOAM reads back as the same double (strtod range with margin; VSMALL 1e-300)
FOAM_NUMBER_RANGE = (1e-290, 1e290)
_BANNER = r"""/*--------------------------------*- C++ -*----------------------------------*\
| =========                 |                                                 |
| \\      /  F ield         | OpenFOAM: The Open Source CFD Toolbox           |
|  \\    /   O peration     | Version:  v1912                                 |
|   \\  /    A nd           | Website:  www.openfoam.com                      |
|    \\/     M anipulation  |                                                 |
\*---------------------------------------------------------------------------*/
"""
_SEPARATOR = "// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //\n"


def foam_header(obj: str, cls: str = "dictionary", location: str | None = None) -> str:
    """The banner and ``FoamFile`` header of OpenFOAM's tutorials, for a generated file."""
    loc = f'    location    "{location}";\n' if location else ""
    return (
        f"{_BANNER}FoamFile\n{{\n    version     2.0;\n    format      ascii;\n"
        f"    class       {cls};\n{loc}    object      {obj};\n}}\n{_SEPARATOR}"
    )


_FOOTER = "// ************************************************************************* //\n"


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

    def dictionary(self) -> str:
        """``system/granularStressCode``: the code entries, the C++ inlined unchanged."""
        blocks = []
        for key, text in (
            ("codeInclude", self.include),
            ("codeAddSup", self.add_sup),
            ("codeCorrect", self.correct),
            ("codeConstrain", ""),
        ):
            body = text.rstrip("\n")
            blocks.append(f"{key}\n#{{\n{body}\n#}};\n" if body else f"{key}\n#{{\n#}};\n")
        return (
            foam_header("granularStressCode")
            + "// The C++ of fricoll's granular stress (foamcase/granularStress/ in fricoll),\n"
            "// identical for every scene. #include'd by system/fvOptions.\n\n"
            + "\n".join(blocks)
            + "\n"
            + _FOOTER
        )


def coded_source() -> CodedSource:
    d = foamcase_dir() / "granularStress"
    return CodedSource(
        include=(d / "granularStressLaw.H").read_text(),
        add_sup=(d / "granularStressAddSup.C").read_text(),
        correct=(d / "granularStressCorrect.C").read_text(),
    )


def _num(key: str, x: float) -> str:
    """``x`` as OpenFOAM reads it back exactly; an error naming ``key`` when it cannot be."""
    x = float(x)
    lo, hi = FOAM_NUMBER_RANGE
    if not math.isfinite(x) or (x != 0.0 and not lo <= abs(x) <= hi):
        raise FricollError(
            f"case entry {key} = {x!r} is outside what an OpenFOAM dictionary holds "
            f"(finite, 0 or {lo:g} <= |x| <= {hi:g}): check the scene keys it is made from"
        )
    return repr(x)


def initial_field(scene: Scene, ref: Reference) -> str:
    """``internalField`` of 0/U for the scene's ``[solver] initial``."""
    mode = scene.solver.initial
    if mode == "rest":
        return "uniform (0 0 0)"
    faces = graded_faces(scene.channel.depth, scene.mesh.cells, scene.mesh.grading)
    u = ref.cell_means(faces) * (2.0 if mode == "twice-theory" else 1.0)
    body = "\n".join(f"({_num('initialVelocity', v)} 0 0)" for v in u)
    return f"nonuniform List<vector>\n{len(u)}\n(\n{body}\n)"


def granular_numbers(
    scene: Scene, slope: float, shear_rate_floor: float, viscosity_cap: float
) -> dict[str, float]:
    """The sceneValues entries the coded granular stress reads in every case kind: the
    mixture, the closures' constants, the slope [deg] and the regularisation [SI]."""
    m, mod = scene.material, scene.model
    viscous = mod.closure in VISCOUS_CLOSURES
    return {
        "mixtureDensity": m.mixture_density,
        # the verification closures' viscosity is the whole stress: no fluid viscosity
        "fluidKinematicViscosity": 0.0 if viscous else m.fluid_viscosity / m.mixture_density,
        "buoyantDensity": m.buoyant_density,
        "particleDensity": m.particle_density,
        "particleDiameter": m.particle_diameter,
        "gravity": scene.channel.gravity,
        "slope": slope,
        "frictionCoefficient": scene.friction_coefficient,
        "collisionalCoefficient": 1.0 / mod.A**2,
        "muS": mod.mu_s,
        "mu2": mod.mu_2,
        "I0": mod.I_0,
        "closureViscosity": mod.viscosity if viscous and mod.viscosity is not None else 0.0,
        # set only for bingham (the scene refuses it for any other closure)
        "yieldStress": mod.yield_stress if mod.yield_stress is not None else 0.0,
        "shearRateFloor": shear_rate_floor,
        "viscosityCap": viscosity_cap,
    }


def case_values(scene: Scene, ref: Reference | None = None) -> dict[str, str]:
    """Every entry of ``system/sceneValues`` for ``scene``: OpenFOAM name -> text
    (``ref``: the scene's analytic reference, if the caller has it already)."""
    m, c, mod, s = scene.material, scene.channel, scene.model, scene.solver
    ref = ref or reference(scene)
    numbers = {
        "depth": c.depth,
        "columnWidth": COLUMN_WIDTH,
        "grading": scene.mesh.grading,
        "relaxation": s.relaxation,
        "residualTolerance": residual_tolerance(scene),
        "dischargeTolerance": discharge_tolerance(scene),
        "bedArea": COLUMN_WIDTH**2,
        "fluidViscosity": m.fluid_viscosity,
        **granular_numbers(scene, c.slope, shear_rate_floor(scene, ref), viscosity_cap(scene, ref)),
        "secantBlend": s.secant_blend or 0.0,
        "wallFriction": 0.0,
        "slipVelocityFloor": 0.0,
    }
    out = {k: _num(k, v) for k, v in numbers.items()}
    out["downslopeGravity"] = f"({_num('downslopeGravity', c.gravity * math.sin(c.theta))} 0 0)"
    out["cells"] = str(scene.mesh.cells)
    out["maxIterations"] = str(s.max_iterations)
    out["dischargeChecks"] = str(s.discharge_checks)
    out["closure"] = _CLOSURE_WORDS[mod.closure]
    out["linearization"] = s.linearization
    out["unidirectional"] = "yes" if s.unidirectional else "no"
    out["initialVelocity"] = initial_field(scene, ref)
    out["slidingPatches"] = "()"
    return out


_GROUPS = (
    ("Mesh: the 1-D column [m], cells across the depth, top/bed cell height", (
        "depth", "columnWidth", "cells", "grading")),
    ("Run control", (
        "maxIterations", "relaxation", "residualTolerance", "dischargeTolerance",
        "dischargeChecks", "bedArea")),
    ("Fluid and mixture [Pa s, kg/m^3, m^2/s]", (
        "fluidViscosity", "mixtureDensity", "fluidKinematicViscosity")),
    ("Granular stress (read by the coded source; see granularStressCode)", (
        "closure", "linearization", "secantBlend", "unidirectional", "buoyantDensity",
        "particleDensity",
        "particleDiameter", "gravity", "slope", "frictionCoefficient",
        "collisionalCoefficient", "muS", "mu2", "I0", "closureViscosity", "yieldStress",
        "shearRateFloor", "viscosityCap")),
    ("Smooth walls: Coulomb sliding patches, wall friction [-], slip-velocity floor [m/s]", (
        "slidingPatches", "wallFriction", "slipVelocityFloor")),
    ("Body force g sin(theta) down the slope [m/s^2]", ("downslopeGravity",)),
    ("Initial velocity [m/s] ([solver] initial)", ("initialVelocity",)),
)  # fmt: skip


def values_dictionary(
    scene: Scene,
    values: dict[str, str],
    extra_groups: Sequence[tuple[str, tuple[str, ...]]] = (),
    base_groups: Sequence[tuple[str, tuple[str, ...]]] | None = None,
) -> str:
    """Text of ``system/sceneValues`` (``extra_groups``: more titled groups of entries;
    ``base_groups``: the groups before them, the column's by default)."""
    lines = [
        foam_header("sceneValues"),
        f"// Numbers of the fricoll scene {scene.name} (scene.toml), SI units. The other",
        "// dictionaries read them with #include and $name; edit them here.",
        "",
    ]
    groups = (*(_GROUPS if base_groups is None else base_groups), *extra_groups)
    listed = [k for _, keys in groups for k in keys]
    assert sorted(listed) == sorted(values), "every value belongs to one group"
    for title, keys in groups:
        lines.append(f"// {title}")
        for k in keys:
            lines.append(f"{k:<24}{values[k]};")
        lines.append("")
    lines.append(_FOOTER.rstrip("\n"))
    return "\n".join(lines) + "\n"


def write_case(
    scene: Scene,
    case: Path,
    code: CodedSource | None = None,
    ref: Reference | None = None,
    values: dict[str, str] | None = None,
    extra_groups: Sequence[tuple[str, tuple[str, ...]]] = (),
    kind: str = "column",
    template: Path | None = None,
    base_groups: Sequence[tuple[str, tuple[str, ...]]] | None = None,
) -> Path:
    """Write ``scene`` as an OpenFOAM case in ``case`` (created; must not hold another case);
    ``code`` and ``ref`` (the C++ and the analytic reference) when the caller has them;
    ``values``/``extra_groups``: the sceneValues entries of another case kind (a section);
    ``template``: the case folder to start from (default ``foamcase/template``);
    ``base_groups``: the sceneValues groups of a case with no steady theory (a collapse,
    written without ``ref``: its ``fricoll-case.json`` has no theory numbers)."""
    code = code or coded_source()
    theory = base_groups is None
    if theory:
        ref = ref or reference(scene)
    values = values if values is not None else case_values(scene, ref)
    template = template or foamcase_dir() / "template"
    case.mkdir(parents=True, exist_ok=True)
    for src in sorted(template.rglob("*")):
        rel = src.relative_to(template)
        if src.is_file() and str(rel) != VALUES_FILE:
            dst = case / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            if src.stat().st_mode & 0o111:
                dst.chmod(0o755)
    (case / VALUES_FILE).write_text(values_dictionary(scene, values, extra_groups, base_groups))
    (case / CODE_FILE).write_text(code.dictionary())
    (case / "scene.toml").write_text(scene_to_toml(scene))
    meta = {
        "fricoll_version": __version__,
        "scene": scene.name,
        "kind": kind,
        "closure": scene.model.closure,
        "code_name": CODE_NAME,
        "code_sha1": code.sha1,
        **(
            {
                "theory_discharge_m2_s": ref.discharge,
                "theory_bed_shear_stress_Pa": ref.bed_shear_stress,
                "column_width_m": COLUMN_WIDTH,
            }
            if theory and ref is not None
            else {}
        ),
        "environment": (
            "source /opt/fricoll/OpenFOAM-v1912/etc/bashrc WM_MPLIB=SYSTEMOPENMPI "
            "WM_LABEL_SIZE=32 WM_COMPILER=Gcc WM_PRECISION_OPTION=DP"
        ),
        "rerun": "./Allclean && ./Allrun (as an ordinary user, in that environment)",
    }
    (case / "fricoll-case.json").write_text(json.dumps(meta, indent=2) + "\n")
    (case / "case.foam").touch()
    return case

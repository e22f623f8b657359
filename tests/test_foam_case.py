"""Case writer: golden case, C++ identical across scenes, no scene text in generated files."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fricoll.core.reference import graded_faces
from fricoll.core.scene import default_scene, load_scene, parse_scene
from fricoll.foam.case import coded_source, write_case
from fricoll.foam.fields import face_heights, read_vector_field

GOLDEN = Path(__file__).parent / "golden" / "glass-beads-water"
SCENES = Path(__file__).resolve().parents[1] / "scenes"


def _files(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): p.read_text() for p in sorted(root.rglob("*")) if p.is_file()}


def test_default_scene_matches_golden_case(tmp_path: Path) -> None:
    fresh = _files(write_case(default_scene(), tmp_path / "case"))
    golden = _files(GOLDEN)
    assert sorted(fresh) == sorted(golden)
    for name, text in golden.items():
        assert fresh[name] == text, (
            f"{name} differs from the golden case (scripts/update-golden.py)"
        )


def _coded_entries(case: Path) -> str:
    text = (case / "system" / "fvOptions").read_text()
    blocks = re.findall(r"(code\w+)\s*#\{(.*?)#\}", text, flags=re.S)
    assert {b[0] for b in blocks} == {"codeInclude", "codeAddSup", "codeCorrect", "codeConstrain"}
    return "\n".join(f"{k}:{v}" for k, v in blocks)


def test_cpp_text_identical_across_scenes(tmp_path: Path) -> None:
    a = write_case(default_scene(), tmp_path / "a")
    b = write_case(load_scene(SCENES / "debris-flow.toml"), tmp_path / "b")
    assert (a / "system" / "fvOptions").read_text() != (b / "system" / "fvOptions").read_text()
    assert _coded_entries(a) == _coded_entries(b)
    code = coded_source()
    assert code.include.strip() in _coded_entries(a)
    assert "$" not in code.include + code.add_sup + code.correct  # OpenFOAM would expand it


def test_scene_numbers_reach_the_dictionary(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "dry-sand-chute.toml")
    text = (write_case(scene, tmp_path / "c") / "system" / "fvOptions").read_text()
    assert re.search(r"particleDensity\s+2650\.0;", text)
    assert re.search(r"slope\s+34\.0;", text)
    assert f"frictionCoefficient     {scene.friction_coefficient!r};" in text


def test_scene_saved_inside_case(tmp_path: Path) -> None:
    case = write_case(default_scene(), tmp_path / "c")
    again = load_scene(case / "scene.toml")
    assert again.to_dict() == default_scene().to_dict()


def test_scene_name_cannot_inject(tmp_path: Path) -> None:
    data = {"name": 'x; #include "/etc/passwd"', "material": {}, "channel": {}}
    with pytest.raises(ValueError, match="name"):
        parse_scene(data, "inject.toml")


def test_initial_field_from_theory(tmp_path: Path) -> None:
    scene = default_scene().replace(solver={"initial": "theory"}, mesh={"cells": 20})
    case = write_case(scene, tmp_path / "c")
    u = read_vector_field(case / "0" / "U")
    assert u.shape == (20, 3)
    assert np.all(u[:, 0] > 0) and np.all(np.diff(u[:, 0]) > 0)
    assert np.all(u[:, 1:] == 0)


def test_graded_faces_geometric() -> None:
    f = graded_faces(2.0, 10, 0.25)
    d = np.diff(f)
    assert f[0] == 0 and f[-1] == pytest.approx(2.0)
    assert d[-1] / d[0] == pytest.approx(0.25)
    assert np.allclose(d[1:] / d[:-1], d[1] / d[0])


SAMPLES = Path(__file__).parent / "samples"


def test_reader_on_committed_solver_output() -> None:
    """Fields and points written by OpenFOAM v1912 (a 20-cell run, committed)."""
    u = read_vector_field(SAMPLES / "column20" / "U")
    faces = face_heights(SAMPLES / "column20")
    assert u.shape == (20, 3)
    assert faces.size == 21 and faces[0] == 0.0 and faces[-1] == pytest.approx(0.1)
    assert np.all(np.diff(u[:, 0]) > 0)


def test_generated_dictionaries_parse_with_pyfoam(tmp_path: Path) -> None:
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    scene = load_scene(SCENES / "debris-flow.toml")
    case = write_case(scene, tmp_path / "c")
    opts = ParsedParameterFile(str(case / "system" / "fvOptions"))["granularStress"]
    assert opts["type"] == "vectorCodedSource"
    assert opts["particleDiameter"] == pytest.approx(scene.material.particle_diameter)
    assert opts["slope"] == pytest.approx(scene.channel.slope)
    assert opts["collisionalCoefficient"] == pytest.approx(1 / scene.model.A**2)
    control = ParsedParameterFile(str(case / "system" / "controlDict"))
    assert control["endTime"] == scene.solver.max_iterations
    mesh = ParsedParameterFile(str(case / "system" / "blockMeshDict"))
    assert mesh["H"] == pytest.approx(scene.channel.depth)

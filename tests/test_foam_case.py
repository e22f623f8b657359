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
    text = (case / "system" / "granularStressCode").read_text()
    blocks = re.findall(r"(code\w+)\s*#\{(.*?)#\}", text, flags=re.S)
    assert {b[0] for b in blocks} == {"codeInclude", "codeAddSup", "codeCorrect", "codeConstrain"}
    return "\n".join(f"{k}:{v}" for k, v in blocks)


def test_cpp_text_identical_across_scenes(tmp_path: Path) -> None:
    a = write_case(default_scene(), tmp_path / "a")
    b = write_case(load_scene(SCENES / "debris-flow.toml"), tmp_path / "b")
    values = "system/sceneValues"
    assert (a / values).read_text() != (b / values).read_text()
    assert _coded_entries(a) == _coded_entries(b)
    for name in ("system/fvOptions", "system/granularStressCode", "system/controlDict"):
        assert (a / name).read_text() == (b / name).read_text(), name
    code = coded_source()
    assert code.include.strip() in _coded_entries(a)
    assert "$" not in code.include + code.add_sup + code.correct  # OpenFOAM would expand it
    assert '#include "granularStressCode"' in (a / "system" / "fvOptions").read_text()


def _values(case: Path) -> dict:
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    return dict(ParsedParameterFile(str(case / "system" / "sceneValues")).content)


def test_scene_numbers_reach_the_dictionary(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "dry-sand-chute.toml")
    case = write_case(scene, tmp_path / "c")
    text = (case / "system" / "sceneValues").read_text()
    assert re.search(r"^particleDensity\s+2650\.0;$", text, flags=re.M)
    assert re.search(r"^slope\s+34\.0;$", text, flags=re.M)
    assert re.search(rf"^frictionCoefficient\s+{scene.friction_coefficient!r};$", text, re.M)


def test_template_is_a_case_of_the_default_scene(tmp_path: Path) -> None:
    """The template's own sceneValues are the default scene's: the template runs as it is."""
    from fricoll.base.resources import foamcase_dir

    case = write_case(default_scene(), tmp_path / "c")
    template = foamcase_dir() / "template"
    assert (template / "system" / "sceneValues").read_text() == (
        case / "system" / "sceneValues"
    ).read_text()
    for p in sorted(template.rglob("*")):
        if p.is_file() and p.name not in ("Allrun", "Allclean"):
            text = p.read_text()
            assert text.startswith("/*---"), p  # the tutorials' banner
            assert "FoamFile" in text and "{{" not in text, p
    assert (template / "Allrun").stat().st_mode & 0o111
    assert (case / "Allrun").stat().st_mode & 0o111


def test_every_macro_is_defined(tmp_path: Path) -> None:
    case = write_case(default_scene(), tmp_path / "c")
    defined = set(_values(case))
    for p in sorted(case.rglob("*")):
        if p.is_file() and p.parent.name in ("system", "constant", "0"):
            text = re.sub(r"#\{.*?#\}", "", p.read_text(), flags=re.S)
            text = re.sub(r"//[^\n]*", "", text)
            used = set(re.findall(r"\$(\w+)", text)) - {"FOAM_CASE", "L", "H"}
            assert used <= defined, (p, used - defined)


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
    assert "$initialVelocity" in (case / "0" / "U").read_text()
    values = (case / "system" / "sceneValues").read_text()
    field = tmp_path / "U"  # the entry as a field file, for the reader
    field.write_text(re.sub(r"^initialVelocity\s", "internalField ", values, flags=re.M))
    u = read_vector_field(field)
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
    values = _values(case)
    assert values["particleDiameter"] == pytest.approx(scene.material.particle_diameter)
    assert values["slope"] == pytest.approx(scene.channel.slope)
    assert values["collisionalCoefficient"] == pytest.approx(1 / scene.model.A**2)
    assert values["maxIterations"] == scene.solver.max_iterations
    assert values["cells"] == scene.mesh.cells
    opts = ParsedParameterFile(str(case / "system" / "fvOptions"))["granularStress"]
    assert opts["type"] == "vectorCodedSource"
    assert opts["particleDiameter"] == "$particleDiameter"


def test_reader_binary_equals_ascii_bit_for_bit() -> None:
    """The same OpenFOAM v1912 fields (640-cell column), written ascii and by
    foamFormatConvert in binary (committed): the reader returns identical float64 values."""
    from fricoll.foam.fields import read_field

    base = SAMPLES / "column640"
    for name, shape in (("U", (640, 3)), ("nuGranular", (640,))):
        a, b = read_field(base / "ascii" / name), read_field(base / "binary" / name)
        assert a.shape == shape
        assert np.array_equal(a, b)
    assert np.all(read_field(base / "binary" / "nuGranular") > 0)


def test_progress_follows_the_convergence_criterion(monkeypatch: pytest.MonkeyPatch) -> None:
    """The bar's length is decades of discharge change down to the tolerance plus the steady
    checks, not the iteration limit; the monitor counts steady iterations as the C++ does."""
    import io

    from fricoll.foam.column import ConvergenceBar, SimpleMonitor

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr("sys.stderr", Tty())
    bar = ConvergenceBar(1e-11, 3, "test")
    assert bar.bar is not None and bar.bar.total == 14  # 11 decades + 3 checks
    mon = SimpleMonitor(q_theory=5e-3, tolerance=1e-11, bar=bar)
    changes = [1.0, 1e-1, 1e-3, 1e-6, 1e-12, 1e-13, 1e-12]
    for i, c in enumerate(changes):
        assert mon(f"fricoll: discharge {5e-3 * (1 + c)!r} relative change {c!r}") is None
        if i == 2:
            assert bar.bar.n == pytest.approx(3.0)
    assert mon._steady == 3 and bar.bar.n == pytest.approx(14.0)
    assert mon("fricoll: discharge 1e+30 relative change 1.0") is not None  # blow-up stops it
    assert mon("fricoll: discharge nan relative change nan") is not None
    bar.close()


def test_verification_closures_reach_the_dictionary(tmp_path: Path) -> None:
    """newtonian/bingham: same C++ and fvOptions, their values in sceneValues, no fluid nu."""
    d = default_scene().to_dict()
    d["model"] = {"closure": "bingham", "viscosity": 2.5, "yield_stress": 3.0}
    bingham = write_case(parse_scene(d), tmp_path / "b")
    default = write_case(default_scene(), tmp_path / "d")
    assert _coded_entries(bingham) == _coded_entries(default)
    for name in ("system/fvOptions", "system/granularStressCode", "constant/transportProperties"):
        assert (bingham / name).read_text() == (default / name).read_text(), name
    v = _values(bingham)
    assert v["closure"] == "bingham" and v["closureViscosity"] == 2.5 and v["yieldStress"] == 3.0
    assert v["fluidKinematicViscosity"] == 0  # the closure's viscosity is the whole stress
    g = _values(default)
    assert g["closureViscosity"] == 0 and g["yieldStress"] == 0
    assert g["fluidKinematicViscosity"] > 0
    d["model"] = {"closure": "newtonian", "viscosity": 2.5}
    v = _values(write_case(parse_scene(d), tmp_path / "n"))
    assert v["closure"] == "newtonian" and v["yieldStress"] == 0

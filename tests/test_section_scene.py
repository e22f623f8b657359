"""Cross-section scene keys: the loader's checks, defaults, and the 1-D scenes left unchanged."""

from __future__ import annotations

from pathlib import Path

import pytest

from fricoll.api import example_scenes, load_scene
from fricoll.base.errors import SceneError
from fricoll.core.scene import SECTION_MESH_DEFAULTS, parse_scene, scene_to_toml
from fricoll.core.section_scene import (
    SECTION_DISCHARGE_TOLERANCE,
    SECTION_SECANT_BLEND,
    uses_gmsh,
    wetted_section,
)
from fricoll.foam.case import case_values
from fricoll.foam.section import plan_section, section_values

BASE = "glass-beads-water"
GULLY = [[-1.0, 0.3], [-0.4, 0.05], [0.0, 0.0], [0.5, 0.08], [1.1, 0.35]]


def errors(values: dict[str, object]) -> str:
    with pytest.raises(SceneError) as exc:
        load_scene(BASE).with_values(values)
    return str(exc.value)


def test_a_width_makes_a_section_with_resolved_defaults() -> None:
    s = load_scene(BASE).with_values({"channel.width": 0.2})
    assert s.channel.is_section and s.channel.shape == "rectangular"
    assert s.channel.sidewall == "rough" and s.channel.wall_friction is None
    d = dict(s.defaults_used)
    for key in ("cells_across", "cells_depth", "grading_across", "grading_depth"):
        assert getattr(s.mesh, key) == SECTION_MESH_DEFAULTS[key] == d[f"mesh.{key}"]
    assert s.mesh.bed_cell_ratio is None  # blockMesh sections have no gmsh size ratio
    assert s.solver.linearization == "newton" and "solver.linearization" in d
    assert s.solver.secant_blend == SECTION_SECANT_BLEND == d["solver.secant_blend"]
    assert s.solver.discharge_tolerance == SECTION_DISCHARGE_TOLERANCE
    # a scene key given explicitly stays as given
    n = load_scene(BASE).with_values({"channel.width": 0.2, "solver.linearization": "picard"})
    assert n.solver.linearization == "picard" and n.solver.secant_blend is None
    assert "solver.linearization" not in dict(n.defaults_used)


def test_one_d_scenes_are_unchanged() -> None:
    """No section key appears in a 1-D scene, its case values or its scene.toml."""
    for name, path in example_scenes().items():
        s = load_scene(path)
        if s.channel.is_section or s.scenario.kind == "collapse":  # no 1-D column to write
            continue
        assert s.solver.linearization == "newton", name
        for key in ("width", "sidewall", "wall_friction", "shape", "bank_angle", "section"):
            assert getattr(s.channel, key) is None
            assert key not in scene_to_toml(s)
        for key in SECTION_MESH_DEFAULTS:
            assert getattr(s.mesh, key) is None
        v = case_values(s)
        assert v["slidingPatches"] == "()" and float(v["wallFriction"]) == 0.0


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ({"channel.width": 0.0}, r"\[channel\] width = 0.0: allowed \[1e-05, 10000\] m"),
        ({"channel.width": -0.3}, r"width = -0.3: allowed \[1e-05"),
        ({"channel.sidewall": "smooth"}, r"sidewall = 'smooth': allowed only in a cross-section"),
        (
            {"channel.width": 0.2, "channel.sidewall": "smooth"},
            r"wall_friction: missing \(required for sidewall = 'smooth'",
        ),
        (
            {"channel.width": 0.2, "channel.wall_friction": 0.3},
            r"wall_friction = 0.3: allowed only with sidewall = 'smooth' \(sidewall = 'rough' is",
        ),
        (
            {"channel.width": 0.2, "channel.sidewall": "glass"},
            r"sidewall = 'glass': allowed rough \| smooth \| frictionless",
        ),
        (
            {"channel.width": 0.2, "channel.shape": "trapezoidal"},
            r"bank_angle: missing \(required for shape = 'trapezoidal'",
        ),
        (
            {"channel.width": 0.2, "channel.shape": "trapezoidal", "channel.bank_angle": 0.0},
            r"bank_angle = 0.0: allowed \(0, 90\] deg",
        ),
        (
            {"channel.width": 0.2, "channel.shape": "trapezoidal", "channel.bank_angle": 95.0},
            r"bank_angle = 95.0: allowed \(0, 90\] deg",
        ),
        (
            {"channel.width": 0.2, "channel.bank_angle": 60.0},
            r"bank_angle = 60.0: allowed only with shape = 'trapezoidal'",
        ),
        (
            {"channel.shape": "surveyed", "channel.section": [[0, 1], [1, 0]]},
            r"section = \[\[0, 1\], \[1, 0\]\]: allowed a list of 3 to 10000 \[z, y\] pairs",
        ),
        (
            {"channel.shape": "surveyed", "channel.section": [[0, 1], [2, 0], [1, 0], [3, 1]]},
            r"segments .* intersect: allowed a bed line that does not cross itself",
        ),
        (
            {"channel.shape": "surveyed", "channel.section": [[0, 0.05], [1, 0], [2, 1]]},
            r"first point \[0.0, 0.05\] is at y = 0.05 m, below the free surface at y = 0.1 m",
        ),
        (
            {"channel.shape": "surveyed", "channel.section": [[0, 1], ["a", 0], [2, 1]]},
            r"section = .*: allowed a list of 3 to 10000 \[z, y\] pairs of finite numbers",
        ),
        (
            {"channel.shape": "surveyed"},
            r"section: missing \(required for shape = 'surveyed'",
        ),
        (
            {"channel.shape": "surveyed", "channel.section": GULLY, "channel.width": 2.0},
            r"width = 2.0: allowed no width with shape = 'surveyed'",
        ),
        ({"mesh.cells_across": 10}, r"cells_across = 10: allowed only in a cross-section"),
        (
            {"channel.width": 0.2, "mesh.bed_cell_ratio": 0.5},
            r"bed_cell_ratio = 0.5: allowed \[mesh\] cells_across, .* \(this section is meshed "
            r"by blockMesh",
        ),
        (
            {"channel.width": 0.2, "solver.linearization": "picard", "solver.secant_blend": 0.2},
            r"secant_blend = 0.2: allowed 0 or no key with linearization = 'picard'",
        ),
        (
            {"channel.width": 0.2, "solver.initial": "theory"},
            r"initial = 'theory': allowed 'rest' in a cross-section",
        ),
    ],
)
def test_bad_section_input_names_key_value_range_and_reason(
    values: dict[str, object], expected: str
) -> None:
    import re

    message = errors(values)
    assert re.search(expected, message), message
    assert "glass-beads-water.toml" in message  # the file


def test_surveyed_section_keys_round_trip_through_scene_toml(tmp_path: Path) -> None:
    s = load_scene(BASE).with_values(
        {"channel.shape": "surveyed", "channel.section": GULLY, "channel.depth": 0.3}
    )
    assert s.channel.section == tuple((float(z), float(y)) for z, y in GULLY)
    assert uses_gmsh("surveyed", None)
    assert s.mesh.cells_depth == SECTION_MESH_DEFAULTS["cells_depth"]
    again = tmp_path / "again.toml"
    again.write_text(scene_to_toml(s))
    t = load_scene(again)
    assert t.channel == s.channel and t.mesh == s.mesh
    # and a surveyed scene changes like any other (to_dict gives TOML's lists)
    u = t.with_values({"mesh.bed_cell_ratio": 0.25, "channel.depth": 0.25})
    assert u.channel.section == s.channel.section and u.mesh.bed_cell_ratio == 0.25
    assert load_scene("surveyed-gully").with_values({"channel.slope": 21.0}).channel.is_section
    w = wetted_section(t.channel)
    assert w.depth == 0.3 and min(w.polygon[:, 1]) == 0.0


def test_flat_trapezoids_are_meshed_by_gmsh_steep_ones_by_blockmesh() -> None:
    steep = load_scene(BASE).with_values(
        {"channel.width": 0.2, "channel.shape": "trapezoidal", "channel.bank_angle": 60.0}
    )
    flat = steep.with_values({"channel.bank_angle": 30.0})
    assert steep.mesh.cells_across is not None and steep.mesh.bed_cell_ratio is None
    assert flat.mesh.cells_across is None and flat.mesh.bed_cell_ratio is not None
    assert plan_section(steep).planar is None
    p = plan_section(flat)
    assert p.planar is not None and p.half  # the symmetric trapezoid: its half, by gmsh
    assert set(p.planar.boundary.values()) == {"bed", "walls", "surface", "symmetry"}


def test_section_case_values_follow_the_sidewall() -> None:
    from fricoll.core.reference import reference

    base = load_scene(BASE).with_values({"channel.width": 0.2})
    for wall, cond, sliding in (
        ("rough", "noSlip", "()"),
        ("frictionless", "slip", "()"),
        ("smooth", "slip", "(walls)"),
    ):
        extra = {"channel.wall_friction": 0.3} if wall == "smooth" else {}
        s = base.with_values({"channel.sidewall": wall, **extra})
        v = section_values(s, plan_section(s), reference(s))
        assert v["wallCondition"] == cond and v["slidingPatches"] == sliding
        assert (float(v["wallFriction"]) > 0) == (wall == "smooth")
        assert float(v["bedArea"]) == float(v["sectionLength"]) > 0


def test_shipped_section_scenes_load() -> None:
    shapes = {}
    for name in ("flume-rough-walls", "flume-smooth-walls", "surveyed-gully"):
        s = load_scene(name)
        assert s.channel.is_section and not s.warnings, name
        shapes[name] = (s.channel.shape, s.channel.sidewall)
    assert shapes == {
        "flume-rough-walls": ("rectangular", "rough"),
        "flume-smooth-walls": ("rectangular", "smooth"),
        "surveyed-gully": ("surveyed", "rough"),
    }


def test_parse_scene_rejects_sections_given_as_non_lists() -> None:
    data = {
        "name": "x",
        "material": {
            "particle_density": 2500.0,
            "fluid_density": 1000.0,
            "fluid_viscosity": 1e-3,
            "particle_diameter": 3e-3,
            "solid_fraction": 0.6,
            "friction_angle": 30.0,
        },
        "channel": {"slope": 25.0, "depth": 0.1, "shape": "surveyed", "section": "[[0,1]]"},
    }
    with pytest.raises(SceneError, match=r"section = '\[\[0,1\]\]': allowed a list"):
        parse_scene(data)

"""Cross-section meshes: blockMesh (rectangle, trapezoid) and gmsh (surveyed), judged by
checkMesh, with cell counts, areas and patch areas against hand-computed geometry."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fricoll.core.section_geometry import SectionError
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import read_points
from fricoll.foam.section_mesh import (
    BlockSection,
    PlanarMesh,
    SurveyedSection,
    build_mesh,
    extrude,
    mesh_values,
    surveyed_planar_mesh,
)

#: a rocky V-ish debris-flow gully surveyed left bank to right bank [m]: a steep left bank,
#: a narrow thalweg, a gentler right bank with a step
GULLY = (
    (-3.0, 2.0),
    (-2.2, 1.1),
    (-1.4, 0.6),
    (-0.6, 0.1),
    (0.0, 0.0),
    (0.5, 0.15),
    (1.2, 0.5),
    (1.9, 0.9),
    (2.5, 1.6),
    (3.1, 2.2),
)
GULLY_DEPTH = 1.0
GEOMETRY_RTOL = 1e-10  # sums of a few hundred face areas in double precision


def _wetted_by_sampling(
    points: tuple[tuple[float, float], ...], depth: float
) -> tuple[float, float]:
    """Area and wetted perimeter of a z-monotonic survey by fine sampling of the bed line
    (independent of the polygon clipping): error O(dz^2) for the area."""
    z, y = np.array(points).T
    level = y.min() + depth
    zs = np.linspace(z[0], z[-1], 400_001)
    ys = np.interp(zs, z, y)
    area = float(np.trapezoid(np.clip(level - ys, 0.0, None), zs))
    wet = (ys[:-1] < level) & (ys[1:] < level)
    perim = float(np.sum(np.hypot(np.diff(zs), np.diff(ys))[wet]))
    return area, perim


@pytest.mark.openfoam
def test_rectangle_half_with_grading(foam: FoamEnvironment, tmp_path: Path) -> None:
    mesh = BlockSection(
        "rectangular",
        0.2,
        0.1,
        cells_across=10,
        cells_depth=8,
        grading_across=0.5,
        grading_depth=0.25,
        length=0.01,
    )
    r = build_mesh(foam, mesh, tmp_path / "case")
    assert r.ok, r.check_log[-2000:]
    assert r.cells == 80
    assert r.area_m2 == pytest.approx(0.1 * 0.1, rel=GEOMETRY_RTOL)  # half width x depth
    L = 0.01
    lengths = {k: v / L for k, v in r.patch_areas_m2.items() if k not in ("upstream", "downstream")}
    assert lengths == pytest.approx(
        {"bed": 0.1, "walls": 0.1, "surface": 0.1, "symmetry": 0.1}, rel=GEOMETRY_RTOL
    )
    assert r.patch_areas_m2["upstream"] == pytest.approx(0.01, rel=GEOMETRY_RTOL)
    assert r.patch_areas_m2["downstream"] == pytest.approx(0.01, rel=GEOMETRY_RTOL)
    assert r.patch_types == {
        "bed": "wall",
        "walls": "wall",
        "surface": "patch",
        "symmetry": "symmetryPlane",
        "upstream": "cyclic",
        "downstream": "cyclic",
    }
    pts = read_points(tmp_path / "case")
    dz = np.diff(np.unique(np.round(pts[:, 2], 12)))
    dy = np.diff(np.unique(np.round(pts[:, 1], 12)))
    assert r.max_non_orthogonality_deg == pytest.approx(0.0, abs=1e-6)  # all right angles
    assert dz[-1] / dz[0] == pytest.approx(0.5, rel=1e-9)  # wall cell / centreline cell
    assert dy[-1] / dy[0] == pytest.approx(0.25, rel=1e-9)  # surface cell / bed cell


@pytest.mark.openfoam
def test_trapezoid_half(foam: FoamEnvironment, tmp_path: Path) -> None:
    mesh = BlockSection(
        "trapezoidal", 2.0, 1.0, bank_angle_deg=45.0, cells_across=12, cells_depth=10
    )
    r = build_mesh(foam, mesh, tmp_path / "case")
    assert r.ok, r.check_log[-2000:]
    assert r.cells == 120
    L = r.length_m
    assert math.sqrt(1.5 / 120) == pytest.approx(L)  # default: the mean cell size
    assert r.area_m2 == pytest.approx(1.5, rel=GEOMETRY_RTOL)  # (1 + 2) / 2 x 1
    assert r.patch_areas_m2["bed"] / L == pytest.approx(1.0, rel=GEOMETRY_RTOL)
    assert r.patch_areas_m2["walls"] / L == pytest.approx(math.sqrt(2.0), rel=GEOMETRY_RTOL)
    assert r.patch_areas_m2["surface"] / L == pytest.approx(2.0, rel=GEOMETRY_RTOL)
    assert r.patch_areas_m2["symmetry"] / L == pytest.approx(1.0, rel=GEOMETRY_RTOL)
    # horizontal layers against a 45 deg bank: faces at most 90 - 45 deg off orthogonal
    assert 0.0 < r.max_non_orthogonality_deg < 45.0


@pytest.mark.openfoam
def test_surveyed_gully(foam: FoamEnvironment, tmp_path: Path) -> None:
    mesh = SurveyedSection(GULLY, GULLY_DEPTH, cell_size=0.15, bed_cell_size=0.05)
    r = build_mesh(foam, mesh, tmp_path / "case")
    assert r.ok, r.check_log[-2000:]
    planar, half = surveyed_planar_mesh(mesh)
    assert not half
    assert r.cells == len(planar.elements) > 100
    area, perimeter = _wetted_by_sampling(GULLY, GULLY_DEPTH)
    L = 0.15
    assert r.length_m == pytest.approx(L)
    assert r.area_m2 == pytest.approx(area, rel=1e-8)
    assert r.patch_areas_m2["bed"] / L == pytest.approx(perimeter, rel=1e-4)
    # the surface at y = 1 meets the left bank between (-2.2, 1.1) and (-1.4, 0.6) at
    # z = -2.2 + 0.8 * 0.1 / 0.5 and the right bank between (1.9, 0.9) and (2.5, 1.6) at
    # z = 1.9 + 0.6 * 0.1 / 0.7
    width = (1.9 + 0.6 / 7.0) - (-2.2 + 0.8 / 5.0)
    assert r.patch_areas_m2["surface"] / L == pytest.approx(width, rel=GEOMETRY_RTOL)
    assert r.patch_areas_m2["upstream"] == pytest.approx(area, rel=1e-8)
    assert set(r.patch_types) == {"bed", "surface", "upstream", "downstream"}
    # quality of gmsh's smoothed, simply recombined mesh (measured 20 deg and 0.67): far from
    # OpenFOAM's limits (70 deg, 4), so no non-orthogonal correction is needed
    assert r.max_non_orthogonality_deg < 30.0
    assert r.max_skewness < 1.0
    assert r.patch_types["bed"] == "wall" and r.patch_types["upstream"] == "cyclic"


@pytest.mark.openfoam
def test_symmetric_survey_meshes_its_half(foam: FoamEnvironment, tmp_path: Path) -> None:
    v = ((-2.0, 2.0), (-0.5, 0.2), (0.0, 0.0), (0.5, 0.2), (2.0, 2.0))
    mesh = SurveyedSection(v, 1.0, cell_size=0.1, quads=False)
    r = build_mesh(foam, mesh, tmp_path / "case")
    assert r.ok, r.check_log[-2000:]
    # the half: from (0, 0) to (0.5, 0.2) to the surface crossing at z = 0.5 + 1.5 * 0.8 / 1.8
    zs = 0.5 + 1.5 * 0.8 / 1.8
    # shoelace of (0, 0), (0.5, 0.2), (zs, 1), (0, 1) by hand:
    half_area = 0.5 * abs(0.0 * 0.2 - 0.5 * 0.0 + 0.5 * 1.0 - zs * 0.2 + zs * 1.0 - 0.0 * 1.0)
    assert r.area_m2 == pytest.approx(half_area, rel=1e-10)
    assert r.patch_areas_m2["symmetry"] / r.length_m == pytest.approx(1.0, rel=1e-10)
    assert r.patch_types["symmetry"] == "symmetryPlane"


def test_mesh_values_for_scene_values() -> None:
    v = mesh_values(BlockSection("trapezoidal", 2.0, 1.0, bank_angle_deg=45.0, length=0.5))
    assert float(v["bedHalfWidth"]) == pytest.approx(1.0)
    assert float(v["surfaceHalfWidth"]) == pytest.approx(2.0)
    assert v["cellsAcross"] == "20" and float(v["sectionLength"]) == 0.5


def test_extrusion_pairs_the_cyclic_faces() -> None:
    planar, _ = surveyed_planar_mesh(SurveyedSection(GULLY, GULLY_DEPTH, cell_size=0.3))
    poly = extrude(planar, 0.2)
    patches = {name: (start, n) for name, start, n in poly.patches}
    (su, n), (sd, nd) = patches["upstream"], patches["downstream"]
    assert n == nd == poly.cells
    for i in range(n):
        up = poly.points[poly.faces[su + i]]
        down = poly.points[poly.faces[sd + i]]
        assert np.allclose(up[:, 0], 0.0) and np.allclose(down[:, 0], 0.2)
        assert np.allclose(up[0, 1:], down[0, 1:])  # point 0 matches, the rest reversed
        assert np.allclose(up[1:, 1:], down[:0:-1, 1:])
    pairs = list(zip(poly.owner[: len(poly.neighbour)], poly.neighbour, strict=True))
    assert pairs == sorted(pairs) and all(o < nb for o, nb in pairs)  # upper-triangular


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"cells_across": 0}, "cells_across = 0"),
        ({"grading_depth": -1.0}, "grading_depth = -1.0"),
        ({"width": 0.0}, "width = 0.0"),
        ({"shape": "round"}, "shape = 'round'"),
        ({"length": 0.0}, "length = 0.0"),
    ],
)
def test_bad_block_meshes_are_named(kwargs: dict[str, object], needle: str) -> None:
    args: dict[str, object] = {"shape": "rectangular", "width": 1.0, "depth": 0.5, **kwargs}
    with pytest.raises(SectionError) as info:
        BlockSection(**args)  # type: ignore[arg-type]
    assert any(needle in p for p in info.value.problems), info.value.problems


def test_bad_surveyed_mesh_sizes_are_named() -> None:
    with pytest.raises(SectionError, match=r"cell_size = 0\.0"):
        SurveyedSection(GULLY, GULLY_DEPTH, cell_size=0.0)
    with pytest.raises(SectionError, match="has 2 points"):
        SurveyedSection(((0.0, 1.0), (1.0, 1.0)), 0.5, cell_size=0.1)


def _meshio_extrusion(planar: PlanarMesh, length: float) -> Any:
    """The one-cell extrusion of ``planar`` as a meshio mesh with gmsh physical groups: wedges
    and hexahedra, the side faces of the boundary edges tagged by patch, the two end faces as
    ``upstream`` (x = 0) and ``downstream`` (x = length); built here, apart from ``extrude``."""
    import meshio

    nn = len(planar.nodes)
    pts = np.zeros((2 * nn, 3))
    pts[:, 1] = np.tile(planar.nodes[:, 1], 2)
    pts[:, 2] = np.tile(planar.nodes[:, 0], 2)
    pts[nn:, 0] = length
    names = sorted({*planar.boundary.values(), "upstream", "downstream"})
    tag = {name: k for k, name in enumerate(names, start=1)}
    volume_tag = len(names) + 1
    blocks: dict[tuple[str, int], list[list[int]]] = {}

    def add(kind: str, t: int, conn: list[int]) -> None:
        blocks.setdefault((kind, t), []).append(conn)

    for elem in planar.elements:
        e = list(elem)
        # counter-clockwise in (z, y) is clockwise seen from +x: reversed, the base's
        # right-hand normal points to the top layer at x = length, as gmsh orders cells
        base = e[::-1]
        add("wedge" if len(e) == 3 else "hexahedron", volume_tag, base + [i + nn for i in base])
        end = "triangle" if len(e) == 3 else "quad"
        add(end, tag["upstream"], e)
        add(end, tag["downstream"], [i + nn for i in e])
    for (a, b), patch in planar.boundary.items():
        add("quad", tag[patch], [a, b, b + nn, a + nn])
    cells = [(kind, np.array(conn)) for (kind, _), conn in blocks.items()]
    phys = [np.full(len(conn), t) for (_, t), conn in blocks.items()]
    field_data = {name: np.array([t, 2]) for name, t in tag.items()}
    field_data["section"] = np.array([volume_tag, 3])
    return meshio.Mesh(
        pts,
        cells,
        cell_data={"gmsh:physical": phys, "gmsh:geometrical": phys},
        field_data=field_data,
    )


@pytest.mark.openfoam
def test_our_polymesh_writer_agrees_with_gmshToFoam(foam: FoamEnvironment, tmp_path: Path) -> None:
    """The surveyed mesh written by fricoll against the same extrusion brought in through
    meshio (gmsh 2.2 file) and OpenFOAM's own converter gmshToFoam: the same cells, volume and
    patch areas (checkMesh and the polyMesh files of both)."""
    import meshio

    from fricoll.foam.runner import run_app
    from fricoll.foam.section_mesh import read_mesh_report, write_mesh_case

    mesh = SurveyedSection(GULLY, GULLY_DEPTH, cell_size=0.3, bed_cell_size=0.1)
    ours = build_mesh(foam, mesh, tmp_path / "ours")
    planar, _half = surveyed_planar_mesh(mesh)
    work = foam.new_work_case("gmshToFoam")
    case = work if work is not None else tmp_path / "converted"
    try:
        write_mesh_case(case, mesh)  # controlDict, schemes, solution (and our polyMesh)
        shutil.rmtree(case / "constant" / "polyMesh")
        msh = case / "section.msh"
        meshio.write(msh, _meshio_extrusion(planar, mesh.slope_length()), "gmsh22", binary=False)
        foam.hand_over(case)
        run_app(foam, "gmshToFoam", case, args=(str(msh),))
        run_app(foam, "checkMesh", case, args=("-constant",))
        dest = tmp_path / "converted"
        if work is not None:
            foam.retrieve(case, dest, None)
        theirs = read_mesh_report(dest)
    finally:
        if work is not None:
            foam.discard(work)
    assert ours.ok and theirs.ok, theirs.check_log[-2000:]
    assert theirs.cells == ours.cells == len(planar.elements)
    assert theirs.volume_m3 == pytest.approx(ours.volume_m3, rel=GEOMETRY_RTOL)
    for patch in ("bed", "surface", "upstream", "downstream"):
        assert theirs.patch_faces[patch] == ours.patch_faces[patch], patch
        assert theirs.patch_areas_m2[patch] == pytest.approx(
            ours.patch_areas_m2[patch], rel=GEOMETRY_RTOL
        ), patch

"""The section figure (fricoll.post.section_figure), drawn off-screen from finished cases.

No OpenFOAM run: ``samples/section40`` is a finished case (40 x 40 cells of the half rectangle
z >= 0, width 0.2 m, depth 0.1 m, rough walls: ``constant/polyMesh``, ``system/controlDict``,
``case.foam`` and the fields ``U``, ``shearRate``, ``nuGranular`` of its last time, 438), and
an irregular section of gmsh triangles is built in the test with made-up fields.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import fricoll
from fricoll.core.section_geometry import surveyed
from fricoll.foam.fields import latest_time, read_field, read_vector_field
from fricoll.foam.section_mesh import extrude, mesh_polygon, write_poly_mesh
from fricoll.post.section_figure import RIGID_COLOR, WIDTH_PX, plot_section, velocity_bands

SAMPLE = Path(__file__).parent / "samples" / "section40"
SUMMARY = {
    "half_section": True,
    "discharge_foam_m3_s": 7.0e-4,
    "discharge_rel_error": -4.5e-3,
    "wall_load_share": 0.335,
    "shape": "rectangular",
    "sidewall": "rough",
}

RED = (int(RIGID_COLOR[1:3], 16), int(RIGID_COLOR[3:5], 16), int(RIGID_COLOR[5:7], 16))


def _table(case: Path) -> dict[str, np.ndarray]:
    last = latest_time(case)
    u = read_vector_field(last / "U")[:, 0]
    gd = read_field(last / "shearRate").ravel()
    return {"u_foam_m_s": u, "u_reference_m_s": u, "shear_rate_1_s": gd}


def _draw(case: Path, out: Path, **summary: Any) -> np.ndarray:
    from PIL import Image

    scene = fricoll.load_scene("glass-beads-water").with_values({"channel.width": 0.2})
    plot_section(case, _table(case), {**SUMMARY, **summary}, scene, out)
    assert out.is_file() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(out) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def _plot_area(img: np.ndarray) -> tuple[slice, slice]:
    """Rows and columns of the section: the largest patch of coloured pixels (the isovels
    closed over), so neither the axes, the texts nor the colour bar below."""
    from scipy import ndimage

    chroma = img.max(axis=2) - img.min(axis=2)
    mask = ndimage.binary_closing(chroma > 40, structure=np.ones((7, 7)))
    labels, n = ndimage.label(mask)
    assert n >= 1, "no coloured area in the picture"
    biggest = 1 + int(np.argmax(ndimage.sum(mask, labels, range(1, n + 1))))
    rows, cols = ndimage.find_objects((labels == biggest).astype(int))[0]
    return rows, cols


def _mirror_mismatch(img: np.ndarray) -> float:
    """Fraction of the section's pixels that differ from their left-right mirror image."""
    rows, cols = _plot_area(img)
    area = img[rows, cols]
    diff = np.abs(area - area[:, ::-1]).max(axis=2)
    return float(np.mean(diff > 64))


def _near(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 40) -> np.ndarray:
    return np.abs(img - np.asarray(rgb)).max(axis=2) <= tol


@pytest.fixture(scope="module")
def mirrored(tmp_path_factory: pytest.TempPathFactory) -> np.ndarray:
    return _draw(SAMPLE, tmp_path_factory.mktemp("fig") / "section.png")


def test_sample_is_small() -> None:
    size = sum(p.stat().st_size for p in SAMPLE.rglob("*") if p.is_file())
    assert size < 1.5e6


def test_picture_of_the_mirrored_sample(mirrored: np.ndarray) -> None:
    img = mirrored
    # 1280 px for the 0.2 m of the whole width, so 640 px for the 0.1 m depth, plus margins
    assert img.shape == (1060, WIDTH_PX, 3)
    colours = np.unique((img[..., 0] << 16) | (img[..., 1] << 8) | img[..., 2])
    assert colours.size > 200, "a near blank picture"
    rows, cols = _plot_area(img)
    assert cols.stop - cols.start == pytest.approx(1280, abs=8), "the whole width, mirrored"
    assert rows.stop - rows.start == pytest.approx(640, abs=8)
    area = img[rows, cols]
    # viridis bands: the slowest (dark purple, most of the section) and, near the surface,
    # a band above 0.175 m/s (yellow-green)
    assert _near(area, (68, 1, 84)).mean() > 0.3
    assert _near(area[:40], (173, 220, 48), 50).any()
    # isovels: dark lines inside the section, away from its black outline
    inner = area[10:-10, 10:-10]
    assert (inner.max(axis=2) < 60).sum() > 3000
    # the rigid zones, red, in both lower corners (against the walls) and nowhere at the top
    red = _near(area, RED, 60)
    h, w = red.shape
    assert red[h // 2 :, : w // 8].sum() > 100 and red[h // 2 :, -w // 8 :].sum() > 100
    assert red[: h // 2].sum() == 0
    # the right half mirrors the left one (but for the isovel labels, on the right only, and
    # the hatching, slanted alike on both sides): 2 % of the pixels differ
    assert _mirror_mismatch(img) < 0.04


def test_unmirrored_half_is_not_symmetric(tmp_path: Path, mirrored: np.ndarray) -> None:
    img = _draw(SAMPLE, tmp_path / "half.png", half_section=False)
    assert img.shape == (130 + 720 + 290, WIDTH_PX, 3)  # the square half: 720 px high
    rows, cols = _plot_area(img)
    assert cols.stop - cols.start == pytest.approx(720, abs=8)
    assert rows.stop - rows.start == pytest.approx(720, abs=8)
    # the symmetry test above can fail: the half, fast at z = 0, slow at the wall, is not
    # (13 % of the pixels differ; most of the section is the slowest band, alike on both sides)
    assert _mirror_mismatch(img) > 0.08


def test_table_of_another_case_is_refused(tmp_path: Path) -> None:
    scene = fricoll.load_scene("glass-beads-water")
    with pytest.raises(ValueError, match="rows"):
        plot_section(SAMPLE, {"u_foam_m_s": np.zeros(10)}, SUMMARY, scene, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_full_section_marked_as_half_is_refused(tmp_path: Path) -> None:
    case, _ = _irregular_case(tmp_path / "case")
    scene = fricoll.load_scene("glass-beads-water")
    with pytest.raises(ValueError, match="half_section"):
        plot_section(case, {}, {**SUMMARY, "half_section": True}, scene, tmp_path / "x.png")


@pytest.mark.parametrize(
    "lo, hi", [(0.0, 0.2075), (0.0, 0.3), (0.013, 0.0871), (-0.2, 1.0), (0.0, 1.1e-4)]
)
def test_velocity_bands(lo: float, hi: float) -> None:
    low, high, step = velocity_bands(lo, hi)
    n = (high - low) / step
    assert abs(n - round(n)) < 1e-9 and 7 <= round(n) <= 11
    assert low <= lo and high >= hi and high - step < hi and low + step > lo
    mantissa = step / 10 ** math.floor(math.log10(step))
    assert min(abs(mantissa - m) for m in (1, 1.5, 2, 2.5, 3, 4, 5, 6, 8)) < 1e-9


# --- an irregular section: gmsh triangles, the whole section meshed, made-up fields --------


def _foam_field(cls: str, name: str, values: np.ndarray) -> str:
    vector = cls == "volVectorField"
    body = "\n".join(f"({float(v)!r} 0 0)" if vector else repr(float(v)) for v in values)
    kind = "vector" if vector else "scalar"
    return (
        f"FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class {cls};\n"
        f'    location "1";\n    object {name};\n}}\n'
        "dimensions [0 0 0 0 0 0 0];\n"
        f"internalField nonuniform List<{kind}>\n{len(values)}\n(\n{body}\n)\n;\n"
        'boundaryField\n{\n    ".*"\n    {\n        type calculated;\n    }\n}\n'
    )


def _irregular_case(case: Path) -> tuple[Path, float]:
    """A surveyed section (asymmetric, 1 m deep) of about 300 gmsh triangles; u grows with
    the distance d from the bed as 1 - (1 - d/d_max)^3, so the shear rate vanishes where d is
    largest: a nearly rigid plug under the surface."""
    wetted = surveyed(
        [(-3.0, 1.2), (-2.2, 0.6), (-1.5, 0.45), (-0.6, 0.0), (0.4, 0.1), (1.1, 0.5), (3.2, 1.2)],
        1.0,
    )
    poly = wetted.polygon
    planar = mesh_polygon(poly, ["bed"] * (len(poly) - 1) + ["surface"], 0.2, quads=False)
    write_poly_mesh(case, extrude(planar, 0.1))
    (case / "system").mkdir()
    (case / "system" / "controlDict").write_text(
        "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class dictionary;\n"
        "    object controlDict;\n}\napplication simpleFoam;\nstartTime 0;\nendTime 1;\n"
        "deltaT 1;\nwriteControl timeStep;\nwriteInterval 1;\n"
    )
    (case / "case.foam").write_text("")
    nodes = planar.nodes
    centres = np.array([nodes[list(e)].mean(axis=0) for e in planar.elements])
    d = np.full(len(centres), np.inf)
    for (a, b), patch in planar.boundary.items():
        if patch != "bed":
            continue
        pa, ab = nodes[a], nodes[b] - nodes[a]
        t = np.clip((centres - pa) @ ab / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(centres - pa - t[:, None] * ab).T))
    s = d / d.max()
    last = case / "1"
    last.mkdir()
    (last / "U").write_text(_foam_field("volVectorField", "U", 0.3 * (1 - (1 - s) ** 3)))
    gd = 0.9 / d.max() * (1 - s) ** 2
    (last / "shearRate").write_text(_foam_field("volScalarField", "shearRate", gd))
    return case, wetted.surface_width / wetted.depth


def test_irregular_section(tmp_path: Path) -> None:
    case, aspect = _irregular_case(tmp_path / "case")
    img = _draw(case, tmp_path / "surveyed.png", half_section=False, shape="surveyed")
    assert img.shape[1] == WIDTH_PX
    rows, cols = _plot_area(img)
    # equal aspect: as wide as the free surface, as high as the depth
    assert (cols.stop - cols.start) / (rows.stop - rows.start) == pytest.approx(aspect, rel=0.02)
    area = img[rows, cols]
    red = _near(area, RED, 60)
    h = red.shape[0]
    assert red.sum() > 100, "the plug under the surface is outlined"
    assert red[: h // 2].sum() > 0.9 * red.sum()  # under the surface, not at the bed
    assert _mirror_mismatch(img) > 0.05  # drawn as it is, not mirrored

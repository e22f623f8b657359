"""The section figure: the downslope velocity u(z, y) of an OpenFOAM channel cross-section.

``plot_section`` draws, off-screen with pyvista (VTK), the picture of a section a hydraulics
paper prints: the whole section seen down the slope (a camera looking along +x, parallel
projection, z across to the right, y up), a half-section case (``summary["half_section"]``)
mirrored about its symmetry plane z = 0 (marked by a dash-dot line);

* u [m/s] as colour bands (viridis) and isovels (contours of u) at the band edges, a round
  step apart (7 to 11 bands, as near 9 as can be), labelled on the right half and at the
  band edges of the colour bar;
* the nearly rigid zones: where the shear rate is below ``RIGID_FRACTION`` (1 %) of the bed
  value, outlined in red (the contour of shear rate / bed value at ``RIGID_FRACTION``, the
  ratio interpolated to the points in log, as it spans decades across the outline) and
  hatched. The bed value is the largest shear rate of the cells touching the ``bed`` patch
  (the bed's own shear rate, rather than a percentile of all cells, which would follow the
  free surface, where the frictional-collisional closure puts its largest shear rates); a
  case without a ``bed`` patch takes the 99th percentile of all cells. The legend says how
  many cells of the case are below the threshold;
* the wetted perimeter and free surface as a black outline, equal aspect, axes in metres
  (z across, y above the lowest bed point), a title with the scene, the shape and sidewalls,
  the discharge against the in-process reference and the wall share of the load.

The mesh and the cell fields ``U`` and ``shearRate`` come from the case at its last time
(``pyvista.OpenFOAMReader``), sliced at mid-length of the one-cell-thick mesh; the isovels are
contours of the cell field interpolated to the mesh points (``cell_data_to_point_data``), on
the mesh cut into linear triangles so that the colour bands and the contours are of the same
interpolant. Drawn off-screen through EGL (no X server needed), supersampled (SSAA): on a
2-core machine with Mesa's software OpenGL a picture takes 0.7 to 1.1 s for 400 to 20 000
cells, plus about 1.3 s for the first one of a process (importing pyvista's plotting, which
imports matplotlib, and VTK).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.core.scene import Scene

RIGID_FRACTION = 0.01  #: nearly rigid: shear rate below this fraction of the bed value
RIGID_COLOR = "#e8112d"  #: outline of the nearly rigid zones
_ISOVEL_COLOR = "#1a1a1a"
_SYMMETRY_COLOR = "#595959"
BED_PERCENTILE = 99.0  #: bed value of a case without a ``bed`` patch (percentile of cells)
WIDTH_PX = 1600  #: width of the PNG [px]
_PLOT_W, _PLOT_H = 1280, 720  #: largest plotted area of the section [px]
_LEFT, _RIGHT, _TOP, _BOTTOM = 170, 150, 130, 290  #: margins around it [px]
_FONT = 22  #: tick labels, axis titles [px]
_GAP = 14  #: axes offset from the section [px]
_MIN_BAND = 260  #: height kept for a flat section, its axis title and labels [px]
_HATCH = 9  #: spacing of the hatching of the rigid zones [px]
_TINY = 1e-30  #: ratio floor before its logarithm
_SSAA = math.sqrt(5.0)  #: vtkSSAAPass draws at sqrt(5) times the window size: line widths x it


def _pyvista() -> Any:
    # off-screen VTK without an X server (EGL), and no Mesa shader cache in the home folder
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
    import pyvista

    return pyvista


def preload() -> None:
    """Import pyvista and VTK now (e.g. in a thread while the solver runs): the first picture
    of a process then does not pay for them."""
    pv = _pyvista()
    _ = pv.Plotter  # the plotting module (and the matplotlib it pulls in) loads lazily


def nice_step(span: float, target: int) -> float:
    """A round step (1, 2, 2.5 or 5 times a power of ten) cutting ``span`` into about
    ``target`` parts."""
    if not span > 0 or not math.isfinite(span):
        return 1.0
    best = (math.inf, 1.0)
    for k in range(math.floor(math.log10(span / target)) - 1, math.ceil(math.log10(span)) + 1):
        for m in (1.0, 2.0, 2.5, 5.0):
            step = m * 10.0**k
            best = min(best, (abs(math.log(span / step / target)), step))
    return best[1]


def velocity_bands(u_min: float, u_max: float) -> tuple[float, float, float]:
    """(low, high, step) of the colour bands: low and high multiples of a round step (1, 2,
    5, 2.5, 4, 3, 1.5, 6 or 8 times a power of ten, the first of these on a tie) covering
    [u_min, u_max] with 7 to 11 bands, as near 9 as can be."""
    span = u_max - u_min
    if not span > 0 or not math.isfinite(span):
        span = max(abs(u_max), 1e-12)
        return u_max - 0.5 * span, u_max + 0.5 * span, span
    best: tuple[int, int, float, float, float] | None = None
    k0 = math.floor(math.log10(span / 11))
    for rank, m in enumerate((1.0, 2.0, 5.0, 2.5, 4.0, 3.0, 1.5, 6.0, 8.0)):
        for k in (k0, k0 + 1):
            step = m * 10.0**k
            lo = math.floor(u_min / step + 1e-9) * step
            hi = math.ceil(u_max / step - 1e-9) * step
            n = round((hi - lo) / step)
            if 7 <= n <= 11:
                cand = (abs(n - 9), rank, step, lo, hi)
                best = cand if best is None or cand[:2] < best[:2] else best
    if best is None:  # not met: the mantissas are at most 1.5 apart, 7 to 11 spans 1.57
        raise AssertionError(f"velocity_bands: no step for [{u_min}, {u_max}]")
    return best[3], best[4], best[2]


def read_section(case: Path) -> tuple[Any, float, str]:
    """The meshed part of the section as polygons in the (z, y) plane (points at x = 0) with
    the cell arrays ``u`` [m/s] and ``shear_rate`` [1/s] of the last time of ``case``, the
    bed value of the shear rate and how it was taken."""
    pv = _pyvista()
    reader = pv.OpenFOAMReader(str(case / "case.foam"))
    times = reader.time_values
    if not times:
        raise ValueError(f"{case}: no time folder to draw")
    reader.set_active_time_value(times[-1])
    reader.cell_to_point_creation = False
    reader.disable_all_patch_arrays()
    reader.enable_patch_array("internalMesh")
    has_bed = "patch/bed" in reader.patch_array_names
    if has_bed:
        reader.enable_patch_array("patch/bed")
    missing = [n for n in ("U", "shearRate") if n not in reader.cell_array_names]
    if missing:
        raise ValueError(f"{case}: no field {', '.join(missing)} at time {times[-1]:g}")
    reader.disable_all_cell_arrays()
    for name in ("U", "shearRate"):
        reader.enable_cell_array(name)
    blocks = reader.read()
    grid = blocks["internalMesh"]
    gd = np.asarray(grid.cell_data["shearRate"], dtype=float).ravel()
    if has_bed:
        bed = blocks["boundary"]["bed"]
        cells = grid.find_closest_cell(np.asarray(bed.cell_centers().points))
        bed_value, rule = float(np.max(gd[cells])), "the largest of the cells on the bed"
    else:
        bed_value = float(np.percentile(gd, BED_PERCENTILE))
        rule = f"the {BED_PERCENTILE:g}th percentile of all cells: no bed patch"
    x0, x1 = grid.bounds[0], grid.bounds[1]
    cut = grid.slice(normal=(1.0, 0.0, 0.0), origin=(0.5 * (x0 + x1), 0.0, 0.0))
    if cut.n_cells != grid.n_cells:
        raise ValueError(f"{case}: the mid-length slice has {cut.n_cells} of {grid.n_cells} cells")
    sec = pv.PolyData(np.asarray(cut.points, dtype=float), cut.faces)
    sec.points[:, 0] = 0.0
    # the cutter makes a point per cell edge it cuts, a few of them twice with float32 round-off:
    # merged, so that the polygons share their corners (no cracks, continuous point fields)
    sec = sec.clean(
        tolerance=1e-6 * _size(sec),
        absolute=True,
        lines_to_points=False,
        polys_to_lines=False,
        strips_to_polys=False,
    )
    if sec.n_cells != grid.n_cells:
        raise ValueError(f"{case}: {grid.n_cells - sec.n_cells} degenerate cells in the section")
    sec.cell_data["u"] = np.asarray(cut.cell_data["U"], dtype=float)[:, 0]
    sec.cell_data["shear_rate"] = np.asarray(cut.cell_data["shearRate"], dtype=float).ravel()
    return sec, bed_value, rule


def whole_section(half: Any, mirror: bool) -> Any:
    """``half`` and, when ``mirror``, its image z -> -z, joined at z = 0 (shared points
    merged, so that interpolated fields are continuous across the symmetry plane)."""
    if not mirror:
        return half
    if half.bounds[4] < -1e-6 * _size(half):
        raise ValueError(
            f"plot_section: a half section reaches z = {half.bounds[4]:.4g} m < 0 (the "
            "meshed half is z >= 0): is summary['half_section'] right?"
        )
    image = half.reflect((0.0, 0.0, 1.0), point=(0.0, 0.0, 0.0))
    whole = half.merge(image, merge_points=True, tolerance=1e-9 * _size(half))
    if not isinstance(whole, type(half)):  # pyvista < 0.44 merges into an UnstructuredGrid
        whole = whole.extract_surface()
    return whole


def _size(mesh: Any) -> float:
    b = mesh.bounds
    return max(b[3] - b[2], b[5] - b[4], 1e-300)


def _check(table: Mapping[str, np.ndarray], summary: Mapping[str, Any], n_cells: int) -> None:
    if "u_foam_m_s" in table and len(table["u_foam_m_s"]) != n_cells:
        raise ValueError(
            f"plot_section: the table has {len(table['u_foam_m_s'])} rows, the case "
            f"{n_cells} cells (a table of another case?)"
        )
    if "half_section" not in summary:
        raise ValueError("plot_section: summary lacks 'half_section'")


class _Frame:
    """Pixel <-> world mapping of a parallel camera looking along +x (screen right = +z,
    screen up = +y), placing the box [z0, z1] x [y0, y1] in the plotted area."""

    def __init__(self, z0: float, z1: float, y0: float, y1: float) -> None:
        wz, hy = max(z1 - z0, 1e-300), max(y1 - y0, 1e-300)
        self.scale = max(wz / _PLOT_W, hy / _PLOT_H)  # m per px
        self.plot_w = round(wz / self.scale)
        self.plot_h = round(hy / self.scale)
        self.width = max(WIDTH_PX, _LEFT + self.plot_w + _RIGHT)
        self.height = _TOP + max(self.plot_h, _MIN_BAND) + _BOTTOM
        # the box's lower left corner in pixels (from the window's lower left)
        self.px0 = _LEFT + (self.width - _LEFT - _RIGHT - self.plot_w) / 2
        self.py0 = _BOTTOM + (max(self.plot_h, _MIN_BAND) - self.plot_h) / 2
        self.z0, self.y0 = z0, y0

    def world(self, px: float, py: float) -> tuple[float, float]:
        """(z, y) at pixel (px, py)."""
        return self.z0 + (px - self.px0) * self.scale, self.y0 + (py - self.py0) * self.scale

    def pixel(self, z: float, y: float) -> tuple[float, float]:
        return self.px0 + (z - self.z0) / self.scale, self.py0 + (y - self.y0) / self.scale

    def camera(self, pl: Any) -> None:
        zc, yc = self.world(self.width / 2, self.height / 2)
        cam = pl.camera
        cam.parallel_projection = True
        cam.focal_point = (0.0, yc, zc)
        cam.position = (-1.0, yc, zc)  # looking along +x: down the slope
        cam.up = (0.0, 1.0, 0.0)
        cam.parallel_scale = 0.5 * self.height * self.scale
        cam.clipping_range = (0.5, 1.5)


def _text(
    pl: Any,
    text: str,
    px: float,
    py: float,
    size: int = _FONT,
    h: str = "center",
    v: str = "center",
    bold: bool = False,
    angle: float = 0.0,
    color: str = "black",
    background: bool = False,
) -> None:
    """A text at pixel (px, py) (from the lower left), aligned by ``h`` and ``v``."""
    from vtkmodules.vtkRenderingCore import vtkTextActor  # not all of vtk (0.4 s)

    actor = vtkTextActor()
    actor.SetInput(text)
    prop = actor.GetTextProperty()
    prop.SetFontSize(size)
    font = _font_file(bold)
    if font is not None:
        prop.SetFontFamilyAsString("File")
        prop.SetFontFile(str(font))
    else:
        prop.SetFontFamilyToArial()
        prop.SetBold(bold)
    prop.SetColor(*_rgb(color))
    prop.SetJustification({"left": 0, "center": 1, "right": 2}[h])
    prop.SetVerticalJustification({"bottom": 0, "center": 1, "top": 2}[v])
    prop.SetOrientation(angle)
    if background:
        prop.SetBackgroundColor(1.0, 1.0, 1.0)
        prop.SetBackgroundOpacity(0.75)
    actor.SetPosition(px, py)
    pl.add_actor(actor)


@functools.cache
def _font_file(bold: bool) -> Path | None:
    """DejaVu Sans (matplotlib's font, shipped in its package data; found without importing
    matplotlib), else None (VTK's own Arial, which lacks some glyphs)."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or spec.origin is None:
        return None
    path = Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf"
    path /= "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    return path if path.is_file() else None


def _rgb(color: str) -> tuple[float, float, float]:
    pv = _pyvista()
    r, g, b = pv.Color(color).float_rgb
    return float(r), float(g), float(b)


def _lines(points: np.ndarray, pairs: Sequence[tuple[int, int]] | np.ndarray) -> Any:
    pv = _pyvista()
    cells = np.column_stack([np.full(len(pairs), 2), np.asarray(pairs, dtype=np.int64)])
    return pv.PolyData(points, lines=cells.ravel())


def _segments(zy: Sequence[tuple[float, float, float, float]]) -> Any:
    """Line segments (z0, y0, z1, y1) at x = -0.1 (in front of the section)."""
    a = np.asarray(zy, dtype=float).reshape(-1, 4)
    pts = np.zeros((2 * len(a), 3))
    pts[:, 0] = -0.1
    pts[0::2, 2], pts[0::2, 1], pts[1::2, 2], pts[1::2, 1] = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    return _lines(pts, [(2 * i, 2 * i + 1) for i in range(len(a))])


def _fmt(v: float, step: float) -> str:
    digits = max(0, -math.floor(math.log10(step) + 1e-9))
    if abs(step * 10**digits - round(step * 10**digits)) > 1e-6:
        digits += 1  # 2.5 x 10^k
    return f"{v:.{digits}f}"


def _axes(pl: Any, fr: _Frame, z0: float, z1: float, y0: float, y1: float) -> None:
    """Left (y) and bottom (z) axes offset by _GAP px from the section, ticks outwards."""
    tick = 8 * fr.scale
    gap = _GAP * fr.scale
    segs: list[tuple[float, float, float, float]] = []
    widest = 0
    for lo, hi, along_z in ((z0, z1, True), (y0, y1, False)):
        step = nice_step(hi - lo, 6 if along_z else 5)
        ticks = np.arange(math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9) + 1) * step
        if along_z:
            yb = y0 - gap
            segs.append((lo, yb, hi, yb))
            for t in ticks:
                segs.append((t, yb, t, yb - tick))
                px, py = fr.pixel(t, yb - tick)
                _text(pl, _fmt(t + 0.0, step), px, py - 4, v="top")
        else:
            zl = z0 - gap
            segs.append((zl, lo, zl, hi))
            for t in ticks:
                segs.append((zl, t, zl - tick, t))
                px, py = fr.pixel(zl - tick, t)
                text = _fmt(t + 0.0, step)
                widest = max(widest, len(text))
                _text(pl, text, px - 6, py, h="right")
    pl.add_mesh(_segments(segs), color="black", line_width=2 * _SSAA, lighting=False)
    px, py = fr.pixel(0.5 * (z0 + z1), y0 - gap)
    _text(pl, "z across the channel [m]", px, py - 48, v="top")
    px, py = fr.pixel(z0 - gap, 0.5 * (y0 + y1))
    label = "y above the lowest bed point [m]"
    lines = 1
    if fr.plot_h < 0.65 * _FONT * len(label):  # a flat section: on two lines
        label, lines = "y above the lowest\nbed point [m]", 2
    # clear of the tick labels: tick, gap, the widest label, a gap, half the title's height
    offset = 8 + 6 + 0.64 * _FONT * widest + 12 + 0.62 * _FONT * lines
    _text(pl, label, px - offset, py, angle=90.0)


def _label_isovels(pl: Any, fr: _Frame, iso: Any, levels: np.ndarray, step: float) -> None:
    """Write each isovel's value on it, on the right half, as near the middle of that half
    as it fits: inside the section's box and clear of the labels already written."""
    if iso.n_points == 0:
        return
    pts = np.asarray(iso.points)
    vals = np.asarray(iso.point_data["u"])
    z_mid = 0.5 * float(pts[:, 2].max())
    x0, y0 = fr.px0, fr.py0
    x1, y1 = x0 + fr.plot_w, y0 + fr.plot_h
    boxes: list[tuple[float, float, float, float]] = []
    size = _FONT - 5
    for level in levels:
        on = np.flatnonzero((np.abs(vals - level) <= 1e-6 * step) & (pts[:, 2] >= 0.0))
        text = _fmt(level, step)
        w, h = 0.64 * size * len(text) + 6, size + 6
        for k in on[np.argsort(np.abs(pts[on, 2] - z_mid))][:200]:
            px, py = fr.pixel(pts[k, 2], pts[k, 1])
            box = (px - w / 2, py - h / 2, px + w / 2, py + h / 2)
            inside = box[0] > x0 + 4 and box[2] < x1 - 4 and box[1] > y0 + 4 and box[3] < y1 - 4
            clear = all(
                box[2] < b[0] or box[0] > b[2] or box[3] < b[1] or box[1] > b[3] for b in boxes
            )
            if inside and clear:
                boxes.append(box)
                _text(pl, text, px, py, size=size, background=True)
                break


def _dash_dot(
    a: tuple[float, float], b: tuple[float, float], dash: float
) -> list[tuple[float, float, float, float]]:
    """Dash-dot segments (z0, y0, z1, y1) of the line from ``a`` to ``b`` ((z, y) [m])."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    out = []
    t = 0.0
    while t < length:
        for s0, s1 in ((t, t + dash), (t + 1.5 * dash, t + 1.65 * dash)):
            if s0 < length:
                f0, f1 = s0 / length, min(s1, length) / length
                out.append(
                    (
                        a[0] + f0 * (b[0] - a[0]),
                        a[1] + f0 * (b[1] - a[1]),
                        a[0] + f1 * (b[0] - a[0]),
                        a[1] + f1 * (b[1] - a[1]),
                    )
                )
        t += 2.15 * dash
    return out


def plot_section(
    case: Path,
    table: Mapping[str, np.ndarray],
    summary: Mapping[str, Any],
    scene: Scene,
    path: Path,
) -> None:
    """Draw the velocity of the section case ``case`` (its last time) and write it as a PNG
    to ``path`` (see the module docstring for what it shows).

    ``table`` is the evaluation's cell table (its row count is checked against the case);
    ``summary`` gives ``half_section`` (mirror the meshed half), ``shape``, ``sidewall``,
    ``discharge_foam_m3_s``, ``discharge_rel_error`` and ``wall_load_share`` (missing ones
    are left out of the title)."""
    pv = _pyvista()
    half, bed_value, rule = read_section(Path(case))
    _check(table, summary, half.n_cells)
    mirror = bool(summary["half_section"])
    sec = whole_section(half, mirror)
    sec.points[:, 1] -= sec.bounds[2]  # y above the lowest bed point
    z0, z1, y0, y1 = sec.bounds[4], sec.bounds[5], sec.bounds[2], sec.bounds[3]
    u = np.asarray(sec.cell_data["u"])
    lo, hi, step = velocity_bands(float(u.min()), float(u.max()))
    nbands = round((hi - lo) / step)
    n_rigid = None
    if bed_value > 0:
        ratio = np.asarray(half.cell_data["shear_rate"]) / bed_value
        n_rigid = int(np.count_nonzero(ratio < RIGID_FRACTION))
        # interpolated in log: the ratio spans decades across a rigid zone's edge
        ratio = np.asarray(sec.cell_data["shear_rate"]) / bed_value
        sec.cell_data["log_ratio"] = np.log10(np.maximum(ratio, _TINY))
    # linear triangles: the colour bands and the contours are of the same interpolant
    pts = sec.cell_data_to_point_data().triangulate()
    colours = {"cmap": "viridis", "clim": (lo, hi), "n_colors": nbands}

    fr = _Frame(z0, z1, y0, y1)
    pl = pv.Plotter(off_screen=True, window_size=(fr.width, fr.height))
    pl.set_background("white")
    pl.enable_anti_aliasing("ssaa")  # smooth lines; the wide lines of Mesa have 1 px gaps
    flat = {"lighting": False, "show_scalar_bar": False}
    pl.add_mesh(pts, scalars="u", interpolate_before_map=True, **colours, **flat)
    levels = lo + step * np.arange(1, nbands)
    levels = levels[(levels > u.min()) & (levels < u.max())]
    iso = pts.contour(isosurfaces=levels, scalars="u") if levels.size else pv.PolyData()
    if iso.n_points:
        iso.points[:, 0] = -0.02  # in front of the colours, seen from x < 0
        pl.add_mesh(iso, color=_ISOVEL_COLOR, line_width=1.6 * _SSAA, **flat)
    if n_rigid is not None:
        level = math.log10(RIGID_FRACTION)
        zone = pts.clip_scalar(scalars="log_ratio", value=level, invert=True)
        if zone.n_cells:  # hatched: contours of z + y, every _HATCH px, inside the zone
            spacing = _HATCH * fr.scale * math.sqrt(2.0)
            zone.point_data["hatch"] = (zone.points[:, 2] + zone.points[:, 1]) / spacing
            lo_h, hi_h = zone.point_data["hatch"].min(), zone.point_data["hatch"].max()
            marks = np.arange(math.ceil(lo_h), math.floor(hi_h) + 1, dtype=float)
            if marks.size:
                hatch = zone.contour(isosurfaces=marks, scalars="hatch")
                hatch.points[:, 0] = -0.01
                pl.add_mesh(hatch, color=RIGID_COLOR, line_width=1.2 * _SSAA, **flat)
        edge = pts.contour(isosurfaces=[level], scalars="log_ratio")
        if edge.n_points:
            edge.points[:, 0] = -0.03
            pl.add_mesh(edge, color=RIGID_COLOR, line_width=3.5 * _SSAA, **flat)
    outline = sec.extract_feature_edges(
        boundary_edges=True, feature_edges=False, manifold_edges=False, non_manifold_edges=False
    )
    outline.points[:, 0] = -0.05
    pl.add_mesh(outline, color="black", line_width=2.5 * _SSAA, **flat)
    if mirror:
        sym = _segments(_dash_dot((0.0, y0), (0.0, y1), 16 * fr.scale))
        pl.add_mesh(sym, color=_SYMMETRY_COLOR, line_width=1.5 * _SSAA, **flat)
    _label_isovels(pl, fr, iso, levels, step)
    _axes(pl, fr, z0, z1, y0, y1)
    _title(pl, fr, scene, summary)
    _colour_bar(pl, fr, lo, step, nbands, colours)
    _legend(pl, fr, bed_value, rule, n_rigid, half.n_cells, step, mirror)
    fr.camera(pl)
    pl.screenshot(str(path), transparent_background=False)
    pl.close()


def _title(pl: Any, fr: _Frame, scene: Scene, summary: Mapping[str, Any]) -> None:
    shape = summary.get("shape", scene.channel.shape or "rectangular")
    wall = summary.get("sidewall", scene.channel.sidewall or "rough")
    walls = "sidewalls" if shape == "rectangular" else "banks"
    line1 = f"{scene.name}: {shape} section, {wall} {walls}"
    parts = []
    q = summary.get("discharge_foam_m3_s")
    if q is not None:
        part = f"discharge Q = {_number(q)} m\N{SUPERSCRIPT THREE}/s (OpenFOAM"
        err = summary.get("discharge_rel_error")
        if err is not None:
            part += f", {100 * err:+.2f} % against the in-process reference"
        parts.append(part + ")")
    share = summary.get("wall_load_share")
    if share is not None:
        parts.append(f"the {walls} carry {100 * share:.1f} % of the load")
    cx = fr.width / 2
    _text(pl, line1, cx, fr.height - 24, size=30, bold=True, v="top")
    _text(pl, ";  ".join(parts), cx, fr.height - 74, size=_FONT, v="top")


def _number(q: float) -> str:
    if q != 0 and not 1e-2 <= abs(q) < 1e4:
        mantissa, exponent = f"{q:.3e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    return f"{q:.4g}"


def _colour_bar(
    pl: Any, fr: _Frame, lo: float, step: float, nbands: int, colours: Mapping[str, Any]
) -> None:
    """A horizontal colour bar of the bands, the isovels marked at the band edges."""
    bar_w = min(fr.width - 500, 110 * nbands)
    bx0, by0 = (fr.width - bar_w) / 2, 112.0
    by1 = by0 + 30
    z_a, y_a = fr.world(bx0, by0)
    z_b, y_b = fr.world(bx0 + bar_w, by1)
    edges = np.linspace(z_a, z_b, nbands + 1)
    # one quad per band, its 4 points at the band's middle value: drawn by the same shader as
    # the section (point scalars mapped through the texture), which a new context compiles
    pts = np.zeros((4 * nbands, 3))
    pts[:, 0] = -0.04
    pts[:, 2] = np.column_stack([edges[:-1], edges[1:], edges[1:], edges[:-1]]).ravel()
    pts[:, 1] = np.tile([y_a, y_a, y_b, y_b], nbands)
    quads = np.column_stack([np.full(nbands, 4), np.arange(4 * nbands).reshape(-1, 4)])
    bar = _pyvista().PolyData(pts, faces=quads.ravel())
    bar.point_data["u"] = np.repeat(lo + step * (np.arange(nbands) + 0.5), 4)
    pl.add_mesh(
        bar,
        scalars="u",
        interpolate_before_map=True,
        lighting=False,
        show_scalar_bar=False,
        **colours,
    )
    marks = [(e, y_a, e, y_b) for e in edges[1:-1]]
    frame = [(z_a, y_a, z_b, y_a), (z_b, y_a, z_b, y_b), (z_b, y_b, z_a, y_b), (z_a, y_b, z_a, y_a)]
    pl.add_mesh(_segments(marks), color=_ISOVEL_COLOR, line_width=1.6 * _SSAA, lighting=False)
    pl.add_mesh(_segments(frame), color="black", line_width=1.5 * _SSAA, lighting=False)
    for i in range(nbands + 1):
        px = bx0 + bar_w * i / nbands
        _text(pl, _fmt(lo + i * step, step), px, by0 - 6, size=_FONT - 4, v="top")
    _text(pl, "u [m/s]", bx0 - 16, 0.5 * (by0 + by1), h="right")


def _legend(
    pl: Any,
    fr: _Frame,
    bed_value: float,
    rule: str,
    n_rigid: int | None,
    n_cells: int,
    step: float,
    mirror: bool,
) -> None:
    """Line keys and notes under the colour bar."""
    entries: list[tuple[str, float, str]] = [
        (_ISOVEL_COLOR, 1.6, f"isovels every {_fmt(step, step)} m/s (the band edges)"),
    ]
    if mirror:
        entries.append(
            (_SYMMETRY_COLOR, -1.5, "symmetry plane z = 0: the meshed half (z > 0) mirrored")
        )
    if n_rigid is not None:
        rigid = (
            f"nearly rigid (hatched): shear rate < {100 * RIGID_FRACTION:g} % of the bed value "
            f"{bed_value:.3g} 1/s ({rule}); {n_rigid} of the {n_cells} cells of the case"
        )
    else:
        rigid = "no nearly rigid zone drawn: the bed shear rate is zero"
    size = _FONT - 4
    x = 40.0
    rows = [entries, [(RIGID_COLOR, 3.5, rigid)]]
    for r, row in enumerate(rows):
        y = 58.0 - 32.0 * r
        x = 40.0
        for colour, width, text in row:
            z_a, y_a = fr.world(x, y)
            z_b, _ = fr.world(x + 44, y)
            if width < 0:  # dash-dot, as the symmetry line
                key = _dash_dot((z_a, y_a), (z_b, y_a), 14 * fr.scale)
            else:
                key = [(z_a, y_a, z_b, y_a)]
            pl.add_mesh(_segments(key), color=colour, line_width=abs(width * _SSAA), lighting=False)
            _text(pl, text, x + 54, y, size=size, h="left")
            x += 54 + 0.6 * size * len(text) + 40

"""OpenFOAM meshes of a channel cross-section: blockMesh for rectangles and trapezoids, gmsh
for surveyed sections.

Every mesh is one cell thick down the slope (x, patches ``upstream``/``downstream``, a cyclic
pair), with y normal to the bed and z across; the free surface is the patch ``surface`` at
``y = depth``, the bed the wall patch ``bed``, the sidewalls or banks of a rectangle or
trapezoid the wall patch ``walls``, and a symmetric section is meshed as its half ``z >= 0``
with the ``symmetryPlane`` patch ``symmetry`` at ``z = 0``.

- Rectangles and trapezoids: ``foamcase/section/<shape>/system/blockMeshDict``, one hex block
  whose numbers come from ``system/sceneValues`` (:func:`mesh_values`), graded towards the
  walls and the surface.
- Surveyed sections: gmsh's Python API meshes the wetted polygon of
  :mod:`fricoll.core.section_geometry` (quadrilaterals recombined from a frontal-Delaunay
  triangulation, triangles where it cannot), and :func:`write_poly_mesh` extrudes it one cell
  down the slope and writes ``constant/polyMesh`` itself. Why our own writer rather than gmsh
  ``.msh`` + ``gmshToFoam`` + ``createPatch``: the extrusion of a 2-D mesh by one cell is a
  few lines (each 2-D element is one prism or hex, each 2-D edge one side face), the patch
  types, the cyclic pair (face *i* of ``upstream`` faces face *i* of ``downstream``, points in
  the order OpenFOAM matches) and the upper-triangular face order come out right by
  construction, and the whole mesh is written by root before the case is handed to the solver
  account: no converter or dictionary edit has to run inside the account's folder, and
  ``checkMesh`` (run as the account) is the independent judge of the result.
"""

from __future__ import annotations

import math
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from fricoll.base.errors import FricollError
from fricoll.base.resources import foamcase_dir
from fricoll.core.section_geometry import (
    SectionError,
    WettedSection,
    rectangle,
    surveyed,
    trapezoid,
)
from fricoll.core.theory import FloatArray
from fricoll.foam.case import foam_header
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.runner import run_app

_FOOTER = "\n// ************************************************************************* //\n"


def _positive_int(name: str, value: int) -> list[str]:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        return [f"{name} = {value!r}: allowed an integer >= 1 (cells in that direction)"]
    return []


def _grading(name: str, value: float, meaning: str) -> list[str]:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        return [f"{name} = {value!r}: allowed > 0 ({meaning}; 1 is uniform)"]
    return []


@dataclass(frozen=True)
class BlockSection:
    """A rectangle or trapezoid meshed by blockMesh (half section, symmetry at z = 0).

    One block: horizontal layers, the lines across them turning from vertical at the
    centreline to the bank. Next to a bank at angle a the faces are non-orthogonal by up to
    90 - a degrees (measured 44.9 at 45, 59.8 at 30, 69.8 at 20 deg), so below about 45 deg
    mesh the trapezoid as a :class:`SurveyedSection` of its four corners instead.
    """

    shape: Literal["rectangular", "trapezoidal"]
    width: float  #: between the sidewalls (rectangle) or bed width (trapezoid) [m]
    depth: float  #: [m]
    bank_angle_deg: float = 90.0  #: trapezoid banks from the horizontal, (0, 90] [deg]
    cells_across: int = 20  #: across the half section
    cells_depth: int = 20  #: from bed to surface
    grading_across: float = 1.0  #: wall (bank) cell width / centreline cell width
    grading_depth: float = 1.0  #: surface cell height / bed cell height
    length: float | None = None  #: down the slope [m]; None: the mean cell size

    def __post_init__(self) -> None:
        problems: list[str] = []
        if self.shape not in ("rectangular", "trapezoidal"):
            problems.append(f"shape = {self.shape!r}: allowed 'rectangular' or 'trapezoidal'")
        elif self.shape == "rectangular" and self.bank_angle_deg != 90.0:
            problems.append(
                f"bank_angle = {self.bank_angle_deg!r}: a rectangle has vertical walls (90)"
            )
        problems += _positive_int("cells_across", self.cells_across)
        problems += _positive_int("cells_depth", self.cells_depth)
        problems += _grading("grading_across", self.grading_across, "wall cell / centre cell")
        problems += _grading("grading_depth", self.grading_depth, "surface cell / bed cell")
        if self.length is not None and not (math.isfinite(self.length) and self.length > 0):
            problems.append(f"length = {self.length!r}: allowed > 0 m (cell down the slope)")
        if problems:
            raise SectionError(problems)
        self.section()  # raises on bad width, depth, angle

    def section(self) -> WettedSection:
        if self.shape == "rectangular":
            return rectangle(self.width, self.depth)
        return trapezoid(self.width, self.bank_angle_deg, self.depth)

    @property
    def cells(self) -> int:
        return self.cells_across * self.cells_depth

    def slope_length(self) -> float:
        """Cell length down the slope [m]: ``length`` or the mean cell size of the half."""
        if self.length is not None:
            return float(self.length)
        return math.sqrt(0.5 * self.section().area / self.cells)


@dataclass(frozen=True)
class SurveyedSection:
    """A surveyed section ``[[z, y], ...]`` meshed by gmsh (half of it when symmetric)."""

    points: tuple[tuple[float, float], ...]  #: bed and banks across the channel [m]
    depth: float  #: free surface above the lowest point [m]
    cell_size: float  #: target element size in the interior [m]
    bed_cell_size: float | None = None  #: element size on the bed and banks [m] (None: same)
    quads: bool = True  #: recombine the triangles into quadrilaterals
    use_symmetry: bool = True  #: mesh only the half of a symmetric section
    length: float | None = None  #: down the slope [m]; None: ``cell_size``

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", tuple((float(z), float(y)) for z, y in self.points))
        sec = surveyed(self.points, self.depth)  # raises with every problem of the survey
        problems: list[str] = []
        scale = max(sec.surface_width, sec.depth)
        for name, v in (("cell_size", self.cell_size), ("bed_cell_size", self.bed_cell_size)):
            if v is not None and not (math.isfinite(v) and 0 < v <= scale):
                problems.append(
                    f"{name} = {v!r}: allowed (0, {scale:g}] m (positive and at most the "
                    "section's largest dimension)"
                )
        if self.length is not None and not (math.isfinite(self.length) and self.length > 0):
            problems.append(f"length = {self.length!r}: allowed > 0 m (cell down the slope)")
        if problems:
            raise SectionError(problems)

    def section(self) -> WettedSection:
        return surveyed(self.points, self.depth)

    def slope_length(self) -> float:
        return float(self.length if self.length is not None else self.cell_size)


SectionMesh = BlockSection | SurveyedSection


def mesh_values(mesh: BlockSection) -> dict[str, str]:
    """The ``system/sceneValues`` entries the blockMeshDict templates read (SI units)."""
    sec = mesh.section()
    half_bed = float(sec.polygon[2, 0])  # polygon: surface-left, bed-left, bed-right, surface-right
    half_top = float(sec.polygon[3, 0])
    return {
        "sectionLength": repr(mesh.slope_length()),
        "depth": repr(float(mesh.depth)),
        "bedHalfWidth": repr(half_bed),
        "surfaceHalfWidth": repr(half_top),
        "cellsAcross": str(mesh.cells_across),
        "cellsDepth": str(mesh.cells_depth),
        "gradingAcross": repr(float(mesh.grading_across)),
        "gradingDepth": repr(float(mesh.grading_depth)),
    }


def write_block_mesh_dict(case: Path, mesh: BlockSection) -> Path:
    """Copy the shape's blockMeshDict template into ``case/system``."""
    src = foamcase_dir() / "section" / mesh.shape / "system" / "blockMeshDict"
    dst = case / "system" / "blockMeshDict"
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    return dst


# --- surveyed sections: gmsh, then our polyMesh writer --------------------------------------


#: gmsh options set after the algorithm choice (Frontal-Delaunay for quads, 8, or for
#: triangles, 6): 10 smoothing passes and the simple recombination (0), which leaves a few
#: triangles but, on the test gully (cell 0.15 m, 0.05 m at the bed), halves checkMesh's
#: maximum non-orthogonality against Blossom (20 deg against 46 deg; skewness 0.67 against
#: 0.98; tests/test_section_mesh.py)
GMSH_OPTIONS: dict[str, float] = {"Mesh.Smoothing": 10, "Mesh.RecombinationAlgorithm": 0}


@dataclass(frozen=True)
class PlanarMesh:
    """A 2-D mesh in the (z, y) plane: nodes, counter-clockwise elements, labelled edges."""

    nodes: FloatArray  #: (n, 2) [m]
    elements: list[tuple[int, ...]]  #: node indices, 3 or 4 each, counter-clockwise
    boundary: dict[tuple[int, int], str]  #: sorted node pair of each boundary edge -> patch


def mesh_polygon(
    polygon: FloatArray,
    patches: Sequence[str],
    cell_size: float,
    bed_cell_size: float | None = None,
    quads: bool = True,
    refined: Sequence[str] = ("bed",),
) -> PlanarMesh:
    """Mesh the counter-clockwise ``polygon`` with gmsh; edge ``i -> i+1`` (cyclically)
    belongs to patch ``patches[i]``. Sizes in m; the size grows from ``bed_cell_size`` on the
    edges of the ``refined`` patches to ``cell_size`` within a distance of 2 ``cell_size``."""
    import gmsh

    if len(patches) != len(polygon):
        raise ValueError(f"{len(patches)} patch names for {len(polygon)} polygon edges")
    gmsh.initialize(argv=[], readConfigFiles=False, run=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("section")
        geo = gmsh.model.geo
        pts = [geo.addPoint(float(z), float(y), 0.0, cell_size) for z, y in polygon]
        lines = [geo.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
        loop = geo.addCurveLoop(lines)
        surf = geo.addPlaneSurface([loop])
        geo.synchronize()
        names = sorted(set(patches))
        for k, name in enumerate(names, start=1):
            tags = [lines[i] for i, p in enumerate(patches) if p == name]
            gmsh.model.addPhysicalGroup(1, tags, k)
            gmsh.model.setPhysicalName(1, k, name)
        gmsh.model.addPhysicalGroup(2, [surf], 1)
        if bed_cell_size is not None and bed_cell_size != cell_size:
            fm = gmsh.model.mesh.field
            dist = fm.add("Distance")
            fm.setNumbers(
                dist, "CurvesList", [lines[i] for i, p in enumerate(patches) if p in refined]
            )
            fm.setNumber(dist, "Sampling", 200)
            thr = fm.add("Threshold")
            fm.setNumber(thr, "InField", dist)
            fm.setNumber(thr, "SizeMin", bed_cell_size)
            fm.setNumber(thr, "SizeMax", cell_size)
            fm.setNumber(thr, "DistMin", 0.0)
            fm.setNumber(thr, "DistMax", 2.0 * cell_size)
            fm.setAsBackgroundMesh(thr)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 8 if quads else 6)
        gmsh.option.setNumber("Mesh.RecombineAll", 1 if quads else 0)
        for key, value in GMSH_OPTIONS.items():
            gmsh.option.setNumber(key, value)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        index = {int(t): i for i, t in enumerate(tags)}
        nodes = np.asarray(coords, float).reshape(-1, 3)[:, :2]
        elements: list[tuple[int, ...]] = []
        etypes, _, enodes = gmsh.model.mesh.getElements(2, surf)
        for et, conn in zip(etypes, enodes, strict=True):
            nper = gmsh.model.mesh.getElementProperties(et)[3]
            if nper not in (3, 4):
                raise FricollError(f"gmsh made elements with {nper} nodes: expected 3 or 4")
            for row in np.asarray(conn, int).reshape(-1, nper):
                elem = tuple(index[int(t)] for t in row)
                if _signed_area(nodes[list(elem)]) < 0:
                    elem = elem[::-1]
                elements.append(elem)
        boundary: dict[tuple[int, int], str] = {}
        for k, name in enumerate(names, start=1):
            for ent in gmsh.model.getEntitiesForPhysicalGroup(1, k):
                _, _, lnodes = gmsh.model.mesh.getElements(1, int(ent))
                for a, b in np.asarray(lnodes[0], int).reshape(-1, 2):
                    ia, ib = index[int(a)], index[int(b)]
                    boundary[(min(ia, ib), max(ia, ib))] = name
    finally:
        gmsh.finalize()
    used = sorted({i for e in elements for i in e})
    renumber = {old: new for new, old in enumerate(used)}
    return PlanarMesh(
        nodes[used],
        [tuple(renumber[i] for i in e) for e in elements],
        {(renumber[a], renumber[b]): p for (a, b), p in boundary.items()},
    )


def _signed_area(p: FloatArray) -> float:
    z, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(z * np.roll(y, -1) - np.roll(z, -1) * y))


def surveyed_planar_mesh(mesh: SurveyedSection) -> tuple[PlanarMesh, bool]:
    """The 2-D gmsh mesh of the wetted section (its half when symmetric and
    ``use_symmetry``) and whether it is a half."""
    sec = mesh.section()
    half = mesh.use_symmetry and sec.symmetric
    poly = sec.half() if half else sec.polygon
    n = len(poly)
    if half:  # bed edges, then the surface edge n-2 -> n-1, then the symmetry edge
        patches = ["bed"] * (n - 2) + ["surface", "symmetry"]
    else:  # bed edges, then the closing surface edge
        patches = ["bed"] * (n - 1) + ["surface"]
    return mesh_polygon(poly, patches, mesh.cell_size, mesh.bed_cell_size, mesh.quads), half


PATCH_TYPES = {
    "bed": "wall",
    "walls": "wall",
    "surface": "patch",
    "symmetry": "symmetryPlane",
    "upstream": "cyclic",
    "downstream": "cyclic",
}
PATCH_ORDER = ("bed", "walls", "surface", "symmetry", "upstream", "downstream")


@dataclass
class PolyMesh:
    """An OpenFOAM polyMesh in memory (faces: internal first, then patch by patch)."""

    points: FloatArray
    faces: list[list[int]]
    owner: list[int]
    neighbour: list[int]
    patches: list[tuple[str, int, int]]  #: (name, start face, number of faces)
    cells: int = field(default=0)


def extrude(planar: PlanarMesh, length: float) -> PolyMesh:
    """Extrude ``planar`` (in the (z, y) plane) over ``0 <= x <= length``: one prism or hex
    per element; ``upstream`` (x = 0) and ``downstream`` (x = length) faces in cell order,
    point 0 first in both and the rest reversed, as OpenFOAM's cyclic matching expects."""
    nn = len(planar.nodes)
    pts = np.zeros((2 * nn, 3))
    pts[:nn, 1] = pts[nn:, 1] = planar.nodes[:, 1]
    pts[:nn, 2] = pts[nn:, 2] = planar.nodes[:, 0]
    pts[nn:, 0] = length
    edges: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
    for c, elem in enumerate(planar.elements):
        for k in range(len(elem)):
            a, b = elem[k], elem[(k + 1) % len(elem)]
            edges.setdefault((min(a, b), max(a, b)), []).append((c, a, b))
    internal: list[tuple[int, int, list[int]]] = []
    by_patch: dict[str, list[tuple[int, list[int]]]] = {p: [] for p in PATCH_ORDER}
    for key, users in edges.items():
        c, a, b = users[0]
        # a -> b is counter-clockwise in the owner (z, y): outward normal (dy, -dz); this
        # point order gives that normal (checked in the tests through checkMesh)
        face = [a, a + nn, b + nn, b]
        if len(users) == 2:
            c2 = users[1][0]
            if c2 < c:  # owner is the lower cell; its own ccw edge runs the other way
                c, c2 = c2, c
                face = [b, b + nn, a + nn, a]
            internal.append((c, c2, face))
        elif len(users) == 1:
            if key not in planar.boundary:
                raise FricollError(f"mesh edge {key} is on the boundary but in no patch")
            by_patch[planar.boundary[key]].append((c, face))
        else:
            raise FricollError(f"mesh edge {key} is shared by {len(users)} elements")
    internal.sort(key=lambda t: (t[0], t[1]))
    for c, elem in enumerate(planar.elements):
        up = list(elem)  # ccw in (z, y): normal -x, out of the cell at x = 0
        by_patch["upstream"].append((c, up))
        by_patch["downstream"].append((c, [up[0] + nn, *[i + nn for i in up[:0:-1]]]))
    faces = [f for _, _, f in internal]
    owner = [c for c, _, _ in internal]
    neighbour = [c2 for _, c2, _ in internal]
    patches: list[tuple[str, int, int]] = []
    for name in PATCH_ORDER:
        items = by_patch[name]
        if not items and name in ("walls", "symmetry"):
            continue
        if name not in ("upstream", "downstream"):
            items.sort(key=lambda t: t[0])
        patches.append((name, len(faces), len(items)))
        faces += [f for _, f in items]
        owner += [c for c, _ in items]
    return PolyMesh(pts, faces, owner, neighbour, patches, len(planar.elements))


def _foam_file(cls: str, obj: str, body: str, note: str = "") -> str:
    head = foam_header(obj, cls, location="constant/polyMesh") + "\n"
    return head + (f"// {note}\n\n" if note else "") + body + _FOOTER


def write_poly_mesh(case: Path, mesh: PolyMesh) -> Path:
    """Write ``case/constant/polyMesh`` (points, faces, owner, neighbour, boundary; ASCII)."""
    d = case / "constant" / "polyMesh"
    d.mkdir(parents=True, exist_ok=True)
    pts = "\n".join(f"({x!r} {y!r} {z!r})" for x, y, z in mesh.points.tolist())
    (d / "points").write_text(
        _foam_file("vectorField", "points", f"{len(mesh.points)}\n(\n{pts}\n)\n")
    )
    fcs = "\n".join(f"{len(f)}({' '.join(map(str, f))})" for f in mesh.faces)
    (d / "faces").write_text(_foam_file("faceList", "faces", f"{len(mesh.faces)}\n(\n{fcs}\n)\n"))
    note = (
        f'note "nPoints:{len(mesh.points)} nCells:{mesh.cells} nFaces:{len(mesh.faces)} '
        f'nInternalFaces:{len(mesh.neighbour)}";'
    )
    for name, values in (("owner", mesh.owner), ("neighbour", mesh.neighbour)):
        body = f"{len(values)}\n(\n" + "\n".join(map(str, values)) + "\n)\n"
        text = _foam_file("labelList", name, body).replace(
            "    object", f"    {note}\n    object", 1
        )
        (d / name).write_text(text)
    entries = []
    for name, start, n in mesh.patches:
        lines = [f"    {name}", "    {", f"        type            {PATCH_TYPES[name]};"]
        if PATCH_TYPES[name] == "wall":
            lines.append("        inGroups        1(wall);")
        if PATCH_TYPES[name] == "cyclic":
            other = "downstream" if name == "upstream" else "upstream"
            lines += ["        inGroups        1(cyclic);", f"        neighbourPatch  {other};"]
        lines += [f"        nFaces          {n};", f"        startFace       {start};", "    }"]
        entries.append("\n".join(lines))
    (d / "boundary").write_text(
        _foam_file(
            "polyBoundaryMesh", "boundary", f"{len(entries)}\n(\n" + "\n".join(entries) + "\n)\n"
        )
    )
    return d


# --- a mesh-only case, run and checked ----------------------------------------------------

_CONTROL = """application     blockMesh;
startFrom       startTime;
startTime       0;
stopAt          endTime;
endTime         0;
deltaT          1;
writeControl    timeStep;
writeInterval   1;
writeFormat     ascii;
writePrecision  17;
writeCompression off;
timeFormat      general;
timePrecision   8;
runTimeModifiable false;
"""
_SCHEMES = (
    "ddtSchemes",
    "gradSchemes",
    "divSchemes",
    "laplacianSchemes",
    "interpolationSchemes",
    "snGradSchemes",
)


def write_mesh_case(case: Path, mesh: SectionMesh) -> tuple[str, ...]:
    """A case holding only the mesh: ``system/controlDict`` (ASCII output), empty
    ``fvSchemes`` and ``fvSolution`` (checkMesh reads them) and, for
    blockMesh, ``system/sceneValues`` with :func:`mesh_values` and the blockMeshDict; for a
    surveyed section ``constant/polyMesh``; returns :func:`write_mesh`'s applications."""
    system = case / "system"
    system.mkdir(parents=True, exist_ok=True)

    def banner(obj: str) -> str:
        return foam_header(obj, location="system") + "\n"

    (system / "controlDict").write_text(banner("controlDict") + _CONTROL + _FOOTER)
    # checkMesh reads both; a mesh needs no schemes or solvers
    schemes = "".join(f"{k}\n{{\n}}\n" for k in _SCHEMES)
    (system / "fvSchemes").write_text(banner("fvSchemes") + schemes + _FOOTER)
    (system / "fvSolution").write_text(banner("fvSolution") + _FOOTER)
    if isinstance(mesh, BlockSection):
        values = "".join(f"{k:<24}{v};\n" for k, v in mesh_values(mesh).items())
        (system / "sceneValues").write_text(banner("sceneValues") + values + _FOOTER)
    return write_mesh(case, mesh)


def write_mesh(case: Path, mesh: SectionMesh) -> tuple[str, ...]:
    """Write the mesh files of ``mesh`` into a case and return the applications that must
    run to make ``constant/polyMesh``: ``("blockMesh",)`` for a rectangle or trapezoid (whose
    blockMeshDict reads :func:`mesh_values` from ``system/sceneValues``, which the caller
    writes), ``()`` for a surveyed section (polyMesh written here)."""
    if isinstance(mesh, BlockSection):
        write_block_mesh_dict(case, mesh)
        return ("blockMesh",)
    planar, _half = surveyed_planar_mesh(mesh)
    write_poly_mesh(case, extrude(planar, mesh.slope_length()))
    return ()


@dataclass(frozen=True)
class MeshReport:
    """What checkMesh said about a mesh, and its patch areas from the polyMesh files."""

    ok: bool  #: checkMesh printed "Mesh OK."
    cells: int  #: checkMesh's cell count
    volume_m3: float  #: checkMesh's total volume
    length_m: float  #: extent down the slope (x) of the mesh points
    patch_areas_m2: dict[str, float]  #: sum of the face areas of each patch
    patch_faces: dict[str, int]
    patch_types: dict[str, str]
    max_non_orthogonality_deg: float  #: checkMesh's "Mesh non-orthogonality Max"
    max_skewness: float  #: checkMesh's "Max skewness"
    check_log: str

    @property
    def area_m2(self) -> float:
        """Meshed cross-section area: volume / length down the slope."""
        return self.volume_m3 / self.length_m


def build_mesh(
    env: FoamEnvironment, mesh: SectionMesh, dest: Path, label: str = "mesh"
) -> MeshReport:
    """Write a mesh-only case, run blockMesh (rectangle, trapezoid) and checkMesh as the
    solver account, copy the case to ``dest`` (must not exist) and report on it."""
    work = env.new_work_case(label)
    case = work if work is not None else dest
    try:
        apps = write_mesh_case(case, mesh)
        env.hand_over(case)
        for app in apps:
            run_app(env, app, case)
        run_app(env, "checkMesh", case, args=("-constant",))
        if work is not None:
            env.retrieve(case, dest, None)
    finally:
        if work is not None:
            env.discard(work)
    return read_mesh_report(dest)


_CELLS = re.compile(r"^\s*cells:\s+(\d+)", re.M)
_VOLUME = re.compile(r"Total volume = (\S+)\.\s")
_PATCH = re.compile(
    r"^\s*(\w+)\s*\{[^}]*?\btype\s+(\w+);[^}]*?\bnFaces\s+(\d+);[^}]*?\bstartFace\s+(\d+);",
    re.M | re.S,
)
_FACE = re.compile(r"(\d+)\(([\d ]+)\)")
_NON_ORTHO = re.compile(r"Mesh non-orthogonality Max: ([-+.\deE]+)")
_SKEW = re.compile(r"Max skewness = ([-+.\deE]+)")


def read_mesh_report(case: Path) -> MeshReport:
    """Parse ``log.checkMesh`` and compute the patch areas from ``constant/polyMesh``."""
    from fricoll.foam.fields import read_points

    log = (case / "log.checkMesh").read_text()
    cells, volume = _CELLS.search(log), _VOLUME.search(log)
    ortho, skew = _NON_ORTHO.search(log), _SKEW.search(log)
    if cells is None or volume is None or ortho is None or skew is None:
        raise FricollError(
            f"{case}/log.checkMesh: no cell count, total volume, non-orthogonality or skewness"
        )
    pts = read_points(case)
    d = case / "constant" / "polyMesh"
    raw = (d / "faces").read_text()
    faces = [list(map(int, m.group(2).split())) for m in _FACE.finditer(raw[raw.index("(") :])]
    areas: dict[str, float] = {}
    nfaces: dict[str, int] = {}
    types: dict[str, str] = {}
    body = (d / "boundary").read_text()
    body = body[body.index("}", body.index("FoamFile")) + 1 :]
    for m in _PATCH.finditer(body):
        name, typ, n, start = m.group(1), m.group(2), int(m.group(3)), int(m.group(4))
        types[name], nfaces[name] = typ, n
        areas[name] = sum(_face_area(pts[faces[i]]) for i in range(start, start + n))
    return MeshReport(
        ok="Mesh OK." in log,
        cells=int(cells.group(1)),
        volume_m3=float(volume.group(1)),
        length_m=float(np.ptp(pts[:, 0])),
        patch_areas_m2=areas,
        patch_faces=nfaces,
        patch_types=types,
        max_non_orthogonality_deg=float(ortho.group(1)),
        max_skewness=float(skew.group(1).rstrip(".")),
        check_log=log,
    )


def _face_area(p: FloatArray) -> float:
    """Area of a planar polygon in 3-D [m^2] (half the norm of the summed cross products)."""
    return 0.5 * float(np.linalg.norm(np.sum(np.cross(p, np.roll(p, -1, axis=0)), axis=0)))

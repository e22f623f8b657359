"""In-process reference solver of steady unidirectional flow through a channel cross-section.

The downslope velocity u(y, z) (y up from the lowest bed point, z across) of a uniform channel
of slope theta solves, with G = rho g sin(theta) [Pa/m],

    div(eta grad u) + G = 0,    eta = tau(gd, sigma')/gd,  gd = |grad u|,

sigma'(y) = rho' g cos(theta) (H - y) the effective normal stress under the flat free surface at
y = H (the 2-D form of eqs 23-24 of Ancey & Evesque 2000: the stress vector of the unidirectional
flow is eta grad u, and the law acts on its magnitude). No slip on the bed and rough walls, Coulomb
sliding on smooth walls (see :func:`solve_section`), zero shear on the free surface, on
frictionless walls and on a symmetry plane.

Discretisation (independent of OpenFOAM's finite volumes): continuous P1 finite elements on
triangles. Per triangle, grad u is constant, gd = |grad u| and sigma' is taken at the centroid
(one-point quadrature of the viscosity; the load G v is integrated exactly). The weak form
sum_e A_e eta_e grad u . grad v = int G v is solved by Newton's method: the Jacobian of
eta(gd) grad u is eta_s I + (eta_t - eta_s) n n^T (n = grad u/gd), with eta_s the secant and
eta_t the tangent viscosity dtau/dgd, both from the law; a line search on the energy guards
the steps from rest, and a step it damps below 1/4 is followed by one secant (Kacanov) step,
which descends the same energy and gets near-plastic laws out of rest quickly.

Outputs: discharge Q = int u dA (exact for P1), u at nodes and cell centroids, and the
boundary shear forces per unit length: the reactions of the assembled equations at the no-slip
nodes (the consistent boundary flux), split between bed and walls by the half lengths of the
adjacent no-slip edges. Since the P1 basis sums to one, the reactions add up to the weight's
downslope component G A up to the Newton residual, which is driven to round-off.

The law is any object with ``viscosities(gd, sigma) -> (secant, tangent)`` in Pa s:
:class:`NewtonianLaw`, :class:`BinghamLaw` and :class:`SceneLaw` (an adapter for
:class:`fricoll.core.local_law.LocalLaw`, the law of the OpenFOAM source) are provided.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.local_law import LocalLaw
from fricoll.core.reference import graded_faces
from fricoll.core.scene import Scene
from fricoll.core.theory import FloatArray

TAGS = ("bed", "wall", "surface", "symmetry")  #: boundary edge tags
SIDEWALLS = ("rough", "smooth", "frictionless")
NEWTON_TOLERANCE = 1e-12  #: stop when max|du| <= this times max|u|
NEWTON_MAX_ITERATIONS = 200
_LINE_SEARCH_HALVINGS = 40  #: regula falsi steps of the line search
#: a Newton step damped below this by the line search is followed by one secant step (the
#: Kacanov iteration, which descends the same energy): from rest, near-plastic laws otherwise
#: creep for ~90 damped Newton steps (surveyed gully, 11 410 nodes: 103 iterations, 30 s; with
#: the secant steps 22 iterations, 7 s, the same solution to 1e-12)
SECANT_BELOW_STEP = 0.25


# --- laws ------------------------------------------------------------------------------------


class ViscosityLaw(Protocol):
    """A shear law: secant tau/gd, tangent dtau/dgd [Pa s] at gd [1/s] and sigma' [Pa]."""

    def viscosities(self, gd: FloatArray, sigma: FloatArray) -> tuple[FloatArray, FloatArray]: ...


@dataclass(frozen=True)
class NewtonianLaw:
    """tau = mu gd."""

    viscosity: float  #: mu [Pa s]

    def __post_init__(self) -> None:
        if not (self.viscosity > 0 and math.isfinite(self.viscosity)):
            raise ValueError(f"viscosity = {self.viscosity!r} Pa s: must be finite and > 0")

    def viscosities(self, gd: FloatArray, sigma: FloatArray) -> tuple[FloatArray, FloatArray]:
        v = np.full(np.shape(gd), self.viscosity)
        return v, v


@dataclass(frozen=True)
class BinghamLaw:
    """Regularised Bingham: tau = tau_y gd/sqrt(gd^2 + gd_r^2) + mu gd (-> tau_y + mu gd)."""

    yield_stress: float  #: tau_y [Pa]
    viscosity: float  #: mu [Pa s]
    regularization: float  #: gd_r [1/s]

    def __post_init__(self) -> None:
        if not (self.yield_stress >= 0 and math.isfinite(self.yield_stress)):
            raise ValueError(f"yield_stress = {self.yield_stress!r} Pa: must be finite and >= 0")
        if not (self.viscosity > 0 and math.isfinite(self.viscosity)):
            raise ValueError(f"viscosity = {self.viscosity!r} Pa s: must be finite and > 0")
        if not (self.regularization > 0 and math.isfinite(self.regularization)):
            raise ValueError(
                f"regularization = {self.regularization!r} 1/s: must be finite and > 0"
            )

    def viscosities(self, gd: FloatArray, sigma: FloatArray) -> tuple[FloatArray, FloatArray]:
        r2 = gd**2 + self.regularization**2
        r = np.sqrt(r2)
        secant = self.yield_stress / r + self.viscosity
        tangent = self.yield_stress * self.regularization**2 / (r2 * r) + self.viscosity
        return secant, tangent


@dataclass(frozen=True)
class SceneLaw:
    """The scene's local law (:class:`LocalLaw`, regularised and capped as the C++), in Pa s.

    ``fluid``: add the interstitial fluid's viscosity (as the OpenFOAM case does); without it
    the law is that of eqs (30)-(31).
    """

    law: LocalLaw
    fluid: bool = True

    def viscosities(self, gd: FloatArray, sigma: FloatArray) -> tuple[FloatArray, FloatArray]:
        nu_s, nu_t = self.law.viscosities(gd, sigma)
        nf = self.law.nu_fluid if self.fluid else 0.0
        return self.law.rho * (nu_s + nf), self.law.rho * (nu_t + nf)


@dataclass(frozen=True)
class Loading:
    """Body force and overburden of the uniform channel."""

    G: float  #: rho g sin(theta) [Pa/m]
    overburden_gradient: float  #: rho' g cos(theta) [Pa/m]
    depth: float  #: H, free-surface height above the lowest bed point [m]

    def sigma_eff(self, y: ArrayLike) -> FloatArray:
        """sigma'(y) = rho' g cos(theta) (H - y) [Pa]."""
        return self.overburden_gradient * np.maximum(self.depth - np.asarray(y, dtype=float), 0.0)


def scene_loading(scene: Scene) -> Loading:
    """G, rho' g cos(theta) and the depth of a scene."""
    m, c = scene.material, scene.channel
    return Loading(
        G=m.mixture_density * c.gravity * math.sin(c.theta),
        overburden_gradient=m.buoyant_density * c.gravity * math.cos(c.theta),
        depth=c.depth,
    )


# --- meshes ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SectionMesh:
    """A triangulation of the section: points (z, y) [m], triangles, tagged boundary edges."""

    points: FloatArray  #: (n, 2): z across, y up [m]
    triangles: np.ndarray  #: (m, 3) node indices, counter-clockwise
    edges: np.ndarray  #: (k, 2) node indices of the boundary edges
    tags: tuple[str, ...]  #: one of TAGS per boundary edge

    def __post_init__(self) -> None:
        p = np.asarray(self.points, dtype=float)
        t = np.asarray(self.triangles, dtype=np.int64)
        e = np.asarray(self.edges, dtype=np.int64)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
            raise ValueError(f"points: shape {p.shape}, expected (n >= 3, 2) of (z, y)")
        if t.ndim != 2 or t.shape[1] != 3 or t.size == 0:
            raise ValueError(f"triangles: shape {t.shape}, expected (m >= 1, 3)")
        if e.ndim != 2 or e.shape[1] != 2 or len(self.tags) != e.shape[0]:
            raise ValueError(f"edges: shape {e.shape} with {len(self.tags)} tags; one tag an edge")
        for arr, name in ((t, "triangles"), (e, "edges")):
            if arr.min() < 0 or arr.max() >= p.shape[0]:
                raise ValueError(f"{name}: node index outside 0..{p.shape[0] - 1}")
        bad = sorted(set(self.tags) - set(TAGS))
        if bad:
            raise ValueError(f"tags: {bad} not among {TAGS}")
        a = _signed_areas(p, t)
        if np.any(a == 0):
            raise ValueError(f"triangles: {int(np.sum(a == 0))} of zero area")
        t = np.where((a < 0)[:, None], t[:, [0, 2, 1]], t)  # orient counter-clockwise
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "triangles", t)
        object.__setattr__(self, "edges", e)

    @property
    def areas(self) -> FloatArray:
        return _signed_areas(self.points, self.triangles)

    @property
    def area(self) -> float:
        return float(np.sum(self.areas))

    @property
    def centroids(self) -> FloatArray:
        return self.points[self.triangles].mean(axis=1)


def _signed_areas(p: FloatArray, t: np.ndarray) -> FloatArray:
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    return 0.5 * (
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    )


def _mapped_grid(
    s_faces: FloatArray, y_faces: FloatArray, z_of, left: str, right: str
) -> SectionMesh:
    """Structured triangles of the map (s, y) -> (z_of(s, y), y), quads cut along alternating
    diagonals (a union-jack-free pattern that keeps the mesh close to symmetric)."""
    ns, ny = s_faces.size, y_faces.size
    S, Y = np.meshgrid(s_faces, y_faces)  # (ny, ns)
    pts = np.column_stack([z_of(S, Y).ravel(), Y.ravel()])
    idx = np.arange(ns * ny).reshape(ny, ns)
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c, d = idx[1:, 1:], idx[1:, :-1]
    flip = ((np.arange(ns - 1)[None, :] + np.arange(ny - 1)[:, None]) % 2).astype(bool)
    t1 = np.where(flip[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1))
    t2 = np.where(flip[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1))
    tris = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])
    edges, tags = [], []
    for row, tag in ((idx[0], "bed"), (idx[-1], "surface"), (idx[:, 0], left), (idx[:, -1], right)):
        edges.append(np.column_stack([row[:-1], row[1:]]))
        tags += [tag] * (row.size - 1)
    return SectionMesh(pts, tris, np.concatenate(edges), tuple(tags))


def _check_cells(name: str, n: int) -> None:
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"{name} = {n!r}: must be an integer >= 1")


def wall_graded(length: float, cells: int, wall_ratio: float) -> FloatArray:
    """Faces on [0, length], geometric sizes with first/last = wall_ratio (< 1: fine at 0)."""
    _check_cells("cells", cells)
    if cells == 1:
        return np.array([0.0, length])
    return graded_faces(length, cells, 1.0 / wall_ratio)


def rectangle_mesh(
    width: float,
    depth: float,
    cells_z: int,
    cells_y: int,
    surface_grading: float = 1.0,
    wall_grading: float = 1.0,
    half: bool = False,
) -> SectionMesh:
    """Rectangle z in [-W/2, W/2], y in [0, h]; ``half``: z in [-W/2, 0], symmetry plane at 0.

    ``surface_grading``: last/first cell height in y (< 1 refines towards the surface, as the
    1-D column's grading); ``wall_grading``: wall cell width / centre cell width (< 1 refines
    towards the walls); ``cells_z`` counts the cells of the (half) width meshed.
    """
    return trapezoid_mesh(width, depth, 90.0, cells_z, cells_y, surface_grading, wall_grading, half)


def trapezoid_mesh(
    bed_width: float,
    depth: float,
    bank_angle: float,
    cells_z: int,
    cells_y: int,
    surface_grading: float = 1.0,
    wall_grading: float = 1.0,
    half: bool = False,
) -> SectionMesh:
    """Trapezoid: flat bed of ``bed_width`` [m], banks at ``bank_angle`` degrees from the
    horizontal (90: a rectangle), free surface at ``depth``; z = 0 on the centreline."""
    for name, v in (("bed_width", bed_width), ("depth", depth)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"{name} = {v!r} m: must be finite and > 0")
    if not (0.0 < bank_angle <= 90.0):
        raise ValueError(f"bank_angle = {bank_angle!r} degrees: must lie in (0, 90]")
    _check_cells("cells_z", cells_z)
    _check_cells("cells_y", cells_y)
    cot = 0.0 if bank_angle == 90.0 else 1.0 / math.tan(math.radians(bank_angle))
    y_faces = (
        graded_faces(depth, cells_y, surface_grading) if cells_y > 1 else np.array([0.0, depth])
    )
    if half:
        s = wall_graded(1.0, cells_z, wall_grading) - 1.0  # s in [-1, 0]
        right = "symmetry"
    else:
        if cells_z % 2:
            raise ValueError(f"cells_z = {cells_z}: must be even for the full width")
        left_half = wall_graded(1.0, cells_z // 2, wall_grading) - 1.0
        s = np.concatenate([left_half, -left_half[-2::-1]])
        right = "wall"

    def z_of(S: FloatArray, Y: FloatArray) -> FloatArray:
        return S * (0.5 * bed_width + Y * cot)

    return _mapped_grid(s, y_faces, z_of, "wall", right)


def polygon_mesh(
    polygon: ArrayLike,
    cells_z: int,
    cells_y: int,
    surface_grading: float = 1.0,
) -> SectionMesh:
    """Mesh of a wetted polygon whose bed is a graph over z (a surveyed section, no mesher).

    ``polygon``: (n, 2) vertices (z, y) [m] as :class:`fricoll.core.section_geometry.WettedSection`
    holds them: counter-clockwise from the left end of the free surface, so z increases along
    the bed and banks; ``polygon[0]`` and ``polygon[-1]`` are the ends of the free surface, at
    the depth H = their common y. The first and last edges may be vertical (walls, tagged
    "wall"); every other edge must advance in z (no overhang), tagged "bed". The columns of
    nodes stand on the bed at the polygon's vertices and on about ``cells_z`` uniform
    abscissae, each split into ``cells_y`` cells up to the surface (``surface_grading``:
    last/first, as in :func:`rectangle_mesh`); columns of zero height at the waterline collapse
    into one node.
    """
    p = np.asarray(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"polygon: shape {p.shape}, expected (n >= 3, 2) of (z, y)")
    _check_cells("cells_z", cells_z)
    _check_cells("cells_y", cells_y)
    H = p[0, 1]
    if not math.isclose(p[-1, 1], H, rel_tol=1e-12, abs_tol=1e-12 * np.ptp(p)):
        raise ValueError(
            f"polygon: ends at y = {p[0, 1]!r} and {p[-1, 1]!r} m; both must be on the free surface"
        )
    left_wall = p[1, 0] == p[0, 0]
    right_wall = p[-2, 0] == p[-1, 0]
    bed = p[(1 if left_wall else 0) : (p.shape[0] - 1 if right_wall else p.shape[0])]
    dz = np.diff(bed[:, 0])
    if np.any(dz <= 0):
        i = int(np.flatnonzero(dz <= 0)[0]) + (1 if left_wall else 0)
        raise ValueError(
            f"polygon: edge {i} -> {i + 1} does not advance in z ({p[i].tolist()} -> "
            f"{p[i + 1].tolist()}): the bed must be a graph over z (walls only at the ends)"
        )
    if np.any(bed[:, 1] > H) or np.min(bed[:, 1]) >= H:
        raise ValueError("polygon: the bed must lie below the free surface at its ends")
    z0, z1 = bed[0, 0], bed[-1, 0]
    uniform = np.linspace(z0, z1, cells_z + 1)
    spacing = (z1 - z0) / cells_z
    near = np.min(np.abs(uniform[:, None] - bed[None, :, 0]), axis=1) < 0.3 * spacing
    z = np.unique(np.concatenate([bed[:, 0], uniform[~near]]))
    yb = np.interp(z, bed[:, 0], bed[:, 1])
    t = graded_faces(1.0, cells_y, surface_grading) if cells_y > 1 else np.array([0.0, 1.0])
    Y = yb[None, :] + (H - yb)[None, :] * t[:, None]  # (ny, nz)
    Z = np.broadcast_to(z[None, :], Y.shape)
    ny, nz = Y.shape
    idx = np.arange(ny * nz).reshape(ny, nz)
    collapsed = np.isclose(yb, H, rtol=0.0, atol=1e-12 * max(float(np.ptp(p)), 1.0))
    idx[:, collapsed] = idx[0, collapsed]  # one node for a column of zero height
    used, inverse = np.unique(idx.ravel(), return_inverse=True)
    idx = inverse.reshape(ny, nz)
    pts = np.column_stack([Z.ravel(), Y.ravel()])[used]
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c, d = idx[1:, 1:], idx[1:, :-1]
    flip = ((np.arange(nz - 1)[None, :] + np.arange(ny - 1)[:, None]) % 2).astype(bool)
    t1 = np.where(flip[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1))
    t2 = np.where(flip[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1))
    tris = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    tris = tris[keep]
    edges, tags = [], []
    for row, tag in (
        (idx[0], "bed"),
        (idx[-1], "surface"),
        (idx[:, 0], "wall"),
        (idx[:, -1], "wall"),
    ):
        e = np.column_stack([row[:-1], row[1:]])
        e = e[e[:, 0] != e[:, 1]]
        edges.append(e)
        tags += [tag] * e.shape[0]
    return SectionMesh(pts, tris, np.concatenate(edges), tuple(tags))


# --- solver ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SectionSolution:
    """Steady velocity of a cross-section and its integrals (SI units, per unit length)."""

    mesh: SectionMesh
    u: FloatArray  #: nodal velocities [m/s]
    shear_rate: FloatArray  #: |grad u| per triangle [1/s]
    discharge: float  #: Q = int u dA [m^3/s]
    area: float  #: A [m^2]
    weight: float  #: G A, downslope weight per unit length [N/m]
    bed_force: float  #: shear force on the bed per unit length [N/m]
    wall_force: float  #: shear force on the walls per unit length [N/m]
    iterations: int
    residual: float  #: max |free-node residual| / (G A / nodes) [-]
    wall_time_s: float
    converged: bool
    edge_forces: FloatArray = field(repr=False)  #: shear force on each boundary edge [N/m]

    @property
    def u_cells(self) -> FloatArray:
        """u at the triangle centroids [m/s] (mean of the three nodes)."""
        return self.u[self.mesh.triangles].mean(axis=1)

    @property
    def force_balance_rel_error(self) -> float:
        """|bed + wall - G A|/(G A) [-]."""
        return abs(self.bed_force + self.wall_force - self.weight) / self.weight

    @property
    def wall_load_share(self) -> float:
        """Fraction of the weight's downslope component carried by the walls [-]."""
        return self.wall_force / (self.bed_force + self.wall_force)

    def velocity_at(self, z: ArrayLike, y: ArrayLike) -> FloatArray:
        """P1 interpolation of u at points (z, y) [m/s]; NaN outside the mesh."""
        zz, yy = np.broadcast_arrays(np.asarray(z, dtype=float), np.asarray(y, dtype=float))
        q = np.column_stack([zz.ravel(), yy.ravel()])
        p = self.mesh.points[self.mesh.triangles]  # (m, 3, 2)
        out = np.full(q.shape[0], np.nan)
        a, b, c = p[:, 0], p[:, 1], p[:, 2]
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
        scale = 1e-12 * float(np.max(np.abs(self.mesh.points)))
        for i, (qz, qy) in enumerate(q):
            l1 = ((qz - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (qy - a[:, 1])) / det
            l2 = ((b[:, 0] - a[:, 0]) * (qy - a[:, 1]) - (qz - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
            l0 = 1.0 - l1 - l2
            inside = np.flatnonzero((l0 >= -scale) & (l1 >= -scale) & (l2 >= -scale))
            if inside.size:
                j = inside[0]
                uu = self.u[self.mesh.triangles[j]]
                out[i] = l0[j] * uu[0] + l1[j] * uu[1] + l2[j] * uu[2]
        return out.reshape(zz.shape)


def _gradients(mesh: SectionMesh) -> FloatArray:
    """(m, 3, 2) gradients of the three P1 basis functions of each triangle [1/m]."""
    p = mesh.points[mesh.triangles]
    two_a = 2.0 * mesh.areas
    z, y = p[..., 0], p[..., 1]
    gz = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], -1) / two_a[:, None]
    gy = np.stack([z[:, 2] - z[:, 1], z[:, 0] - z[:, 2], z[:, 1] - z[:, 0]], -1) / two_a[:, None]
    return np.stack([gz, gy], -1)


def _line_search(state, u: FloatArray, du: FloatArray, r0: FloatArray, free: np.ndarray):
    """Step length along the Newton direction: the minimum of the energy on the line.

    The residual is the gradient of the convex energy sum_e A_e Phi(gd_e) - f . u
    (Phi' = tau, monotone laws), so phi'(s) = du . r(u + s du) increases with s and its root is
    the energy minimum along du. Take s = 1 when phi'(1) <= 0.1 |phi'(0)| (the usual Newton
    step), else regula falsi (Illinois) on (0, 1) until |phi'(s)| <= 0.1 |phi'(0)|.
    """
    d0 = float(du[free] @ r0[free])
    st = state(u + du)
    d1 = float(du[free] @ st[0][free])
    if not np.isfinite(d1):
        d1 = math.inf
    if d0 >= 0 or d1 <= 0.1 * abs(d0):
        return 1.0, st
    a, fa, b, fb = 0.0, d0, 1.0, d1
    side = 0
    for _ in range(_LINE_SEARCH_HALVINGS):
        s = 0.5 * (a + b) if not np.isfinite(fb) else (a * fb - b * fa) / (fb - fa)
        st = state(u + s * du)
        fs = float(du[free] @ st[0][free])
        if abs(fs) <= 0.1 * abs(d0):
            break
        if fs < 0:
            a, fa = s, fs
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = s, fs
            if side == 1:
                fa *= 0.5
            side = 1
    return s, st


def solve_section(
    mesh: SectionMesh,
    law: ViscosityLaw,
    loading: Loading,
    sidewall: str = "rough",
    initial: ArrayLike | None = None,
    tolerance: float = NEWTON_TOLERANCE,
    max_iterations: int = NEWTON_MAX_ITERATIONS,
    wall_friction: float | None = None,
    slip_regularization: float | None = None,
) -> SectionSolution:
    """Newton solve of the P1 equations of the section (module docstring).

    ``sidewall``: "rough" (no slip on "wall" edges), "frictionless" (zero shear there) or
    "smooth": Coulomb sliding, the wall shear stress mu_w sigma'(y) u/sqrt(u^2 + u_r^2) against
    the slip velocity u (Jop, Forterre & Pouliquen 2005: the wall friction times the normal
    stress on the wall, taken as sigma'), with ``wall_friction`` mu_w >= 0 and
    ``slip_regularization`` u_r > 0 [m/s], both required for "smooth" and rejected otherwise;
    its potential mu_w sigma' sqrt(u^2 + u_r^2) is convex, so the energy line search still
    holds, and the wall term is integrated with two Gauss points per edge. The bed is always
    no slip, "surface" and "symmetry" edges always shear free. ``initial``: nodal velocities to
    start from (default rest). Raises RuntimeError when Newton does not converge.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    if sidewall not in SIDEWALLS:
        raise ValueError(f"sidewall = {sidewall!r}: must be one of {SIDEWALLS}")
    slide = sidewall == "smooth"
    if slide:
        if wall_friction is None or not (wall_friction >= 0 and math.isfinite(wall_friction)):
            raise ValueError(
                f"wall_friction = {wall_friction!r}: a finite number >= 0 is required for "
                "smooth walls (the Coulomb coefficient of the wall)"
            )
        if slip_regularization is None or not (
            slip_regularization > 0 and math.isfinite(slip_regularization)
        ):
            raise ValueError(
                f"slip_regularization = {slip_regularization!r} m/s: a finite number > 0 is "
                "required for smooth walls (it rounds the sign of the slip velocity)"
            )
    elif wall_friction is not None or slip_regularization is not None:
        raise ValueError(
            f"wall_friction/slip_regularization given for sidewall = {sidewall!r}: they apply "
            "to smooth walls only"
        )
    t0 = time.perf_counter()
    n = mesh.points.shape[0]
    tri = mesh.triangles
    areas = mesh.areas
    grads = _gradients(mesh)
    sig = loading.sigma_eff(mesh.centroids[:, 1])
    load = np.zeros(n)
    np.add.at(load, tri.ravel(), np.repeat(loading.G * areas / 3.0, 3))
    weight = loading.G * float(np.sum(areas))

    no_slip_tags = {"bed"} | ({"wall"} if sidewall == "rough" else set())
    ns_edge = np.array([t in no_slip_tags for t in mesh.tags], dtype=bool)
    fixed = np.zeros(n, dtype=bool)
    fixed[mesh.edges[ns_edge].ravel()] = True
    if not fixed.any():
        raise ValueError("the mesh has no no-slip edge: the velocity is not determined")
    free = np.flatnonzero(~fixed)

    rows = np.repeat(tri, 3, axis=1).ravel()
    cols = np.tile(tri, (1, 3)).ravel()
    BtB = np.einsum("eik,ejk->eij", grads, grads)  # (m, 3, 3)

    u = np.zeros(n) if initial is None else np.array(initial, dtype=float)
    u[fixed] = 0.0

    # smooth walls: two Gauss points per wall edge, shape functions N (q, 2), weights L/2
    tags_arr = np.array(mesh.tags)
    we = mesh.edges[tags_arr == "wall"] if slide else np.zeros((0, 2), dtype=np.int64)
    xq = 0.5 * (1.0 + np.array([-1.0, 1.0]) / math.sqrt(3.0))
    Nq = np.column_stack([1.0 - xq, xq])
    w_len = np.linalg.norm(mesh.points[we[:, 1]] - mesh.points[we[:, 0]], axis=1)
    yq = mesh.points[we[:, 0], 1][:, None] * Nq[:, 0] + mesh.points[we[:, 1], 1][:, None] * Nq[:, 1]
    s_q = (wall_friction or 0.0) * loading.sigma_eff(yq) * (0.5 * w_len)[:, None]  # (k, 2)
    u_r2 = (slip_regularization or 1.0) ** 2

    def wall_terms(v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Per-edge force at each Gauss point and its derivative in u [N/m, N s/m^2]."""
        uq = v[we] @ Nq.T  # (k, 2)
        root = np.sqrt(uq * uq + u_r2)
        return s_q * uq / root, s_q * u_r2 / root**3

    def state(v: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        g = np.einsum("eik,ei->ek", grads, v[tri])  # grad u per triangle
        gd = np.sqrt(np.sum(g * g, axis=1))
        eta_s, eta_t = law.viscosities(gd, sig)
        flux = (areas * eta_s)[:, None] * g
        r = np.zeros(n)
        np.add.at(r, tri.ravel(), np.einsum("eik,ek->ei", grads, flux).ravel())
        if slide:
            f_q, _ = wall_terms(v)
            np.add.at(r, we.ravel(), (f_q @ Nq).ravel())
        return r - load, g, gd, eta_t - eta_s

    r, g, gd, deta = state(u)
    scale = weight / n
    rnorm = float(np.max(np.abs(r[free])))
    iterations = 0
    converged = False
    secant = False  # after a strongly damped Newton step: one secant (Kacanov) step
    for it in range(1, max_iterations + 1):
        iterations = it
        eta_s, _ = law.viscosities(gd, sig)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(gd > 0, deta / gd**2, 0.0)
        if secant:
            c = np.zeros_like(c)
        Bg = np.einsum("eik,ek->ei", grads, g)
        ke = (areas * eta_s)[:, None, None] * BtB + (areas * c)[:, None, None] * (
            Bg[:, :, None] * Bg[:, None, :]
        )
        K = sp.csr_matrix((ke.ravel(), (rows, cols)), shape=(n, n))
        if slide:
            _, df_q = wall_terms(u)
            kw = np.einsum("kq,qi,qj->kij", df_q, Nq, Nq)
            K = K + sp.csr_matrix(
                (
                    kw.ravel(),
                    (np.repeat(we, 2, axis=1).ravel(), np.tile(we, (1, 2)).ravel()),
                ),
                shape=(n, n),
            )
        K = K.tocsr()[free][:, free]
        du = np.zeros(n)
        du[free] = spsolve(K.tocsc(), -r[free])
        step, trial_state = _line_search(state, u, du, r, free)
        secant = step < SECANT_BELOW_STEP and not secant
        r_t, g_t, gd_t, deta_t = trial_state
        trial = u + step * du
        rn_t = float(np.max(np.abs(r_t[free])))
        u, r, g, gd, deta, rnorm = trial, r_t, g_t, gd_t, deta_t, rn_t
        change = step * float(np.max(np.abs(du))) / max(float(np.max(np.abs(u))), 1e-300)
        if change <= tolerance or rnorm <= 1e-14 * scale:
            converged = True
            break
    if not converged:
        raise RuntimeError(
            f"section solve ({n} nodes, {tri.shape[0]} triangles) did not converge in "
            f"{max_iterations} Newton iterations (residual {rnorm / scale:.3g})"
        )

    # boundary shear forces: minus the reactions at the no-slip nodes, split over their edges
    react = -r
    e = mesh.edges[ns_edge]
    lengths = np.linalg.norm(mesh.points[e[:, 1]] - mesh.points[e[:, 0]], axis=1)
    node_len = np.zeros(n)
    np.add.at(node_len, e.ravel(), np.repeat(0.5 * lengths, 2))
    per_edge = np.zeros(mesh.edges.shape[0])
    per_edge[ns_edge] = (0.5 * lengths) * (
        react[e[:, 0]] / node_len[e[:, 0]] + react[e[:, 1]] / node_len[e[:, 1]]
    )
    if slide:  # the Coulomb stress integrated along each sliding wall edge
        per_edge[np.flatnonzero(tags_arr == "wall")] = wall_terms(u)[0].sum(axis=1)
    bed_force = float(np.sum(per_edge[tags_arr == "bed"]))
    wall_force = float(np.sum(per_edge[tags_arr == "wall"]))
    discharge = float(np.sum(areas * u[tri].mean(axis=1)))
    return SectionSolution(
        mesh=mesh,
        u=u,
        shear_rate=gd,
        discharge=discharge,
        area=float(np.sum(areas)),
        weight=weight,
        bed_force=bed_force,
        wall_force=wall_force,
        iterations=iterations,
        residual=rnorm / scale,
        wall_time_s=time.perf_counter() - t0,
        converged=converged,
        edge_forces=per_edge,
    )

"""Geometry of a channel cross-section: rectangles, trapezoids and surveyed polygons.

Pure geometry, no OpenFOAM. Coordinates are ``(z, y)`` in metres: ``z`` across the channel,
``y`` normal to the bed (up). Every section is returned as a :class:`WettedSection`, the
polygon below the flat free surface, translated so that the lowest bed point is at ``y = 0``,
the free surface at ``y = depth`` and the middle of the free surface at ``z = 0``.

The ``*_problems`` functions return one message per problem, each naming the input, its
value, what is allowed and why; an empty list means the input is usable. The constructors
(:func:`rectangle`, :func:`trapezoid`, :func:`surveyed`) raise :class:`SectionError` with all
of them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fricoll.base.errors import FricollError
from fricoll.core.theory import FloatArray

#: relative tolerance (of the section's size) for the mirror test of :attr:`symmetric`
SYMMETRY_TOLERANCE = 1e-9


class SectionError(FricollError, ValueError):
    """A cross-section that cannot hold the flow; ``problems`` lists each reason."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("invalid cross-section:\n" + "\n".join(f"  - {p}" for p in problems))


@dataclass(frozen=True)
class WettedSection:
    """The wetted polygon of a cross-section (SI units).

    ``polygon`` is counter-clockwise in the ``(z, y)`` plane and starts at the left end of the
    free surface: ``polygon[0]`` and ``polygon[-1]`` are the two ends of the free surface (the
    closing edge ``polygon[-1] -> polygon[0]``, at ``y = depth``); the other edges are the bed
    and the banks.
    """

    shape: str  #: "rectangular", "trapezoidal" or "surveyed"
    polygon: FloatArray  #: (n, 2) vertices (z, y) [m]
    depth: float  #: free surface height above the lowest bed point [m]

    @property
    def area(self) -> float:
        """Wetted area [m^2] (shoelace formula)."""
        z, y = self.polygon[:, 0], self.polygon[:, 1]
        return 0.5 * float(np.sum(z * np.roll(y, -1) - np.roll(z, -1) * y))

    @property
    def bed_lengths(self) -> FloatArray:
        """Length of each bed/bank edge ``polygon[i] -> polygon[i+1]`` [m]."""
        return np.hypot(*np.diff(self.polygon, axis=0).T)

    @property
    def wetted_perimeter(self) -> float:
        """Length of bed and banks under the free surface [m] (the surface excluded)."""
        return float(np.sum(self.bed_lengths))

    @property
    def surface_width(self) -> float:
        """Width of the free surface [m]."""
        return float(self.polygon[-1, 0] - self.polygon[0, 0])

    @property
    def hydraulic_radius(self) -> float:
        """Area / wetted perimeter [m]."""
        return self.area / self.wetted_perimeter

    @property
    def symmetric(self) -> bool:
        """True when the polygon is its own mirror image about ``z = 0``, vertex by vertex."""
        mirrored = self.polygon[::-1] * np.array([-1.0, 1.0])
        scale = max(self.surface_width, self.depth)
        return bool(np.allclose(mirrored, self.polygon, rtol=0.0, atol=SYMMETRY_TOLERANCE * scale))

    def half(self) -> FloatArray:
        """The right half (``z >= 0``) of a symmetric polygon, counter-clockwise, starting at
        the bed point on ``z = 0`` and ending at the free surface on ``z = 0``: its first edges
        are the bed, ``polygon[-2] -> polygon[-1]`` is the free surface and the closing edge
        ``polygon[-1] -> polygon[0]`` the symmetry plane. Raises SectionError if asymmetric."""
        if not self.symmetric:
            raise SectionError([f"{self.shape} section: not symmetric about z = 0, no half"])
        p = self.polygon
        out: list[tuple[float, float]] = []
        for i in range(len(p) - 1):
            (z0, y0), (z1, y1) = p[i], p[i + 1]
            if z0 < 0.0 <= z1 or (z0 <= 0.0 < z1 and not out):
                t = -z0 / (z1 - z0)
                out.append((0.0, y0 + t * (y1 - y0)))
            if z1 > 0.0:
                out.append((float(z1), float(y1)))
        out.append((0.0, self.depth))
        return np.array(_dedupe(out))


def _dedupe(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    keep = [points[0]]
    for p in points[1:]:
        if p != keep[-1]:
            keep.append(p)
    return keep


def _positive(name: str, value: float, reason: str) -> list[str]:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        return [f"{name} = {value!r}: allowed > 0 m ({reason})"]
    return []


def rectangle_problems(width: float, depth: float) -> list[str]:
    """Problems of a ``width`` x ``depth`` rectangle (both > 0, m)."""
    return _positive("width", width, "the distance between the sidewalls") + _positive(
        "depth", depth, "the flow depth above the bed"
    )


def trapezoid_problems(width: float, bank_angle_deg: float, depth: float) -> list[str]:
    """Problems of a trapezoid: bed ``width`` > 0 m, ``bank_angle_deg`` in (0, 90] degrees
    from the horizontal (90: vertical walls), ``depth`` > 0 m."""
    problems = _positive("width", width, "the bed width between the toes of the banks")
    a = bank_angle_deg
    if not (isinstance(a, int | float) and math.isfinite(a) and 0.0 < a <= 90.0):
        problems.append(
            f"bank_angle = {a!r}: allowed (0, 90] deg from the horizontal (0 is a flat bank "
            "that never reaches the surface, above 90 the banks overhang)"
        )
    return problems + _positive("depth", depth, "the flow depth above the bed")


def rectangle(width: float, depth: float) -> WettedSection:
    """Rectangle of ``width`` (m, between the walls) and ``depth`` (m)."""
    if problems := rectangle_problems(width, depth):
        raise SectionError(problems)
    w, h = 0.5 * width, depth
    return WettedSection("rectangular", np.array([[-w, h], [-w, 0], [w, 0], [w, h]], float), h)


def trapezoid(width: float, bank_angle_deg: float, depth: float) -> WettedSection:
    """Trapezoid of bed ``width`` (m), banks at ``bank_angle_deg`` from the horizontal, and
    ``depth`` (m): free-surface width ``width + 2 depth cot(angle)``."""
    if problems := trapezoid_problems(width, bank_angle_deg, depth):
        raise SectionError(problems)
    a = math.radians(bank_angle_deg)
    w, h = 0.5 * width, depth
    t = w + h * math.cos(a) / math.sin(a)
    return WettedSection("trapezoidal", np.array([[-t, h], [-w, 0], [w, 0], [t, h]], float), h)


def _orient(a: FloatArray, b: FloatArray, c: FloatArray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: FloatArray, b: FloatArray, p: FloatArray) -> bool:
    return bool(
        min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])
    )


def segments_intersect(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> bool:
    """True when the closed segments ab and cd share a point (touching included)."""
    d1, d2 = _orient(c, d, a), _orient(c, d, b)
    d3, d4 = _orient(a, b, c), _orient(a, b, d)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and _on_segment(c, d, a))
        or (d2 == 0 and _on_segment(c, d, b))
        or (d3 == 0 and _on_segment(a, b, c))
        or (d4 == 0 and _on_segment(a, b, d))
    )


def self_intersections(points: FloatArray) -> list[tuple[int, int]]:
    """Pairs (i, j) of segments ``i -> i+1`` and ``j -> j+1`` of the open polyline that
    cross, touch or overlap (neighbours only when they fold back onto each other)."""
    hits: list[tuple[int, int]] = []
    n = len(points) - 1
    for i in range(n):
        a, b = points[i], points[i + 1]
        for j in range(i + 1, n):
            c, d = points[j], points[j + 1]
            if j == i + 1:
                # neighbours share b == c; they overlap when d lies back on ab
                if _orient(a, b, d) == 0 and np.dot(b - a, d - c) < 0:
                    hits.append((i, j))
            elif segments_intersect(a, b, c, d):
                hits.append((i, j))
    return hits


def surveyed_problems(section: Sequence[Sequence[float]], depth: float) -> list[str]:
    """Problems of a surveyed section ``[[z, y], ...]`` (m) holding the free surface at
    ``depth`` (m) above its lowest point; empty when it is usable."""
    problems = _positive("depth", depth, "the free surface height above the lowest bed point")
    try:
        p = np.array(section, dtype=float)
    except (TypeError, ValueError):
        return [*problems, f"section = {section!r}: allowed a list of [z, y] pairs in m"]
    if p.ndim != 2 or p.shape[1] != 2:
        return [*problems, f"section: allowed a list of [z, y] pairs in m, got shape {p.shape}"]
    if len(p) < 3:
        return [
            *problems,
            f"section has {len(p)} points: allowed at least 3 (two banks and a bed point "
            "below them enclose an area)",
        ]
    if not np.all(np.isfinite(p)):
        return [*problems, "section: every coordinate must be a finite number of metres"]
    for dup in np.flatnonzero(np.all(np.diff(p, axis=0) == 0, axis=1)).tolist():
        problems.append(
            f"section points {dup} and {dup + 1} are both {p[dup].tolist()}: allowed distinct "
            "consecutive points (a zero-length bed segment)"
        )
    if problems:
        return problems
    for i, j in self_intersections(p):
        problems.append(
            f"section segments {i}-{i + 1} and {j}-{j + 1} ({p[i].tolist()} -> "
            f"{p[i + 1].tolist()} and {p[j].tolist()} -> {p[j + 1].tolist()}) intersect: "
            "allowed a bed line that does not cross itself"
        )
    if problems or not math.isfinite(depth) or depth <= 0:
        return problems
    level = float(p[:, 1].min()) + depth
    for end, k in (("first", 0), ("last", len(p) - 1)):
        if p[k, 1] < level:
            problems.append(
                f"section's {end} point {p[k].tolist()} is at y = {p[k, 1]:g} m, below the "
                f"free surface at y = {level:g} m (lowest point + depth {depth:g} m): allowed "
                "banks that reach the free surface (the flow would spill over)"
            )
    if problems:
        return problems
    wet = np.flatnonzero(p[:, 1] < level)
    gaps = np.flatnonzero(np.diff(wet) > 1)
    if gaps.size:
        k = int(wet[gaps[0]]) + 1
        problems.append(
            f"section point {k} {p[k].tolist()} rises to or above the free surface at "
            f"y = {level:g} m between wetted points: allowed one connected wetted section "
            "(this one splits the flow into separate channels)"
        )
    return problems


def surveyed(section: Sequence[Sequence[float]], depth: float) -> WettedSection:
    """The wetted polygon of a surveyed section ``[[z, y], ...]`` (m, in survey order, either
    direction) with the free surface ``depth`` (m) above its lowest point, translated to the
    lowest point at ``y = 0`` and the middle of the free surface at ``z = 0``."""
    if problems := surveyed_problems(section, depth):
        raise SectionError(problems)
    p = np.array(section, dtype=float)
    level = float(p[:, 1].min()) + depth
    wet = np.flatnonzero(p[:, 1] < level)
    k1, k2 = int(wet[0]), int(wet[-1])

    def crossing(i: int, j: int) -> list[float]:
        t = (level - p[i, 1]) / (p[j, 1] - p[i, 1])
        return [float(p[i, 0] + t * (p[j, 0] - p[i, 0])), level]

    poly = np.array([crossing(k1, k1 - 1), *p[k1 : k2 + 1].tolist(), crossing(k2, k2 + 1)])
    z, y = poly[:, 0], poly[:, 1]
    if np.sum(z * np.roll(y, -1) - np.roll(z, -1) * y) < 0:  # surveyed right to left
        poly = poly[::-1]
    poly[:, 0] -= 0.5 * (poly[0, 0] + poly[-1, 0])
    poly[:, 1] -= level - depth
    poly[0, 1] = poly[-1, 1] = depth
    return WettedSection("surveyed", poly, float(depth))

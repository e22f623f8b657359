"""Cross-section geometry: areas and perimeters computed by hand, and every bad input named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fricoll.core.section_geometry import (
    SectionError,
    rectangle,
    surveyed,
    surveyed_problems,
    trapezoid,
)


def test_rectangle_by_hand() -> None:
    s = rectangle(2.0, 1.0)  # 2 m x 1 m
    assert s.area == pytest.approx(2.0)
    assert s.wetted_perimeter == pytest.approx(4.0)  # bed 2 + two walls of 1
    assert s.surface_width == pytest.approx(2.0)
    assert s.hydraulic_radius == pytest.approx(0.5)
    assert s.symmetric
    half = s.half()
    assert half.tolist() == [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]


def test_trapezoid_by_hand() -> None:
    s = trapezoid(2.0, 45.0, 1.0)  # banks run 1 m out per 1 m up
    assert s.area == pytest.approx(3.0)  # (2 + 4) / 2 * 1
    assert s.wetted_perimeter == pytest.approx(2.0 + 2.0 * math.sqrt(2.0))
    assert s.surface_width == pytest.approx(4.0)
    s = trapezoid(1.0, 60.0, math.sqrt(3.0))  # h cot 60 = 1: top 3, banks 2 long
    assert s.area == pytest.approx(2.0 * math.sqrt(3.0))
    assert s.wetted_perimeter == pytest.approx(5.0)
    assert s.surface_width == pytest.approx(3.0)
    assert trapezoid(2.0, 90.0, 1.0).polygon == pytest.approx(rectangle(2.0, 1.0).polygon)


def test_surveyed_v_clipped_at_the_surface() -> None:
    s = surveyed([[-2.0, 2.0], [0.0, 0.0], [2.0, 2.0]], 1.0)
    # the surface at y = 1 meets the banks at z = -1 and 1: a triangle of base 2, height 1
    assert s.polygon.tolist() == [[-1.0, 1.0], [0.0, 0.0], [1.0, 1.0]]
    assert s.area == pytest.approx(1.0)
    assert s.wetted_perimeter == pytest.approx(2.0 * math.sqrt(2.0))
    assert s.symmetric
    assert s.half().tolist() == [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]]


def test_surveyed_asymmetric_right_to_left_and_translated() -> None:
    # lowest y = 1, surface at y = 2: crosses 5,3 -> 3,1 at z = 4 and 1,1 -> 0,4 at z = 2/3
    s = surveyed([[5.0, 3.0], [3.0, 1.0], [1.0, 1.0], [0.0, 4.0]], 1.0)
    assert s.area == pytest.approx((10.0 / 3.0 + 2.0) / 2.0)  # trapezoid, top 10/3, bed 2
    assert s.wetted_perimeter == pytest.approx(2.0 + math.sqrt(2.0) + math.sqrt(10.0) / 3.0)
    assert s.surface_width == pytest.approx(10.0 / 3.0)
    assert s.polygon[0] == pytest.approx([-5.0 / 3.0, 1.0])  # left end, centred, bed at y = 0
    assert s.polygon[-1] == pytest.approx([5.0 / 3.0, 1.0])
    assert s.area > 0 and not s.symmetric
    with pytest.raises(SectionError, match="not symmetric"):
        s.half()


@pytest.mark.parametrize(
    ("points", "depth", "needle"),
    [
        ([[-1.0, 1.0], [1.0, 1.0]], 0.5, "has 2 points: allowed at least 3"),
        (  # segment 0-1 (y = -z) crosses segment 2-3 at z = 1/7
            [[-2.0, 2.0], [1.0, -1.0], [1.0, 0.5], [-1.0, -1.0], [2.0, 2.0]],
            0.5,
            "segments 0-1 and 2-3",
        ),
        ([[-2.0, 0.5], [0.0, 0.0], [2.0, 2.0]], 1.0, "first point [-2.0, 0.5] is at y = 0.5 m"),
        ([[-2.0, 2.0], [0.0, 0.0], [2.0, 0.8]], 1.0, "last point [2.0, 0.8]"),
        ([[-3.0, 2.0], [-2.0, 0.0], [-1.0, 1.5], [0.0, 0.0], [1.0, 2.0]], 1.0, "point 2"),
        ([[-1.0, 1.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]], 0.5, "points 1 and 2"),
        ([[-1.0, 1.0], [0.0, 0.0], [1.0, 1.0]], 0.0, "depth = 0.0: allowed > 0 m"),
        ([[-1.0, 1.0], [0.0, math.nan], [1.0, 1.0]], 0.5, "finite"),
    ],
)
def test_bad_surveys_are_named(points: list[list[float]], depth: float, needle: str) -> None:
    problems = surveyed_problems(points, depth)
    assert any(needle in p for p in problems), problems
    with pytest.raises(SectionError, match="invalid cross-section"):
        surveyed(points, depth)


def test_folding_back_is_a_self_intersection() -> None:
    # the third point lies back on the first segment
    problems = surveyed_problems([[-2.0, 2.0], [0.0, 0.0], [-1.0, 1.0], [2.0, 2.0]], 0.5)
    assert any("intersect" in p for p in problems), problems


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda: rectangle(0.0, 1.0), "width = 0.0: allowed > 0 m"),
        (lambda: rectangle(-1.0, 1.0), "width = -1.0"),
        (lambda: rectangle(1.0, -0.1), "depth = -0.1"),
        (lambda: trapezoid(0.0, 45.0, 1.0), "width = 0.0"),
        (lambda: trapezoid(1.0, 0.0, 1.0), "bank_angle = 0.0: allowed (0, 90]"),
        (lambda: trapezoid(1.0, 95.0, 1.0), "bank_angle = 95.0"),
    ],
)
def test_bad_shapes_are_named(make: object, needle: str) -> None:
    with pytest.raises(SectionError) as info:
        make()  # type: ignore[operator]
    assert any(needle in p for p in info.value.problems), info.value.problems


def test_polygon_is_counter_clockwise() -> None:
    for s in (
        rectangle(1.0, 1.0),
        trapezoid(1.0, 30.0, 0.5),
        surveyed([[1, 1], [0, 0], [-1, 1]], 1),
    ):
        z, y = s.polygon[:, 0], s.polygon[:, 1]
        assert np.sum(z * np.roll(y, -1) - np.roll(z, -1) * y) > 0

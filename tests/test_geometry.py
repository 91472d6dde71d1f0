"""Geometry helpers checked against scipy and analytic facts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import (
    Pose2,
    convex_hull,
    halfspaces,
    point_in_polygon,
    polygon_area,
    se3_from_pose2,
    signed_distance,
    wrap_angle,
)


@settings(max_examples=50, deadline=None)
@given(st.integers(3, 40), st.integers(0, 10_000))
def test_convex_hull_matches_scipy(n, seed):
    pts = np.random.default_rng(seed).normal(size=(n, 2))
    h = convex_hull(pts)
    ref = ConvexHull(pts)
    assert polygon_area(h) == pytest.approx(ref.volume, rel=1e-9)
    assert polygon_area(h) > 0  # counter-clockwise


def test_signed_distance_square():
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert signed_distance(sq, [1.0, 1.0]) == pytest.approx(1.0)
    assert signed_distance(sq, [0.5, 1.0]) == pytest.approx(0.5)
    assert signed_distance(sq, [3.0, 1.0]) == pytest.approx(-1.0)
    assert signed_distance(sq, [3.0, 3.0]) == pytest.approx(-math.sqrt(2))
    assert point_in_polygon(sq, [1, 1], margin=0.9) and not point_in_polygon(sq, [1, 1], 1.1)
    a, b = halfspaces(sq)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    with pytest.raises(InvalidInput):
        halfspaces(sq[:2])


def test_pose2_composition_and_validation():
    a, b = Pose2(1.0, 2.0, 0.5), Pose2(-0.3, 0.7, -1.2)
    c = a * b
    m = se3_from_pose2(a) * se3_from_pose2(b)
    assert c.x == pytest.approx(m.translation[0]) and c.y == pytest.approx(m.translation[1])
    assert c.yaw == pytest.approx(wrap_angle(0.5 - 1.2))
    i = a * a.inverse()
    assert abs(i.x) < 1e-12 and abs(i.y) < 1e-12 and abs(i.yaw) < 1e-12
    np.testing.assert_allclose(a.inverse_transform(a.transform([[1.0, 2.0]])), [[1.0, 2.0]])
    with pytest.raises(InvalidInput):
        Pose2(float("nan"), 0.0)
    with pytest.raises(InvalidInput):
        Pose2.from_array([1.0])
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)

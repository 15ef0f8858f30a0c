"""Polygons: validation messages, mass properties (analytic and Pymunk), separating-axis values, resting poses."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from ilcframe.errors import GeometryError
from ilcframe.wholearm.mechanics.geometry import (
    centroid,
    outward_normals,
    overlap_report,
    polar_moment_about_centroid,
    rot,
    separation,
    signed_area,
    transform,
    validate_polygon,
)
from ilcframe.wholearm.mechanics.grasp import resting_pose

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def random_convex(rng: np.random.Generator, n: int = 12, scale: float = 0.05) -> np.ndarray:
    pts = rng.normal(size=(n, 2)) * scale
    hull = ConvexHull(pts)
    return pts[hull.vertices]  # scipy returns 2-D hulls counter-clockwise


@pytest.mark.parametrize(
    "verts, words",
    [
        (SQUARE[::-1], ["clockwise", "reverse"]),
        ([[0, 0], [2, 0], [1, 0.2], [1, 1]], ["not convex", "vertex 2"]),  # reflex at vertex 2
        ([[0, 0], [1, 0], [2, 0], [2, 1], [0, 1]], ["vertex 1", "collinear"]),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], ["vertex 2 coincides with vertex 1"]),
        ([[0, 0], [1, 0], [2, 0]], ["zero area"]),
        ([[0, 0], [1, 0]], ["at least 3"]),
        ([[0, 0], [1, np.nan], [0, 1]], ["vertex 1", "not finite"]),
        ([[0, 1], [0.5878, -0.809], [-0.9511, 0.309], [0.9511, 0.309], [-0.5878, -0.809]], ["self-intersecting"]),
        ([1, 2, 3], ["shape (n, 2)"]),
    ],
)
def test_validate_polygon_names_body_and_problem(verts, words):
    with pytest.raises(GeometryError) as e:
        validate_polygon(verts, "object thing")
    msg = str(e.value)
    assert "'object thing'" in msg
    for w in words:
        assert w in msg, msg


def test_validate_accepts_configured_polygons(asym, regular, rig):
    for v in (asym.vertices, regular.vertices, rig.fingers[0].polygon, rig.environment[0][1]):
        np.testing.assert_array_equal(validate_polygon(v, "x"), v)


def test_mass_properties_analytic():
    # rectangle a x b: area ab, centroid at its centre, J = ab (a^2 + b^2) / 12 (textbook)
    a, b = 0.15, 0.02
    r = np.array([[0, -b / 2], [a, -b / 2], [a, b / 2], [0, b / 2]])
    assert signed_area(r) == pytest.approx(a * b, rel=1e-12)
    np.testing.assert_allclose(centroid(r), [a / 2, 0], atol=1e-15)
    assert polar_moment_about_centroid(r) == pytest.approx(a * b * (a * a + b * b) / 12, rel=1e-12)
    # regular hexagon of side s: area 3 sqrt(3)/2 s^2, J = 5 sqrt(3)/8 s^4 (textbook)
    s = 0.05
    h = np.array([[s * np.cos(k * np.pi / 3), s * np.sin(k * np.pi / 3)] for k in range(6)])
    assert signed_area(h) == pytest.approx(1.5 * np.sqrt(3) * s * s, rel=1e-12)
    assert polar_moment_about_centroid(h) == pytest.approx(5 * np.sqrt(3) / 8 * s**4, rel=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_mass_properties_match_pymunk(seed):
    # independent implementation: Pymunk's area, centroid and moment (about the centroid) of a polygon
    v = random_convex(np.random.default_rng(seed))
    assert signed_area(v) == pytest.approx(pymunk.area_for_poly([tuple(p) for p in v]), rel=1e-9)
    body = pymunk.Body(1.0, 1.0)
    shape = pymunk.Poly(body, [tuple(p) for p in v], radius=0)
    shape.mass = 1.0
    np.testing.assert_allclose(centroid(v), tuple(shape.center_of_gravity), atol=1e-12)
    m = pymunk.moment_for_poly(1.0, [tuple(p - centroid(v)) for p in v])
    assert polar_moment_about_centroid(v) / signed_area(v) == pytest.approx(m, rel=1e-9)


def test_configured_objects_mass_properties(asym, regular):
    # SPEC §1: 0.353 kg, uniform density -> inertia = m/A * J about the centroid
    for obj in (asym, regular):
        assert obj.mass == 0.353
        np.testing.assert_allclose(obj.com, centroid(obj.vertices), atol=1e-15)
        J = polar_moment_about_centroid(obj.vertices)
        assert obj.inertia_com == pytest.approx(obj.mass / signed_area(obj.vertices) * J, rel=1e-12)
    assert regular.inertia_com == pytest.approx(5 / 12 * 0.353 * 0.05**2, rel=1e-9)  # 5/12 m s^2


def test_transform_round_trip():
    pose = np.array([0.3, -0.2, 0.7])
    w = transform(SQUARE, pose)
    back = (w - pose[:2]) @ rot(pose[2])
    np.testing.assert_allclose(back, SQUARE, atol=1e-15)
    np.testing.assert_allclose(rot(0.3) @ rot(-0.3), np.eye(2), atol=1e-15)


def test_separation_squares():
    # exact for parallel edges: gap d apart, overlap d deep
    for d in (0.25, 1e-6, -1e-6, -0.3):
        assert separation(SQUARE, SQUARE + np.array([1.0 + d, 0.0])) == pytest.approx(d, abs=1e-15)
    depth, what = overlap_report(SQUARE, SQUARE + np.array([0.9, 0.5]), "a", "b")
    assert depth == pytest.approx(0.1)
    assert "vertex" in what and "inside" in what


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_separation_properties(seed):
    rng = np.random.default_rng(seed)
    a, b = random_convex(rng), random_convex(rng)
    # symmetric
    assert separation(a, b) == pytest.approx(separation(b, a), abs=1e-15)
    # a polygon with itself: minus its smallest width over its edge normals (computed from projections)
    widths = [np.ptp(a @ n) for n in outward_normals(a)]
    assert separation(a, a) == pytest.approx(-min(widths), rel=1e-12)
    # far apart along x: positive, and at least the gap between the x-extents' projections bound
    far = b + np.array([a[:, 0].max() - b[:, 0].min() + 0.01, 0.0])
    assert separation(a, far) > 0


def test_resting_pose_puts_edge_on_floor(asym):
    for edge in range(len(asym.vertices)):
        pose = resting_pose(asym, edge, 0.01, floor_y=0.0)
        w = transform(asym.vertices, pose)
        assert w[edge, 1] == pytest.approx(0.0, abs=1e-15)
        assert w[(edge + 1) % 6, 1] == pytest.approx(0.0, abs=1e-15)
        assert np.all(w[:, 1] >= -1e-15)
        assert pose[0] == 0.01

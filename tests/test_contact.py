"""The links' first touch from 2-D hulls: against the closed form q = 2 l / H and against mesh booleans."""

import math

import numpy as np
import pytest
from manifold3d import Manifold

from fabgen.geometry.contact import first_touch_angle_rad, hulls_overlap, outline_hull_xy, place


def arc_pose(link_length_mm, flexure_length_mm):
    """Poses of the distal link in the proximal link's frame: the flexure as an arc (independent)."""
    def one(q):
        if abs(q) < 1e-12:
            dx, dy = flexure_length_mm, 0.0
        else:
            dx = flexure_length_mm * math.sin(q) / q
            dy = flexure_length_mm * (1 - math.cos(q)) / q
        c, s = math.cos(q), math.sin(q)
        return np.array([[c, -s, link_length_mm + dx], [s, c, dy], [0, 0, 1.0]])

    def pose(q):
        q = np.asarray(q, dtype=float)
        return one(float(q)) if q.ndim == 0 else np.stack([one(float(v)) for v in q])
    return pose


def box(length, height, width=20.0):
    return Manifold.cube((length, height, width)).translate((0, -height / 2, -width / 2))


def vertices(solid):
    return np.asarray(solid.to_mesh().vert_properties)[:, :3].astype(float)


def test_hull_of_a_box_is_its_rectangle_counter_clockwise():
    hull = outline_hull_xy(vertices(box(14, 16)))
    assert hull.shape == (4, 2)
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(14 * 16)  # positive: counter-clockwise


def test_separating_axis_on_squares():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert hulls_overlap(square, square + [0.5, 0.5])
    assert not hulls_overlap(square, square + [1.5, 0.0])
    assert not hulls_overlap(square, square + [1.0, 0.0])  # touching edges: no overlap
    diamond = np.array([[0, -1], [1, 0], [0, 1], [-1, 0]], dtype=float) * 0.7 + [1.6, 1.6]
    assert not hulls_overlap(square, diamond)  # only an edge normal of the diamond separates


@pytest.mark.parametrize("flexure_mm, height_mm", [(13.0, 16.0), (10.0, 18.0), (20.0, 16.0)])
def test_equal_boxes_touch_at_the_closed_form(flexure_mm, height_mm):
    hull = outline_hull_xy(vertices(box(14, height_mm)))
    for side in (1, -1):
        touch = first_touch_angle_rad(hull, hull, arc_pose(14.0, flexure_mm), side)
        expected = 2 * flexure_mm / height_mm
        if expected < math.pi:
            assert touch == pytest.approx(expected, abs=3e-9)
        else:
            assert touch == math.inf


@pytest.mark.parametrize("h1, h2", [(16.0, 12.0), (12.0, 18.0)])
def test_unequal_boxes_agree_with_mesh_booleans(h1, h2):
    proximal, distal = box(14, h1), box(16, h2)
    pose = arc_pose(14.0, 13.0)
    touch = first_touch_angle_rad(outline_hull_xy(vertices(proximal)),
                                  outline_hull_xy(vertices(distal)), pose, 1)
    assert math.isfinite(touch)

    def overlap(q):
        m = pose(q)
        moved = distal.transform(np.array([[m[0, 0], m[0, 1], 0, m[0, 2]],
                                           [m[1, 0], m[1, 1], 0, m[1, 2]], [0, 0, 1, 0]]))
        return (proximal ^ moved).volume()

    assert overlap(touch - 1e-4) == 0.0
    assert overlap(touch + 1e-2) > 0.0


def test_place_applies_a_planar_pose():
    pose = arc_pose(14.0, 13.0)(0.0)
    assert np.allclose(place(np.array([[0.0, 0.0]]), pose), [[27.0, 0.0]])

"""The smooth crossing channel and its printed section, against closed forms and independent solids."""

import math

import numpy as np
import pytest
from manifold3d import CrossSection, FillRule, Manifold

from fabgen.geometry.channel import (chamfer_extra_mm3, channel_path_mm, polyline_length_mm,
                                     polyline_turning_rad, s_curve, section_area_mm2, section_polygon,
                                     trumpet_extra_mm3, trumpet_profile_mm)
from fabgen.geometry.shapes import LinkShape, channel_turning_rad

L, H, A = 14.0, 6.0, 4.3  # the template's link, tendon offset and pocket depth (tab 4 + 0.3)
KINKED_ALPHA = math.atan2(2 * H, L - 2 * A)


def crossing(**overrides) -> LinkShape:
    values = dict(length_mm=L, height_mm=16.0, width_mm=25.0, flexure_thickness_mm=2.5, flexure_width_mm=21.0,
                  tab_mm=4.0, pocket_clearance_mm=0.15, thickness_clearance_mm=0.0, depth_clearance_mm=0.3,
                  tendon_offset_mm=H, channel_diameter_mm=1.3, chamfer_mm=0.4, entry_side=1, exit_side=-1,
                  has_proximal_pocket=True, has_distal_pocket=True, bend_radius_mm=5.0, printed_on_side=True,
                  layer_mm=0.2)
    return LinkShape(**{**values, **overrides})


def _headings(points):
    steps = np.diff(points, axis=0)
    return np.arctan2(steps[:, 1], steps[:, 0])


@pytest.mark.parametrize("radius", [2.0, 4.0, 5.0, 6.0])
def test_s_curve_joins_the_faces_level_and_never_bends_tighter_than_its_radius(radius):
    path = s_curve(0.0, L, H, -H, radius, KINKED_ALPHA, 0.6)
    p = path.points_mm
    assert np.allclose(p[0], (0, H)) and np.allclose(p[-1], (L, -H))
    heading = _headings(p)
    assert abs(heading[0]) < 1e-12 and abs(heading[-1]) < 1e-12  # leaves and enters along x
    assert path.run_mm >= 0.6 - 1e-9
    # curvature: turning per length, at every vertex, is at most 1/R (chords of an arc of R: exactly)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    turn = np.abs(np.diff(heading))
    local = turn / (0.5 * (steps[:-1] + steps[1:]))
    assert np.all(local <= 1 / radius * (1 + 1e-3))
    # point symmetry about the middle: the S is the same seen from either face
    assert np.allclose(p + p[::-1], np.array([L, 0.0]), atol=1e-9)


def test_the_smooth_channel_turns_as_much_as_the_kinked_one_it_replaces():
    """Capstan loss goes with the total turning: the default S keeps the kinked diagonal's arc angle."""
    kinked = np.array([(0, H), (A, H), (L - A, -H), (L, -H)])
    kinked_turning = polyline_turning_rad(kinked)
    assert kinked_turning == pytest.approx(2 * KINKED_ALPHA)  # two kinks of alpha each
    smooth = channel_turning_rad(crossing())
    print(f"\nturning: kinked {kinked_turning:.4f} rad ({math.degrees(kinked_turning):.1f}°), "
          f"smooth S of 5 mm {smooth:.4f} rad")
    assert smooth == pytest.approx(kinked_turning, rel=1e-9)
    # a radius too large for that angle turns more, and says so in its own figure
    wide = channel_turning_rad(crossing(bend_radius_mm=5.5))
    assert wide > kinked_turning


def test_an_s_of_too_large_a_radius_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="no S-curve of radius 8 mm rises 12 mm in 14 mm"):
        s_curve(0.0, L, H, -H, 8.0, KINKED_ALPHA, 0.6)
    with pytest.raises(Exception, match="bend_radius_mm = 8"):
        crossing(bend_radius_mm=8.0)


def test_the_jog_to_a_counterbore_is_the_least_turning_s_that_fits():
    path = s_curve(4.3, 11.0, 6.0, 5.25, 5.0, None, 0.5)
    # a tiny jog with no middle straight would turn 2 acos(1 - dy / 2R); with runs of 0.5 mm it is less
    # than that bound and more than the straight line's 2 atan(dy / dx)
    assert 2 * math.atan(0.75 / 6.7) < path.turning_rad < 2 * math.acos(1 - 0.75 / 10)
    assert path.run_mm == pytest.approx(0.5)


@pytest.mark.parametrize("stretch, flank", [(0.0, 0.0), (0.2, 0.0), (0.0, 45.0), (0.25, 45.0), (0.2, 60.0)])
def test_section_area_is_the_shape_the_polygon_draws(stretch, flank):
    fine = section_polygon(1.0, stretch, flank, segments=4096)
    x, y = fine[:, 0], fine[:, 1]
    shoelace = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert shoelace == pytest.approx(section_area_mm2(1.0, stretch, flank), rel=1e-5)


@pytest.mark.parametrize("flank", [45.0, 60.0])
def test_teardrop_flanks_meet_at_their_apex_tangent_to_the_bore(flank):
    r, s = 0.65, 0.2
    p = section_polygon(r, s, flank)
    i = int(np.argmax(p[:, 1]))
    apex = p[i]
    assert apex == pytest.approx((0.0, s / 2 + r / math.cos(math.radians(flank))))
    for neighbour in (p[i - 1], p[(i + 1) % len(p)]):
        slope = abs((apex[1] - neighbour[1]) / (apex[0] - neighbour[0]))
        assert slope == pytest.approx(math.tan(math.radians(flank)))  # steep enough to print bare
        # the flank meets the circle at a tangent: its foot is on the circle, at right angles to the radius
        foot = neighbour - np.array([0.0, s / 2])
        assert np.linalg.norm(foot) == pytest.approx(r)
        assert abs(np.dot(foot, apex - neighbour)) < 1e-9
    # the last gap a closing layer of 0.2 mm spans over a 60° flank is under one 0.45 mm bead
    if flank == 60.0:
        assert 2 * 0.2 / math.tan(math.radians(flank)) < 0.45


def test_chamfer_volume_is_the_hull_of_its_two_sections():
    """The prismatoid of a section r + k at the face and r at depth k, less the bore, by manifold3d."""
    r, k, s = 0.65, 0.4, 0.2
    for flank in (0.0, 45.0, 60.0):
        wide, narrow = section_polygon(r + k, s, flank, 512), section_polygon(r, s, flank, 512)
        points = np.vstack([np.column_stack([np.zeros(len(wide)), wide]),
                            np.column_stack([np.full(len(narrow), k), narrow])])
        hull = Manifold.hull_points(points).volume()
        assert hull - section_area_mm2(r, s, flank) * k == pytest.approx(
            chamfer_extra_mm3(r, k, s, flank), rel=2e-3)


def test_rounded_exit_volume_is_its_revolved_profile():
    r, guide, growth = 0.65, 5.0, 0.55
    profile = trumpet_profile_mm(r, guide, growth, steps=400)
    outline = [(0.0, 0.0)] + [(rho, x) for x, rho in profile] + [(0.0, profile[-1, 0])]
    solid = CrossSection([np.array(outline)], FillRule.Positive).revolve(512)
    bore = math.pi * r * r * profile[-1, 0]
    assert solid.volume() - bore == pytest.approx(trumpet_extra_mm3(r, guide, growth), rel=2e-3)
    # the profile is an arc of the guide's radius, tangent to the bore where it ends
    assert profile[0, 1] == pytest.approx(r + growth) and profile[-1, 1] == pytest.approx(r)
    slope = np.diff(profile[:, 1]) / np.diff(profile[:, 0])
    assert abs(slope[-1]) < 0.05


def test_channel_path_length_is_the_route_the_tendon_runs():
    shape = crossing()
    path = channel_path_mm(shape)
    assert polyline_length_mm(path) > math.hypot(L, 2 * H)  # longer than the straight diagonal
    straight = crossing(exit_side=1)
    assert polyline_length_mm(channel_path_mm(straight)) == pytest.approx(L)

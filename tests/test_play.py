"""The fit's play: a tab rocking in its slot, a pin's tilt, a joint's sum, the fingertip's worst shift."""

import itertools
import math

import numpy as np
import pytest
from manifold3d import CrossSection

from fabgen.assembly import _tip_shift_mm, joint_play
from fabgen.geometry.features import PinHoles, pin_tilt_rad, pocket_play_rad, slot_rocking_rad
from fabgen.mechanics.chain import Chain
from fabgen.pipeline import build, solve

from conftest import SIXTH


def _fits(theta: float, length: float, thickness: float, slot: float) -> bool:
    """Brute force: the tilted rectangle, centred, inside the slot (by a boolean of polygons)."""
    c, s = math.cos(theta), math.sin(theta)
    corners = np.array([(-length / 2, -thickness / 2), (length / 2, -thickness / 2), (length / 2, thickness / 2),
                        (-length / 2, thickness / 2)]) @ np.array([[c, s], [-s, c]])
    plate = CrossSection([corners])
    strip = CrossSection.square((4 * length, slot)).translate((-2 * length, -slot / 2))
    return (plate - strip).area() < 1e-9


@pytest.mark.parametrize("clearance, thickness, depth", [(0.15, 2.5, 4.0), (0.05, 2.5, 4.3), (0.2, 1.75, 16.0)])
def test_slot_rocking_is_where_the_tilted_plate_first_jams(clearance, thickness, depth):
    theta = slot_rocking_rad(clearance, thickness, depth)
    slot = thickness + 2 * clearance
    assert _fits(theta * (1 - 1e-6), depth, thickness, slot)
    assert not _fits(theta * (1 + 1e-3) + 1e-9, depth, thickness, slot)


def test_the_issues_figure_a_loose_tab_rocks_about_0_075_rad_per_pocket():
    # 2.5 mm tab in a 2.8 mm pocket, 4 mm deep: 0.3 / 4
    assert slot_rocking_rad(0.15, 2.5, 4.0) == pytest.approx(0.3 / 4, rel=0.03)
    assert slot_rocking_rad(0.0, 2.5, 4.0) == 0.0 == slot_rocking_rad(-0.05, 2.5, 4.0)


def test_a_pin_held_by_both_walls_bounds_the_rocking():
    pins = PinHoles(pin_diameter_mm=1.75, diameter_mm=1.9, inset_mm=2.2, offset_mm=7.65, tab_diameter_mm=1.75)
    tilt = pin_tilt_rad(pins, 2.5, 16.0)
    # the TPU tab grips the pin (line to line); the pin tilts in the link's 16 mm of holes: about 0.15 / 16
    assert tilt == pytest.approx(0.15 / 16, rel=0.02)
    assert pocket_play_rad(0.15, 2.5, 4.0, pins, 16.0) == pytest.approx(tilt)  # loose slot: the pin holds
    assert pocket_play_rad(0.001, 2.5, 4.0, pins, 16.0) == pytest.approx(slot_rocking_rad(0.001, 2.5, 4.0))
    loose_tab = PinHoles(1.75, 1.9, 2.2, 7.65, tab_diameter_mm=1.9)
    assert pin_tilt_rad(loose_tab, 2.5, 16.0) > 5 * tilt  # a loose tab hole lets the plate tilt on its pin


def test_worst_tip_shift_is_the_worst_of_every_sign_combination():
    """The support-function maximum against all 2^k sign choices of the pockets' plays."""
    chain = Chain.of([13.0] * 3, 6.0, [14.0] * 3)
    q = np.array([0.4, 0.3, 0.2])
    pockets = [(0, 11.85, 0.004), (1, 2.15, 0.003), (1, 11.85, 0.002), (2, 2.15, 0.005), (2, 11.85, 0.001),
               (3, 2.15, 0.002)]
    worst = _tip_shift_mm(chain, q, pockets, base_length_mm=14.0)
    points, heading = chain.poses_mm(q[None, :])
    points, heading = points[0], heading[0]
    tip = points[-1]
    arms = []
    for link, x, play in pockets:
        origin, theta, along = (points[0], 0.0, x - 14.0) if link == 0 else (points[2 * link - 1],
                                                                              heading[2 * link - 1], x)
        centre = origin + along * np.array([math.cos(theta), math.sin(theta)])
        arms.append(play * np.array([-(tip - centre)[1], (tip - centre)[0]]))
    brute = max(np.linalg.norm(np.sum(np.array(signs)[:, None] * arms, axis=0))
                for signs in itertools.product((-1, 1), repeat=len(arms)))
    assert worst == pytest.approx(brute, rel=1e-5)


@pytest.fixture(scope="module")
def template_play():
    design, (solution,) = solve(SIXTH)
    from fabgen.fabrication import finger_play

    return finger_play(design, solution), solution


def test_with_the_pin_and_the_default_fit_every_joint_plays_under_0_01_rad(template_play):
    play, _ = template_play
    print(f"\nplay per joint at the default fit: {play.per_joint_rad}; the pins' limit "
          f"{play.pin_limit_per_joint_rad[0]:.4f} rad, tip {play.pin_limit_tip_at_rest_mm:.2f} mm at rest, "
          f"{play.pin_limit_tip_at_full_force_mm:.2f} mm at full force")
    assert len(play.per_joint_rad) == 7 and max(play.per_joint_rad) < 0.01
    # however loose the slot prints, the pins hold a joint to twice a pin's tilt in its link
    assert all(p < 0.02 for p in play.pin_limit_per_joint_rad)
    assert play.pin_limit_tip_at_rest_mm > 0


def test_play_grows_with_a_loose_thickness_fit_until_the_pins_take_over(template_play):
    _, solution = template_play
    design, (solution,) = solve(SIXTH)
    from fabgen.fabrication import plan_parts

    links = [p.shape for p in plan_parts(solution, design) if p.role in ("base", "link", "tip")]
    rest, full = np.zeros(7), solution.quantised.angle_rad[-1]
    import dataclasses

    plays = []
    for clearance in (0.0, 0.005, 0.02, 0.2):
        loose = [dataclasses.replace(s, thickness_clearance_mm=clearance) for s in links]
        plays.append(joint_play(loose, 2.5, solution.chain, rest, full))
    per_joint = [p.per_joint_rad[0] for p in plays]
    assert per_joint[0] == 0 < per_joint[1] < per_joint[2] <= per_joint[3]
    assert per_joint[1] == pytest.approx(2 * slot_rocking_rad(0.005, 2.5, 4.0))
    assert per_joint[3] == pytest.approx(plays[0].pin_limit_per_joint_rad[0])  # the pins hold it
    assert plays[1].tip_at_rest_mm > 0 and plays[3].tip_at_rest_mm == pytest.approx(
        plays[0].pin_limit_tip_at_rest_mm)


def test_the_manifest_and_solve_give_the_same_play(tmp_path, template_play):
    play, _ = template_play
    manifest = build(SIXTH, tmp_path).out_dir / "sixth" / "manifest.json"
    import json

    record = json.loads(manifest.read_text())
    assert record["play"]["per_joint_rad"] == list(play.per_joint_rad)
    assert [j["play_rad"] for j in record["joints"]] == list(play.per_joint_rad)
    assert record["play"]["pin_limit_tip_at_rest_mm"] == pytest.approx(play.pin_limit_tip_at_rest_mm)
    assert "pin-retained" in record["play"]["model"]

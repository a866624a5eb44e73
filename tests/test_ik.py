"""Inverse kinematics of the planar chain and its analytic fingertip Jacobian (Sec. II-A)."""

import numpy as np
import pytest

from fabgen.errors import SolveError
from fabgen.mechanics.ik import (
    fingertip_jacobian_mm,
    fingertip_pose,
    fingertip_pose_and_jacobian,
    solve_ik,
)
from fabgen.mechanics.statics import (
    chain_poses_mm,
    fingertip_mm,
    solve_joint_angles_rad,
)
from fabgen.units import TOLERANCES

L_MM, H_MM, LINK_MM, N = 13.0, 6.0, 14.0, 7
FIRST_SYNERGY = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])


def numeric_jacobian(q, l, link, eps=1e-6):
    """Central differences of the statics module's own forward kinematics."""
    out = np.zeros((q.shape[0], 2, q.shape[1]))
    for j in range(q.shape[1]):
        step = np.zeros(q.shape[1])
        step[j] = eps
        out[:, :, j] = (fingertip_mm(q + step, l, link) - fingertip_mm(q - step, l, link)) / (2 * eps)
    return out


def angle_sets():
    rng = np.random.default_rng(7)
    series = TOLERANCES.series_rad
    return np.vstack([
        np.zeros(N),
        rng.uniform(-1.2, 1.2, (6, N)),
        # around the Taylor-series switch of c'(q), both sides and both signs
        np.array([series * (1 - 1e-9), series * (1 + 1e-9), -series, 1e-7, -1e-4, 0.05, 0.0]),
        np.full(N, 2.5),
    ])


@pytest.mark.parametrize("l, link", [
    (L_MM, LINK_MM),
    (np.array([13.0, 12.0, 14.0, 11.0, 15.0, 13.0, 10.0]), np.array([14, 9, 20, 14, 5, 14, 30.0])),
    (L_MM, 0.0),
])
def test_jacobian_matches_finite_differences(l, link):
    q = angle_sets()
    analytic = fingertip_jacobian_mm(q, l, link)
    numeric = numeric_jacobian(q, l, link)
    error = np.max(np.abs(analytic - numeric))
    print(f"max |analytic - numeric| = {error:.2e} mm/rad")
    assert analytic.shape == (q.shape[0], 2, N)
    assert error < 1e-6


def test_jacobian_at_rest_is_perpendicular_with_the_lever_arms():
    # at rest joint j's motion is +y, lever = half its flexure (the chord's slope is l/2) plus
    # everything distal of it
    jac = fingertip_jacobian_mm(np.zeros((1, N)), L_MM, LINK_MM)[0]
    lever = np.array([L_MM / 2 + LINK_MM + (N - 1 - j) * (L_MM + LINK_MM) for j in range(N)])
    assert np.allclose(jac[0], 0.0, atol=1e-12)
    assert np.allclose(jac[1], lever, rtol=1e-12)


def test_pose_agrees_with_the_statics_chain():
    q = angle_sets()
    tip, heading = fingertip_pose(q, L_MM, LINK_MM)
    points, headings = chain_poses_mm(q, L_MM, LINK_MM)
    assert np.allclose(tip, points[:, -1], atol=1e-12)
    assert np.allclose(heading, headings[:, -1], atol=1e-14)
    assert np.allclose(heading, q.sum(axis=1))
    tip2, _, heading2 = fingertip_pose_and_jacobian(q, np.full(N, L_MM), np.full(N, LINK_MM))
    assert np.array_equal(tip, tip2) and np.array_equal(heading, heading2)


def known_trajectory():
    """A joint trajectory whose fingertip path the IK must reproduce: first synergy plus a wiggle."""
    force = np.linspace(0.0, 1.0, 31)
    q = solve_joint_angles_rad(FIRST_SYNERGY, np.ones(N), force, L_MM, H_MM)
    q = q + 0.15 * np.sin(np.linspace(0, 3, 31))[:, None] * np.linspace(-1, 1, N)[None, :]
    q[0] = 0.0
    return q


def test_ik_reproduces_forward_kinematics_of_known_angles():
    q_known = known_trajectory()
    target = fingertip_mm(q_known, L_MM, LINK_MM)
    ik = solve_ik(target, L_MM, LINK_MM, n_joints=N)
    reached = fingertip_mm(ik.angle_rad, L_MM, LINK_MM)  # checked with the statics module's FK
    print(f"IK max residual {ik.max_residual_mm:.2e} mm, steps per sample {ik.iterations.tolist()}")
    assert ik.angle_rad.shape == q_known.shape
    assert ik.heading_residual_rad is None
    assert np.max(np.linalg.norm(reached - target, axis=1)) < 1e-6
    assert np.allclose(ik.residual_mm, np.linalg.norm(reached - target, axis=1), atol=1e-12)
    assert ik.max_residual_mm < 1e-6
    # the rest sample is solved by the seed itself; the chain is redundant, so the IK is free
    # to pick other angles than the known ones, and does
    assert ik.iterations[0] == 0 and np.all(ik.angle_rad[0] == 0.0)
    assert np.max(np.abs(ik.angle_rad - q_known)) > 1e-3


def test_ik_with_orientation_matches_position_and_heading():
    q_known = known_trajectory()
    target, heading = fingertip_pose(q_known, L_MM, LINK_MM)
    ik = solve_ik(target, L_MM, LINK_MM, phi_rad=heading, n_joints=N)
    reached = fingertip_mm(ik.angle_rad, L_MM, LINK_MM)
    print(f"IK with phi: residual {ik.max_residual_mm:.2e} mm, "
          f"heading {np.max(ik.heading_residual_rad):.2e} rad")
    assert np.max(np.linalg.norm(reached - target, axis=1)) < 1e-6
    assert np.max(np.abs(ik.angle_rad.sum(axis=1) - heading)) < 1e-8
    assert np.max(ik.heading_residual_rad) < 1e-8
    # without phi the heading is left free and comes out different
    free = solve_ik(target, L_MM, LINK_MM, n_joints=N)
    assert np.max(np.abs(free.angle_rad.sum(axis=1) - heading)) > 1e-3


def test_ik_is_seeded_from_the_previous_sample():
    # the same target twice in a row: the second sample starts at the solution and takes no step
    q_known = known_trajectory()[:6]
    target = fingertip_mm(q_known, L_MM, LINK_MM)
    doubled = np.repeat(target, 2, axis=0)
    ik = solve_ik(doubled, L_MM, LINK_MM, n_joints=N)
    assert np.all(ik.iterations[1::2] == 0)
    assert np.array_equal(ik.angle_rad[0::2], ik.angle_rad[1::2])


def test_unreachable_target_reports_its_residual():
    target = np.array([[189.0, 0.0], [150.0, 60.0], [400.0, 0.0]])
    ik = solve_ik(target, L_MM, LINK_MM, n_joints=N)
    assert ik.residual_mm[1] < 1e-6
    assert ik.residual_mm[2] == pytest.approx(400.0 - 189.0, rel=1e-6)  # best: straight finger


def test_bad_input_is_refused():
    with pytest.raises(SolveError, match="samples × 2"):
        solve_ik(np.zeros((4, 3)), L_MM, LINK_MM, n_joints=N)
    with pytest.raises(SolveError, match="ambiguous"):
        solve_ik(np.zeros((4, 2)), L_MM, LINK_MM)
    with pytest.raises(SolveError, match="phi_rad"):
        solve_ik(np.zeros((4, 2)), L_MM, LINK_MM, phi_rad=np.zeros(3), n_joints=N)
    with pytest.raises(SolveError, match="non-finite"):
        solve_ik(np.array([[np.nan, 0.0]]), L_MM, LINK_MM, n_joints=N)

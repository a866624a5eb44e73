"""Inverse kinematics of the planar chain (Sec. II-A); the chain's own kinematics: test_chain.py."""

import numpy as np
import pytest

from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.ik import solve_ik
from fabgen.mechanics.statics import solve_joint_angles_rad

L_MM, H_MM, LINK_MM, N = 13.0, 6.0, 14.0, 7
FIRST_SYNERGY = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
CHAIN = Chain.of(L_MM, H_MM, LINK_MM, n_joints=N)


def fingertip_mm(q):
    return CHAIN.tip_pose_mm(q)[0]


def known_trajectory():
    """A joint trajectory whose fingertip path the IK must reproduce: first synergy plus a wiggle."""
    force = np.linspace(0.0, 1.0, 31)
    q = solve_joint_angles_rad(CHAIN, FIRST_SYNERGY, np.ones(N), force)
    q = q + 0.15 * np.sin(np.linspace(0, 3, 31))[:, None] * np.linspace(-1, 1, N)[None, :]
    q[0] = 0.0
    return q


def test_ik_reproduces_forward_kinematics_of_known_angles():
    q_known = known_trajectory()
    target = fingertip_mm(q_known)
    ik = solve_ik(CHAIN, target)
    reached = fingertip_mm(ik.angle_rad)  # checked with the chain's forward kinematics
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
    target, heading = CHAIN.tip_pose_mm(q_known)
    ik = solve_ik(CHAIN, target, phi_rad=heading)
    reached = fingertip_mm(ik.angle_rad)
    print(f"IK with phi: residual {ik.max_residual_mm:.2e} mm, "
          f"heading {np.max(ik.heading_residual_rad):.2e} rad")
    assert np.max(np.linalg.norm(reached - target, axis=1)) < 1e-6
    assert np.max(np.abs(ik.angle_rad.sum(axis=1) - heading)) < 1e-8
    assert np.max(ik.heading_residual_rad) < 1e-8
    # without phi the heading is left free and comes out different
    free = solve_ik(CHAIN, target)
    assert np.max(np.abs(free.angle_rad.sum(axis=1) - heading)) > 1e-3


def test_ik_is_seeded_from_the_previous_sample():
    # the same target twice in a row: the second sample starts at the solution and takes no step
    q_known = known_trajectory()[:6]
    target = fingertip_mm(q_known)
    doubled = np.repeat(target, 2, axis=0)
    ik = solve_ik(CHAIN, doubled)
    assert np.all(ik.iterations[1::2] == 0)
    assert np.array_equal(ik.angle_rad[0::2], ik.angle_rad[1::2])


def test_unreachable_target_reports_its_residual():
    target = np.array([[189.0, 0.0], [150.0, 60.0], [400.0, 0.0]])
    ik = solve_ik(CHAIN, target)
    assert ik.residual_mm[1] < 1e-6
    assert ik.residual_mm[2] == pytest.approx(400.0 - 189.0, rel=1e-6)  # best: straight finger


def test_bad_input_is_refused():
    with pytest.raises(SolveError, match="samples × 2"):
        solve_ik(CHAIN, np.zeros((4, 3)))
    with pytest.raises(SolveError, match="phi_rad"):
        solve_ik(CHAIN, np.zeros((4, 2)), phi_rad=np.zeros(3))
    with pytest.raises(SolveError, match="non-finite"):
        solve_ik(CHAIN, np.array([[np.nan, 0.0]]))
    with pytest.raises(SolveError, match="for a chain of 7 joints"):
        solve_ik(CHAIN, np.zeros((4, 2)), seed_rad=np.zeros(3))

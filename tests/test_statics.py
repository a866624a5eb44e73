"""Forward statics k q = f J(q) and the planar kinematics of the chain."""

import numpy as np
import pytest

from fabgen.errors import SolveError
from fabgen.mechanics.statics import chain_poses_mm, fingertip_mm, solve_joint_angles_rad
from fabgen.mechanics.tendon import routed_jacobian_mm

K = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
SIDES = np.array([-1, 1, 1, -1, 1, 1, 1])
FORCE = np.linspace(0.0, 1.2, 13)


def test_equilibrium_residual_vanishes():
    q = solve_joint_angles_rad(K, SIDES, FORCE, 13.0, 6.0)
    residual = K * q - FORCE[:, None] * routed_jacobian_mm(q, SIDES, 13.0, 6.0)
    assert np.max(np.abs(residual)) < 1e-12
    assert np.all(np.sign(q[1:]) == SIDES)  # switched joints bend the other way
    assert np.all(q[0] == 0)


def test_linear_model_has_the_closed_form():
    q = solve_joint_angles_rad(K, SIDES, FORCE, 13.0, 6.0, model="linear")
    assert np.allclose(q, FORCE[:, None] * SIDES * 6.0 / K, rtol=1e-14, atol=0)


def test_unstable_joint_is_refused():
    # dT/dq at rest is l/12; a joint softer than f l / 12 has no stable equilibrium
    with pytest.raises(SolveError, match="joint 1"):
        solve_joint_angles_rad(np.array([0.5]), np.array([1]), np.array([0.0, 10.0]), 13.0, 6.0)


def test_straight_finger_tip():
    tip = fingertip_mm(np.zeros((1, 7)), 13.0, 13.0)
    assert np.allclose(tip, [[182.0, 0.0]], atol=1e-12)


def test_arcs_without_links_form_one_circle():
    n, l, q = 5, 13.0, 0.3
    tip = fingertip_mm(np.full((1, n), q), l, 0.0)[0]
    theta, radius = n * q, n * l / (n * q)
    assert np.allclose(tip, [radius * np.sin(theta), radius * (1 - np.cos(theta))], atol=1e-12)


def test_one_module_by_hand():
    q, l, link = 0.7, 13.0, 14.0
    points, heading = chain_poses_mm(np.array([[q]]), l, link)
    r = l / q
    arc_end = np.array([r * np.sin(q), r * (1 - np.cos(q))])
    assert np.allclose(points[0, 1], arc_end)
    assert np.allclose(points[0, 2], arc_end + link * np.array([np.cos(q), np.sin(q)]))
    assert np.allclose(heading[0], [0.0, q, q])
    # negative angles curl toward -y
    assert fingertip_mm(np.array([[-q]]), l, link)[0, 1] < 0

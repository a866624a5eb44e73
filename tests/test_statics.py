"""Forward statics k q = f J(q) of the chain."""

import numpy as np
import pytest

from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.mechanics.tendon import routed_jacobian_mm

K = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
SIDES = np.array([-1, 1, 1, -1, 1, 1, 1])
FORCE = np.linspace(0.0, 1.2, 13)
CHAIN = Chain.of(13.0, 6.0, 14.0, n_joints=7)


def test_equilibrium_residual_vanishes():
    q = solve_joint_angles_rad(CHAIN, K, SIDES, FORCE)
    residual = K * q - FORCE[:, None] * routed_jacobian_mm(q, SIDES, 13.0, 6.0)
    assert np.max(np.abs(residual)) < 1e-12
    assert np.all(np.sign(q[1:]) == SIDES)  # switched joints bend the other way
    assert np.all(q[0] == 0)


def test_linear_model_has_the_closed_form():
    linear = Chain.of(13.0, 6.0, 14.0, "linear", n_joints=7)
    q = solve_joint_angles_rad(linear, K, SIDES, FORCE)
    assert np.allclose(q, FORCE[:, None] * SIDES * 6.0 / K, rtol=1e-14, atol=0)


def test_unstable_joint_is_refused_naming_the_joint_and_the_force():
    # dT/dq at rest is l/12; a joint softer than f l / 12 has no stable equilibrium
    one = Chain.of(13.0, 6.0, 14.0, n_joints=1)
    with pytest.raises(SolveError, match="joint 1: no stable equilibrium at a tendon force of 10 N") as info:
        solve_joint_angles_rad(one, np.array([0.5]), np.array([1]), np.array([0.0, 10.0]))
    assert info.value.joint == 1 and info.value.field == ""
    two = Chain.of(13.0, 6.0, 14.0, n_joints=2)
    with pytest.raises(SolveError, match="joint 2: ") as info:
        solve_joint_angles_rad(two, np.array([20.0, 0.5]), np.array([1, 1]), np.array([0.0, 10.0]))
    assert info.value.joint == 2


def test_shapes_must_fit_the_chain():
    with pytest.raises(SolveError, match="for a chain of 7 joints"):
        solve_joint_angles_rad(CHAIN, K[:3], SIDES[:3], FORCE)

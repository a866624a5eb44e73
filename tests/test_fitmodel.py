"""The fit's forward model: analytic Jacobians of both parametrisations, and what the bounds promise."""

import numpy as np
import pytest

from fabgen.mechanics.chain import Chain
from fabgen.mechanics.fitmodel import FitModel, sides_of
from fabgen.mechanics.path import FingertipTarget
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.mechanics.tendon import routed_jacobian_slope_mm

N = 5
CHAIN = Chain.of(13.0, 6.0, 14.0, n_joints=N)
K = np.array([8.0, 11.0, 9.0, 16.0, 30.0])
SIDES = np.array([1.0, -1.0, 1.0, 1.0, 1.0])
FORCE = np.linspace(0.0, 1.0, 9)


def model(match="points", phi=False):
    tip = CHAIN.tip_pose_mm(solve_joint_angles_rad(CHAIN, K, SIDES, FORCE))[0]
    target = FingertipTarget.of(tip + 0.3, FORCE, match,
                                np.linspace(0, 1, FORCE.size) if phi else None, 50.0)
    return FitModel.of(CHAIN, target, 4.693, 46.052)


def finite_difference(residual, x, step=1e-7):
    return np.stack([(residual(x + step * e) - residual(x - step * e)) / (2 * step)
                     for e in np.eye(x.size)], axis=1)


@pytest.mark.parametrize("match, phi", [("points", False), ("points", True), ("path", False)])
def test_gauge_jacobian_matches_finite_differences(match, phi):
    fit = model(match, phi)
    x = np.append(1.0 / (1.5 * K), 1.5)  # material compliance and force factor
    r, jac = fit.gauge(SIDES, x)
    assert np.allclose(fit.stiffness_of(x), K, rtol=1e-15)
    numeric = finite_difference(lambda v: fit.gauge(SIDES, v, jacobian=False)[0], x, step=1e-9)
    assert np.allclose(jac, numeric, rtol=1e-5, atol=1e-3)
    # the flat gauge direction: w -> w t, alpha -> alpha / t changes nothing
    assert np.allclose(jac[:, :-1] @ x[:-1], jac[:, -1] * x[-1], rtol=1e-9)


@pytest.mark.parametrize("match", ["points", "path"])
def test_compliance_jacobian_matches_finite_differences_and_passes_through_rigid(match):
    fit = model(match)
    c = SIDES / K
    r, jac = fit.compliance(c)
    numeric = finite_difference(lambda v: fit.compliance(v, jacobian=False)[0], c, step=1e-8)
    assert np.allclose(jac, numeric, rtol=1e-5, atol=1e-5)
    # at c = 0 a joint is rigid; the derivative there is the linear model's, f h per unit c
    rigid = c.copy()
    rigid[1] = 0.0
    _, jac0 = fit.compliance(rigid)
    across = finite_difference(lambda v: fit.compliance(v, jacobian=False)[0], rigid, step=1e-6)
    assert np.allclose(jac0[:, 1], across[:, 1], rtol=1e-3, atol=1e-4)
    assert sides_of(np.array([-1e-3, 0.0, 2e-3]), (1, -1, 1)) == (-1, -1, 1)


def test_bounds_keep_every_joint_stable_and_under_half_a_turn():
    fit = model()
    lower, upper = fit.gauge_bounds()
    softest = fit.stiffness_of(upper)  # every joint at its softest, the largest force factor
    assert np.allclose(softest, fit.k_floor)
    q = solve_joint_angles_rad(CHAIN, softest, SIDES, FORCE)  # raises if one would snap
    margin = softest - FORCE[-1] * routed_jacobian_slope_mm(q[-1], SIDES, 13.0, 6.0)
    assert np.all(margin > 0) and np.all(np.abs(q[-1]) < CHAIN.angle_limit_rad)
    assert upper[0] / lower[0] == pytest.approx(46.052 / 4.693)  # the ratio span
    c_lower, c_upper = fit.compliance_bounds(SIDES, np.array([True, False, False, True, True]))
    assert c_lower[1] == -1 / fit.k_floor and c_upper[1] == 0.0  # forced switched keeps its sign
    assert c_lower[2] == 0.0 and c_upper[0] == 1 / fit.k_floor

"""Forward statics k u = f_i T(u): the model's range, the capstan friction and its derivatives."""

import numpy as np
import pytest
from scipy.special import lambertw

from fabgen.enums import Branch
from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.friction import friction_sign, solve_lower, span_tensions_n
from fabgen.mechanics.statics import (OK, PAST_CONTACT, PAST_RADIUS, equilibrium,
                                      solve_joint_angles_rad)
from fabgen.mechanics.tendon import jacobian_mm, jacobian_slope_mm, routed_jacobian_mm

K = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
SIDES = np.array([-1, 1, 1, -1, 1, 1, 1])
FORCE = np.linspace(0.0, 1.2, 13)
CHAIN = Chain.of(13.0, 6.0, 14.0, n_joints=7)
#: a crossing link turns its tendon by about 1.2 rad on the template (two kinks)
FRICTION = CHAIN.replaced(friction_mu=0.15, crossing_turn_rad=np.array([0, .9, 1.1, 1.2, .8, 1.0, 1.3]))


def old_newton(chain, k, sides, force, max_iter=60):
    """The frictionless solver fabgen had before the capstan model (reference)."""
    k, s, f = k[None, :], sides.astype(float), force[:, None]
    q = f * s[None, :] * chain.offset_mm[None, :] / k
    for _ in range(max_iter):
        step = (k * q - f * chain.tendon_jacobian_mm(q, s)) / (k - f * chain.tendon_slope_mm(q, s))
        q = q - step
        if np.max(np.abs(step)) < 1e-13:
            return q
    raise AssertionError("reference did not converge")


def test_equilibrium_residual_vanishes():
    q = solve_joint_angles_rad(CHAIN, K, SIDES, FORCE)
    residual = K * q - FORCE[:, None] * routed_jacobian_mm(q, SIDES, 13.0, 6.0)
    assert np.max(np.abs(residual)) < 1e-12
    assert np.all(np.sign(q[1:]) == SIDES)  # switched joints bend the other way
    assert np.all(q[0] == 0)


def test_mu_zero_reproduces_the_frictionless_statics():
    reference = old_newton(CHAIN, K, SIDES, FORCE)
    for chain in (CHAIN, FRICTION.replaced(friction_mu=0.0)):
        for branch in Branch:
            q = solve_joint_angles_rad(chain, K, SIDES, FORCE, branch)
            assert np.max(np.abs(q - reference)) <= 1e-12


@pytest.mark.parametrize("branch", list(Branch))
def test_friction_equilibrium_residual_is_below_1e_9_nmm(branch):
    eq = equilibrium(FRICTION, K, SIDES, FORCE, branch)
    assert np.all(eq.ok)
    u = np.abs(eq.angle_rad)
    tension = span_tensions_n(FORCE, u, FRICTION.turning_before_rad(SIDES), 0.15, branch)
    assert np.allclose(tension, eq.tension_n, rtol=1e-14, atol=0)
    residual = K * u - tension * jacobian_mm(u, 13.0, 6.0)
    assert np.max(np.abs(residual)) <= 1e-9
    frictionless = np.abs(solve_joint_angles_rad(CHAIN, K, SIDES, FORCE))
    if branch is Branch.FLEXING:  # the tension falls toward the tip: every joint bends less
        assert np.all(u[1:] < frictionless[1:])
    else:
        assert np.all(u[1:] > frictionless[1:])


def test_span_tensions_against_finite_differences():
    """d log f_i / d u_j is sigma for j < i, sigma / 2 for j = i and 0 beyond."""
    rng = np.random.default_rng(3)
    u = rng.uniform(0.05, 0.9, 7)
    before = FRICTION.turning_before_rad(SIDES)
    for branch in Branch:
        sigma = friction_sign(0.15, branch)
        step = 1e-6
        for j in range(7):
            up, down = u.copy(), u.copy()
            up[j] += step
            down[j] -= step
            fd = (np.log(span_tensions_n(np.array([1.3]), up[None], before, 0.15, branch))
                  - np.log(span_tensions_n(np.array([1.3]), down[None], before, 0.15, branch)))[0] / (2 * step)
            expected = np.where(np.arange(7) > j, sigma, 0.0)
            expected[j] = sigma / 2
            assert np.allclose(fd, expected, atol=1e-8)


@pytest.mark.parametrize("branch", list(Branch))
def test_equilibrium_derivative_against_finite_differences(branch):
    """du/dlog k = -A^-1 diag(u) (friction's docstring), the lower-triangular coupling included."""
    f = np.array([0.6, 1.1])
    eq = equilibrium(FRICTION, K, SIDES, f, branch)
    u = np.abs(eq.angle_rad)
    analytic = -solve_lower(eq.margin, u, eq.sigma, u[..., :, None] * np.eye(7))
    step = 1e-6
    for j in range(7):
        up, down = K.copy(), K.copy()
        up[j] *= np.exp(step)
        down[j] *= np.exp(-step)
        fd = (np.abs(solve_joint_angles_rad(FRICTION, up, SIDES, f, branch))
              - np.abs(solve_joint_angles_rad(FRICTION, down, SIDES, f, branch))) / (2 * step)
        assert np.allclose(analytic[..., j], fd, rtol=1e-6, atol=1e-9)
    assert np.all(np.triu(analytic[1], 1) == 0)  # a distal joint never moves a proximal one


def test_a_crossing_links_turning_enters_exactly_once():
    """Walk the tendon from the base to the tip turn by turn, multiplying exp(-mu theta) per turn."""
    sides = np.array([1, -1, -1, 1, 1, -1, 1])  # links 1, 3, 5, 6 cross
    eq = equilibrium(FRICTION, K, sides, np.array([1.0]))
    u = np.abs(eq.angle_rad[0])
    tension, spans = 1.0, []
    for i in range(7):  # joint i + 1 joins links i and i + 1
        tension *= np.exp(-0.15 * u[i] / 2)  # the proximal mouth of joint i + 1
        spans.append(tension)
        tension *= np.exp(-0.15 * u[i] / 2)  # the distal mouth
        if i + 1 < 7 and sides[i] != sides[i + 1]:
            tension *= np.exp(-0.15 * FRICTION.crossing_turn_rad[i + 1])  # inside link i + 1
    assert np.allclose(eq.tension_n[0], spans, rtol=1e-14)
    assert np.allclose(FRICTION.turning_before_rad(sides),
                       np.cumsum([0, .9, 0, 1.2, 0, 1.0, 1.3]))


@pytest.mark.parametrize("k, f", [(5.0, 1.0), (12.0, 2.5), (40.0, 0.3)])
def test_one_joint_has_the_lambert_w_closed_form(k, f):
    """Linear model, k u = f h exp(-+ mu u / 2): u = (2/mu) W(mu f h / 2k) flexing, -(2/mu) W(-...) extending."""
    mu, h = 0.15, 6.0
    one = Chain.of(13.0, h, 14.0, "linear", n_joints=1, friction_mu=mu)
    x = mu * f * h / (2 * k)
    flexing = solve_joint_angles_rad(one, [k], [1], [f], Branch.FLEXING)[0, 0]
    extending = solve_joint_angles_rad(one, [k], [1], [f], Branch.EXTENDING)[0, 0]
    assert flexing == pytest.approx(2 / mu * lambertw(x).real, rel=1e-12)
    assert extending == pytest.approx(-2 / mu * lambertw(-x).real, rel=1e-12)
    # the exact model: the force that holds a given bend is closed form; recover the bend
    exact = one.replaced(model="exact")
    for u in (0.2, 0.7, 1.3):
        for branch, sign in ((Branch.FLEXING, -1), (Branch.EXTENDING, 1)):
            force = k * u * np.exp(-sign * mu * u / 2) / jacobian_mm(u, 13.0, h)
            assert solve_joint_angles_rad(exact, [k], [-1], [force], branch)[0, 0] == pytest.approx(-u, rel=1e-12)


def test_the_tendon_jacobian_is_concave_inside_the_range():
    """Why the root is unique: T is concave on 0 <= u <= min(l / h, pi), so k u - f T(u) is convex."""
    for ratio in np.geomspace(0.01, 1000, 200):
        u = np.linspace(0, min(ratio, np.pi), 4001)
        assert np.all(np.diff(jacobian_slope_mm(u, 1.0, 1.0 / ratio)) <= 1e-15), ratio
    u = np.linspace(0, 2 * np.pi, 4001)  # beyond half a turn it need not be (l = 30, h = 2)
    assert np.any(np.diff(jacobian_slope_mm(u, 30, 2)) > 0)


def test_the_root_is_the_first_crossing():
    rng = np.random.default_rng(5)
    k = rng.uniform(2, 40, (50, 7))
    eq = equilibrium(CHAIN, k, np.ones(7), np.array([0.8]))
    grid = np.linspace(0, 13 / 6, 20001)
    for d in range(50):
        for i in range(7):
            if eq.status[d, 0, i] != OK:
                assert np.all(k[d, i] * grid - 0.8 * jacobian_mm(grid, 13, 6) < 0)
                continue
            first = grid[np.argmax(k[d, i] * grid - 0.8 * jacobian_mm(grid, 13, 6) > 0)]
            assert abs(eq.angle_rad[d, 0, i] - first) <= grid[1]


def test_a_root_past_the_radius_limit_is_refused():
    """Issue 11: k = 0.3, f = 0.345, l = 13, h = 6 once gave -7.37 rad for a straight joint."""
    one = Chain.of(13.0, 6.0, 14.0, n_joints=1)
    with pytest.raises(SolveError, match=r"joint 1: at a tendon force of 0.345 N: the equilibrium "
                                         r"would bend the flexure past 2.167 rad, where its radius l/q"):
        solve_joint_angles_rad(one, [0.3], [1], [0.345])
    eq = equilibrium(one, [0.3], [1], [0.0, 0.1, 0.345])
    assert list(eq.status[:, 0]) == [OK, OK, PAST_RADIUS]
    assert np.isnan(eq.angle_rad[2, 0]) and 0 < eq.angle_rad[1, 0] < 13 / 6


def test_a_root_past_the_links_contact_is_refused_naming_the_joint_and_the_force():
    two = Chain.of(13.0, 6.0, 14.0, n_joints=2, touch_angle_rad=[1.625, 0.5])
    with pytest.raises(SolveError, match="joint 2: at a tendon force of 10 N: the equilibrium would "
                                         "bend the joint past 0.5 rad, where its links touch") as info:
        solve_joint_angles_rad(two, np.array([80.0, 20.0]), np.array([1, -1]), np.array([0.0, 10.0]))
    assert info.value.joint == 2 and info.value.field == ""
    eq = equilibrium(two, np.array([80.0, 20.0]), np.array([1, -1]), np.array([0.0, 10.0]))
    assert eq.status[1, 1] == PAST_CONTACT and eq.status[1, 0] == OK
    extending = Chain.of(13.0, 6.0, 14.0, n_joints=1, touch_angle_rad=0.9, friction_mu=0.3)
    with pytest.raises(SolveError, match="at a tendon force of 2.8 N while extending"):
        solve_joint_angles_rad(extending, [20.0], [1], [2.8], Branch.EXTENDING)
    solve_joint_angles_rad(extending, [20.0], [1], [2.8], Branch.FLEXING)


def test_linear_model_has_the_closed_form():
    linear = Chain.of(13.0, 6.0, 14.0, "linear", n_joints=7)
    q = solve_joint_angles_rad(linear, K, SIDES, FORCE)
    assert np.allclose(q, FORCE[:, None] * SIDES * 6.0 / K, rtol=1e-14, atol=0)


def test_a_batch_of_designs_is_each_design_alone():
    rng = np.random.default_rng(1)
    k = rng.uniform(5, 40, (4, 7))
    sides = np.where(rng.uniform(size=(4, 7)) < 0.5, -1, 1)
    batch = equilibrium(FRICTION, k, sides, FORCE).angle_rad
    for d in range(4):
        alone = solve_joint_angles_rad(FRICTION, k[d], sides[d], FORCE)
        assert np.max(np.abs(batch[d] - alone)) <= 1e-13  # more Newton steps in a batch: round-off


def test_shapes_must_fit_the_chain():
    with pytest.raises(SolveError, match="for a chain of 7 joints"):
        solve_joint_angles_rad(CHAIN, K[:3], SIDES[:3], FORCE)

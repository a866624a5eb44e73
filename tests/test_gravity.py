"""The finger's weight: V, Q = -dV/dq and its derivative against finite differences, a single joint in
closed form, gravity along the finger, the coupled statics and the sag out of the bending plane."""

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from fabgen.enums import Branch
from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.gravity import (FingerMasses, Gravity, _series_pair, generalised_force,
                                      out_of_plane, potential_nmm)
from fabgen.mechanics.statics import (NOT_CONVERGED, OK, PAST_CONTACT, UNSTABLE, equilibrium,
                                     solve_joint_angles_rad)
from fabgen.mechanics.tendon import jacobian_mm, routed_jacobian_mm
from fabgen.mechanics.weighted import energy_nmm

RNG = np.random.default_rng(7)
N = 5
CHAIN = Chain.of(RNG.uniform(8, 15, N), 6.0, RNG.uniform(10, 16, N))
MASSES = FingerMasses(RNG.uniform(1, 4, N + 1), RNG.normal(0, 3, (N + 1, 3)) + [7, 0, 0],
                      RNG.uniform(0.3, 1, N))
#: the template's: 8 links of 3.3 g (tabs included) at their middles, 0.6 g arcs
TEMPLATE = Chain.of(13.0, 6.0, 14.0, n_joints=7, touch_angle_rad=1.625)
TEMPLATE_MASSES = FingerMasses(np.full(8, 3.3), np.tile([7.0, 0.0, 0.0], (8, 1)), np.full(7, 0.6))
K = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])


def _poses():
    return [RNG.uniform(-1, 1, N), np.zeros(N), RNG.uniform(-3, 3, N),
            np.array([1e-9, 0.49999, 0.50001, -2.5, 3.0])]


def test_series_and_closed_forms_agree_with_a_long_series():
    q = np.array([0.0, 1e-8, 0.3, 0.4999999, 0.5000001, 1.0, 3.0, -0.2, -2.0])
    got = np.array(_series_pair(q))
    x = 1j * q
    import math
    want = []
    for m in (1, 2):
        for d in range(3):
            total = sum(math.factorial(k) / math.factorial(k - d) / math.factorial(k + m) * x ** (k - d)
                        for k in range(d, 90))
            want.append(total * 1j**d)
    assert np.max(np.abs(got - np.array(want))) < 1e-14


@pytest.mark.parametrize("g", [(3.0, -9.0, 1.0), (0.0, 9.81, 0.0), (-9.81, 0.0, 0.0)])
def test_q_is_minus_dv_dq_and_h_is_dq_dq(g):
    gravity = Gravity(g, MASSES)
    eps = 1e-6
    for q in _poses():
        force, hessian = generalised_force(CHAIN, gravity, q)
        fd = np.array([-(potential_nmm(CHAIN, gravity, q + eps * e)
                         - potential_nmm(CHAIN, gravity, q - eps * e)) / (2 * eps) for e in np.eye(N)])
        fd_h = np.array([(generalised_force(CHAIN, gravity, q + eps * e)[0]
                          - generalised_force(CHAIN, gravity, q - eps * e)[0]) / (2 * eps)
                         for e in np.eye(N)]).T
        scale = max(1.0, np.max(np.abs(force)))
        assert np.max(np.abs(force - fd)) < 1e-8 * scale
        assert np.max(np.abs(hessian - fd_h)) < 1e-8 * scale
        assert np.array_equal(hessian, np.swapaxes(hessian, -1, -2))


def test_potential_is_the_weight_times_the_height_of_every_body():
    """V = -sum m g . p: bodies placed by the chain's own poses (links) and a fine polyline (arcs)."""
    gravity = Gravity((2.0, -9.0, 0.0), MASSES)
    q = RNG.uniform(-1.2, 1.2, N)
    points, heading = CHAIN.poses_mm(q[None])
    total = MASSES.link_mass_g[0] * MASSES.link_com_mm[0, :2]
    for j in range(N):
        start, turn = points[0, 2 * j], heading[0, 2 * j]
        r = MASSES.link_com_mm[j + 1, :2]
        c, s = np.cos(heading[0, 2 * j + 1]), np.sin(heading[0, 2 * j + 1])
        total = total + MASSES.link_mass_g[j + 1] * (points[0, 2 * j + 1] + [c * r[0] - s * r[1],
                                                                             s * r[0] + c * r[1]])
        t = (np.arange(4000) + 0.5) / 4000  # the arc, sampled by its length
        angle = turn + q[j] * t
        step = CHAIN.flexure_length_mm[j] / 4000
        arc = start + np.cumsum(np.stack([np.cos(angle), np.sin(angle)], axis=1) * step, axis=0) \
            - 0.5 * step * np.stack([np.cos(angle), np.sin(angle)], axis=1)
        total = total + MASSES.arc_mass_g[j] * arc.mean(axis=0)
    want = -1e-3 * (2.0 * total[0] - 9.0 * total[1])
    assert potential_nmm(CHAIN, gravity, q) == pytest.approx(want, rel=1e-6)


def test_gravity_along_the_straight_finger_gives_no_joint_torque_at_rest():
    for g in ((9.81, 0.0, 0.0), (-9.81, 0.0, 0.0)):
        masses = FingerMasses(MASSES.link_mass_g, MASSES.link_com_mm * [1, 0, 1], MASSES.arc_mass_g)
        force, _ = generalised_force(CHAIN, Gravity(g, masses), np.zeros(N))
        assert np.max(np.abs(force)) < 1e-15
    force, _ = generalised_force(CHAIN, Gravity((0.0, -9.81, 0.0), MASSES), np.zeros(N))
    assert np.all(np.abs(force) > 1e-3)  # across it: every joint carries what is distal of it


@pytest.mark.parametrize("gy", [-9.81, 9.81])
@pytest.mark.parametrize("force", [0.0, 0.5, 1.0, 2.0])
def test_a_single_joint_in_closed_form(gy, force):
    """k q = f T(q) + Q(q), Q = -m g dy/dq with y = l (1 - cos q)/q + r_x sin q + r_y cos q."""
    l, h, a, m, rx, ry, k = 13.0, 6.0, 14.0, 30.0, 40.0, 1.5, 20.0
    chain = Chain.of([l], [h], [a]).replaced(
        gravity=Gravity((0.0, gy, 0.0), FingerMasses([0.0, m], [[0, 0, 0], [rx, ry, 0]], [0.0])))

    def balance(q):
        dy = l * (q * np.sin(q) - 1 + np.cos(q)) / q**2 + rx * np.cos(q) - ry * np.sin(q)
        return k * q - force * jacobian_mm(q, l, h) - m * gy * 1e-3 * dy

    grid = np.linspace(-2.0, 2.0, 4001)[np.abs(np.linspace(-2.0, 2.0, 4001)) > 1e-6]
    values = [balance(x) for x in grid]
    roots = [brentq(balance, grid[i], grid[i + 1], xtol=1e-15)
             for i in range(len(grid) - 1) if np.sign(values[i]) != np.sign(values[i + 1])]
    assert len(roots) == 1
    q = solve_joint_angles_rad(chain, [k], [1.0], [force])
    assert q[0, 0] == pytest.approx(roots[0], abs=1e-11)


def _held(g, masses=TEMPLATE_MASSES, chain=TEMPLATE):
    return chain.replaced(gravity=Gravity(g, masses))


def test_the_coupled_statics_balance_every_joint_and_minimise_the_energy():
    chain = _held((0.0, -4.0, 0.0))
    sides = np.array([1, 1, -1, 1, 1, 1, 1.0])
    force = np.linspace(0.0, 1.5, 7)
    eq = equilibrium(chain, K, sides, force)
    assert np.all(eq.ok)
    q = eq.angle_rad
    weight, _ = generalised_force(chain, chain.gravity, q)
    residual = K * q - force[:, None] * routed_jacobian_mm(q, sides, 13.0, 6.0) - weight
    assert np.max(np.abs(residual)) < 1e-9
    # an independent minimiser of the total energy from the straight finger finds the same pose
    from fabgen.mechanics.weighted import _Rows
    for s in (2, 6):
        rows = _Rows(K[None], sides[None], np.zeros((1, 7)), force[s:s + 1], np.zeros(1))
        best = minimize(lambda u: energy_nmm(chain, chain.gravity, rows, u[None])[0], np.zeros(7),
                        method="BFGS", options={"gtol": 1e-10})
        assert np.max(np.abs(best.x * sides - q[s])) < 1e-5


def test_without_weight_and_with_weight_across_the_plane_the_statics_are_unchanged():
    sides = np.ones(7)
    force = np.linspace(0.0, 1.2, 5)
    plain = equilibrium(TEMPLATE, K, sides, force)
    across = equilibrium(_held((0.0, 0.0, 9.81)), K, sides, force)
    assert np.array_equal(plain.angle_rad, across.angle_rad) and across.coupling is None


def test_the_coupled_derivative_is_the_residuals_jacobian():
    chain = _held((2.0, 6.0, 0.0)).replaced(friction_mu=0.12, crossing_turn_rad=np.full(7, 0.8))
    from fabgen.mechanics.weighted import _Rows, residual
    sides = np.array([1, -1, 1, 1, -1, 1, 1.0])
    rows = _Rows(K[None], sides[None], chain.turning_before_rad(sides)[None], np.array([0.9]),
                 np.array([-0.12]))
    u = RNG.uniform(0.05, 0.6, (1, 7))
    _, matrix, _ = residual(chain, chain.gravity, rows, u)
    eps = 1e-7
    fd = np.stack([(residual(chain, chain.gravity, rows, u + eps * e, False)[0]
                    - residual(chain, chain.gravity, rows, u - eps * e, False)[0])[0] / (2 * eps)
                   for e in np.eye(7)], axis=1)
    assert np.max(np.abs(matrix[0] - fd)) < 1e-7


def test_a_finger_standing_up_buckles_and_says_so():
    """Gravity along -x (the finger points up): straight is an equilibrium, but too soft to stand."""
    chain = _held((-9.81, 0.0, 0.0))
    eq = equilibrium(chain, K, np.ones(7), [0.0])
    assert not np.all(eq.ok)
    assert set(np.unique(eq.status)) <= {OK, PAST_CONTACT, UNSTABLE}
    with pytest.raises(SolveError, match="joint"):
        solve_joint_angles_rad(chain, K, np.ones(7), [0.0])
    stiff = equilibrium(chain, K * 100, np.ones(7), [0.0])  # stiff enough: it stands, straight
    assert np.all(stiff.ok) and np.max(np.abs(stiff.angle_rad)) < 1e-12


def test_a_heavy_finger_is_reported_past_its_range_not_returned():
    """Links that touch at 0.8 rad cannot let a heavy finger hang down (it would at 1.52 rad)."""
    chain = _held((0.0, -9.81, 0.0), FingerMasses(np.full(8, 30.0), np.tile([7.0, 0, 0], (8, 1)),
                                                   np.full(7, 5.0)),
                  TEMPLATE.replaced(touch_angle_rad=np.full(7, 0.8)))
    eq = equilibrium(chain, K, np.ones(7), [0.0, 1.0], Branch.FLEXING)
    assert np.all(np.isnan(eq.angle_rad[np.any(eq.status != OK, axis=1)]))
    assert np.any(eq.status == PAST_CONTACT)
    assert not np.any(eq.status == NOT_CONVERGED)  # the others balance: the limit is the reason
    with pytest.raises(SolveError, match="where its links touch"):
        solve_joint_angles_rad(chain, K, np.ones(7), [0.0, 1.0])


def test_the_sag_across_the_plane_of_a_straight_finger_is_cantilever_bending():
    """Straight, the weight's moment at joint i is g m d (its distal bodies' lever arms) about the
    in-plane normal: lateral bending only, no torsion; the tip sags by sum_i theta_i (x_tip - x_i)."""  # noqa: D
    chain = TEMPLATE
    masses = TEMPLATE_MASSES
    gravity = Gravity((0.0, 0.0, -9.81), masses)
    lateral, torsion = np.full(7, 500.0), np.full(7, 40.0)
    sag = out_of_plane(chain, gravity, np.zeros((1, 7)), lateral, torsion)
    assert np.max(np.abs(sag.torsion_rad)) < 1e-15
    x_link = np.cumsum(np.full(7, 27.0)) - 14.0  # each link's proximal face
    mid = x_link - 6.5  # each flexure's middle
    want_tip = 0.0
    for i in range(7):
        lever = sum(3.3 * (x_link[j] + 7.0 - mid[i]) for j in range(i, 7))
        lever += 0.3 * 13.0 / 4 + sum(0.6 * (mid[j] - mid[i]) for j in range(i + 1, 7))
        theta = 9.81e-3 * lever / 500.0  # about +y: the tip goes down, along gravity
        assert sag.lateral_rad[0, i] == pytest.approx(theta, rel=1e-12)
        want_tip -= theta * (x_link[-1] + 14.0 - mid[i])
    assert sag.tip_sag_mm[0] == pytest.approx(want_tip, rel=1e-12) and want_tip < 0


def test_eq9_with_the_weights_share_recovers_the_stiffness_of_a_finger_that_made_the_motion():
    """Round trip: forward statics under the weight give a joint trajectory; eq. (9)'s consistent
    form plus the weight's share dQ/dq (per sample, both differences along it) is each joint's k."""
    from fabgen.mechanics.stiffness import design_stiffness

    chain = _held((1.0, -3.0, 0.0))
    force = np.linspace(0.0, 1.4, 8)
    eq = equilibrium(chain, K, np.ones(7), force)
    assert np.all(eq.ok)
    design = design_stiffness(chain, eq.angle_rad, force, ["straight"] * 7)
    total = design.per_sample_nmm_per_rad + design.per_sample_offset()
    assert np.allclose(total, K, rtol=1e-8)
    assert np.allclose(design.stiffness_nmm_per_rad + design.offset(), K, rtol=1e-8)
    plain = design_stiffness(TEMPLATE, eq.angle_rad, force, ["straight"] * 7)  # ignoring the weight
    assert np.max(np.abs(plain.stiffness_nmm_per_rad / K - 1)) > 0.05

"""The planar chain: poses against closed forms, the fingertip Jacobian against finite differences."""

import numpy as np
import pytest

from fabgen.enums import TendonModel
from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain, arc_chord_mm, arc_chord_slope_mm
from fabgen.mechanics.tendon import routed_delta_length_mm, routed_jacobian_mm, routed_jacobian_slope_mm
from fabgen.units import TOLERANCES

L_MM, H_MM, LINK_MM, N = 13.0, 6.0, 14.0, 7
CHAIN = Chain.of(L_MM, H_MM, LINK_MM, n_joints=N)
UNEVEN = Chain.of([13.0, 12.0, 14.0, 11.0, 15.0, 13.0, 10.0], H_MM, [14, 9, 20, 14, 5, 14, 30.0])


def uniform_bend_closed_form(n: int, l: float, a: float, q: float) -> np.ndarray:
    """Points of a chain whose every joint turns by q, as complex numbers: module j starts at
    heading j q, so the end of module i is the geometric series sum_j e^(i j q) (c + a e^(i q))
    and the end of its flexure is that minus the last link."""
    chord = l * (np.sin(q) + 1j * (1 - np.cos(q))) / q
    turn = np.exp(1j * q)
    module = chord + a * turn
    ends = np.array([module * (1 - turn**i) / (1 - turn) for i in range(1, n + 1)])
    arcs = ends - a * turn ** np.arange(1, n + 1)
    points = np.zeros(2 * n + 1, dtype=complex)
    points[1::2], points[2::2] = arcs, ends
    return np.stack([points.real, points.imag], axis=1)


@pytest.mark.parametrize("q", [0.3, -0.45, 1.1])
@pytest.mark.parametrize("link", [0.0, LINK_MM])
def test_uniform_bend_has_the_closed_form(q, link):
    chain = Chain.of(L_MM, H_MM, link, n_joints=5)
    points, heading = chain.poses_mm(np.full(5, q))
    assert np.allclose(points[0], uniform_bend_closed_form(5, L_MM, link, q), atol=1e-12)
    assert np.allclose(heading[0], np.repeat(np.arange(6) * q, 2)[1:], atol=1e-14)


def test_arcs_without_links_form_one_circle():
    n, l, q = 5, 13.0, 0.3
    tip, heading = Chain.of(l, H_MM, 0.0, n_joints=n).tip_pose_mm(np.full(n, q))
    theta, radius = n * q, n * l / (n * q)
    assert np.allclose(tip[0], [radius * np.sin(theta), radius * (1 - np.cos(theta))], atol=1e-12)
    assert heading[0] == pytest.approx(theta)


def test_one_module_by_hand():
    q, l, link = 0.7, 13.0, 14.0
    points, heading = Chain.of(l, H_MM, link, n_joints=1).poses_mm([q])
    r = l / q
    arc_end = np.array([r * np.sin(q), r * (1 - np.cos(q))])
    assert np.allclose(points[0, 1], arc_end)
    assert np.allclose(points[0, 2], arc_end + link * np.array([np.cos(q), np.sin(q)]))
    assert np.allclose(heading[0], [0.0, q, q])


def test_straight_finger_and_the_mirror_image():
    tip, heading = CHAIN.tip_pose_mm(np.zeros(N))
    assert np.allclose(tip, [[CHAIN.length_mm, 0.0]], atol=1e-12) and CHAIN.length_mm == 189.0
    q = np.random.default_rng(3).uniform(-1.2, 1.2, (4, N))
    up, up_heading = UNEVEN.poses_mm(q)
    down, down_heading = UNEVEN.poses_mm(-q)  # negative angles curl toward -y: the mirror in x
    assert np.allclose(down, up * [1.0, -1.0], atol=1e-12)
    assert np.allclose(down_heading, -up_heading, atol=1e-14)
    assert np.allclose(up_heading[:, -1], q.sum(axis=1))


def test_chord_is_exact_through_zero_and_its_slope_is_its_derivative():
    q = np.concatenate([np.linspace(-2.0, 2.0, 401), [0.0, 1e-9, -1e-7]])
    x, y = arc_chord_mm(q, L_MM)
    away = np.abs(q) > 1e-3
    assert np.allclose(x[away], L_MM * np.sin(q[away]) / q[away], rtol=1e-13)
    assert np.allclose(y[away], L_MM * (1 - np.cos(q[away])) / q[away], rtol=1e-12)
    assert arc_chord_mm(0.0, L_MM)[0] == L_MM and arc_chord_mm(0.0, L_MM)[1] == 0.0
    step = 1e-6
    series = TOLERANCES.series_rad
    q = np.concatenate([q, [series * (1 - 1e-9), series * (1 + 1e-9), -series]])
    fd = [(a - b) / (2 * step) for a, b in zip(arc_chord_mm(q + step, L_MM), arc_chord_mm(q - step, L_MM))]
    dx, dy = arc_chord_slope_mm(q, L_MM)
    assert np.allclose(dx, fd[0], atol=1e-8) and np.allclose(dy, fd[1], atol=1e-8)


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


@pytest.mark.parametrize("chain", [CHAIN, UNEVEN, Chain.of(L_MM, H_MM, 0.0, n_joints=N)],
                         ids=["reference", "uneven", "no-links"])
def test_jacobian_matches_finite_differences(chain):
    q, eps = angle_sets(), 1e-6
    tip, analytic, heading = chain.tip_jacobian_mm(q)
    numeric = np.zeros_like(analytic)
    for j in range(N):
        step = np.zeros(N)
        step[j] = eps
        numeric[:, :, j] = (chain.tip_pose_mm(q + step)[0] - chain.tip_pose_mm(q - step)[0]) / (2 * eps)
    error = np.max(np.abs(analytic - numeric))
    print(f"max |analytic - numeric| = {error:.2e} mm/rad")
    assert analytic.shape == (q.shape[0], 2, N)
    assert error < 1e-6
    assert np.array_equal(tip, chain.tip_pose_mm(q)[0]) and np.array_equal(heading, q.sum(axis=1))


def test_jacobian_at_rest_is_perpendicular_with_the_lever_arms():
    # at rest joint j's motion is +y, lever = half its flexure (the chord's slope is l/2) plus
    # everything distal of it
    jac = CHAIN.tip_jacobian_mm(np.zeros(N))[1][0]
    lever = np.array([L_MM / 2 + LINK_MM + (N - 1 - j) * (L_MM + LINK_MM) for j in range(N)])
    assert np.allclose(jac[0], 0.0, atol=1e-12)
    assert np.allclose(jac[1], lever, rtol=1e-12)


def test_tendon_along_the_chain_is_eqs_10_and_11_per_joint():
    q = angle_sets()
    sides = np.array([1, -1, 1, 1, -1, 1, 1])
    l, h = UNEVEN.flexure_length_mm, UNEVEN.offset_mm
    for i in range(N):
        assert np.array_equal(UNEVEN.tendon_jacobian_mm(q, sides)[:, i],
                              routed_jacobian_mm(q[:, i], sides[i], l[i], h[i]))
        assert np.array_equal(UNEVEN.tendon_slope_mm(q, sides)[:, i],
                              routed_jacobian_slope_mm(q[:, i], sides[i], l[i], h[i]))
        assert np.array_equal(UNEVEN.tendon_shortening_mm(q, sides)[:, i],
                              routed_delta_length_mm(q[:, i], sides[i], l[i], h[i]))
    linear = Chain.of(L_MM, H_MM, LINK_MM, "linear", n_joints=N)
    assert linear.model is TendonModel.LINEAR
    assert np.all(linear.tendon_jacobian_mm(q, sides) == H_MM * sides)


def test_chain_is_a_frozen_checked_record():
    assert CHAIN.n_joints == N and CHAIN.flexure_length_mm.shape == (N,)
    with pytest.raises(ValueError):
        CHAIN.flexure_length_mm[0] = 1.0  # read-only
    source = np.full(N, L_MM)
    chain = Chain.of(source, H_MM, LINK_MM)
    source[0] = 99.0
    assert chain.flexure_length_mm[0] == L_MM  # a copy, not the caller's array
    with pytest.raises(SolveError, match="ambiguous"):
        Chain.of(L_MM, H_MM, LINK_MM)
    flexures = np.full(N, L_MM)
    with pytest.raises(SolveError, match=r"ambiguous.*lengths \[3, 7\]"):
        Chain.of(flexures, [6.0, 6.0, 6.0], LINK_MM)
    with pytest.raises(SolveError, match="offset_mm has 3 values for 7 joints"):
        Chain(flexures, np.full(3, H_MM), np.full(N, LINK_MM))
    with pytest.raises(SolveError, match="link_length_mm has non-finite"):
        Chain.of(flexures, H_MM, np.full(N, np.nan))
    with pytest.raises(SolveError, match="joint 2: flexure_length_mm must be > 0") as info:
        Chain.of([13.0, 0.0], H_MM, LINK_MM)
    assert info.value.joint == 2
    with pytest.raises(SolveError, match="tendon model must be one of exact, linear"):
        Chain.of(flexures, H_MM, LINK_MM, "cubic")
    with pytest.raises(SolveError, match="for a chain of 7 joints"):
        CHAIN.poses_mm(np.zeros(3))

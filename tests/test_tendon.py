"""Eqs. (10)-(12): tendon length change and Jacobian of one joint."""

import numpy as np
import pytest

from fabgen.enums import TendonModel
from fabgen.mechanics.tendon import (delta_length_mm, jacobian_mm, jacobian_slope_mm,
                                     routed_delta_length_mm, routed_jacobian_mm)

L_MM, H_MM = 13.0, 6.0
Q = np.concatenate([np.linspace(-2.0, 2.0, 2001), [0.0, 1e-9, -1e-9, 0.0999999, 0.1000001]])


def geometric_delta_length(q, l, h):
    """Tendon shortening from coordinates: the chord between the attachment points.

    The flexure's mid-line is an arc of length l turning by q; each link face is
    normal to the arc at its end; the tendon leaves each face at distance h on
    the +y side and runs straight between them.
    """
    out = []
    for angle in np.atleast_1d(q):
        if angle == 0:
            end = np.array([l, 0.0])
        else:
            r = l / angle
            end = np.array([r * np.sin(angle), r * (1 - np.cos(angle))])
        normal = np.array([-np.sin(angle), np.cos(angle)])
        start_point = np.array([0.0, h])
        end_point = end + h * normal
        out.append(l - np.linalg.norm(end_point - start_point))
    return np.array(out)


def test_eq10_matches_the_chord_between_the_tendon_attachment_points():
    assert np.allclose(delta_length_mm(Q, L_MM, H_MM), geometric_delta_length(Q, L_MM, H_MM),
                       rtol=0, atol=1e-12)


def test_eq11_equals_a_finite_difference_of_eq10():
    step = 1e-5
    fd = (delta_length_mm(Q + step, L_MM, H_MM) - delta_length_mm(Q - step, L_MM, H_MM)) / (2 * step)
    rel = np.abs(jacobian_mm(Q, L_MM, H_MM) - fd) / np.abs(fd)
    assert rel.max() < 1e-6, rel.max()


def test_slope_of_eq11_equals_its_finite_difference():
    step = 1e-5
    fd = (jacobian_mm(Q + step, L_MM, H_MM) - jacobian_mm(Q - step, L_MM, H_MM)) / (2 * step)
    assert np.allclose(jacobian_slope_mm(Q, L_MM, H_MM), fd, rtol=1e-6, atol=1e-8)


def test_eq11_at_zero_is_h_and_smooth_through_the_series_switch():
    assert jacobian_mm(0.0, L_MM, H_MM) == pytest.approx(H_MM, rel=1e-15)
    assert jacobian_mm(1e-8, L_MM, H_MM) == pytest.approx(H_MM, rel=1e-7)
    assert delta_length_mm(0.0, L_MM, H_MM) == 0.0
    # the closed form and the series agree where they meet
    for q in (0.1 - 1e-12, 0.1 + 1e-12, -0.1 - 1e-12, -0.1 + 1e-12):
        assert jacobian_mm(q, L_MM, H_MM) == pytest.approx(
            jacobian_mm(np.sign(q) * 0.1, L_MM, H_MM), abs=1e-10)


def test_linear_model_eq12():
    assert np.array_equal(delta_length_mm(Q, L_MM, H_MM, "linear"), H_MM * Q)
    assert np.all(jacobian_mm(Q, L_MM, H_MM, "linear") == H_MM)
    assert np.array_equal(jacobian_mm(Q, L_MM, H_MM, TendonModel.LINEAR),
                          jacobian_mm(Q, L_MM, H_MM, "linear"))
    assert np.array_equal(jacobian_mm(Q, L_MM, H_MM, TendonModel.EXACT), jacobian_mm(Q, L_MM, H_MM))


def test_paper_claim_T_close_to_h_within_9_percent_for_positive_q():
    q = np.linspace(0.0, 0.8, 8001)[:-1]
    t = jacobian_mm(q, 15.0, 6.0)
    worst_vs_t = np.max(np.abs(t - 6.0) / t)
    worst_vs_h = np.max(np.abs(t - 6.0) / 6.0)
    print(f"T ~ h for 0 <= q < 0.8 (h=6, l=15): worst error {100 * worst_vs_t:.2f} % of T, "
          f"{100 * worst_vs_h:.2f} % of h")
    assert worst_vs_t < 0.09 and worst_vs_h < 0.09
    # for negative q it does not hold (documented in fabgen.mechanics.tendon)
    negative = jacobian_mm(-q, 15.0, 6.0)
    worst_negative = np.max(np.abs(negative - 6.0) / 6.0)
    print(f"for -0.8 < q <= 0 the error reaches {100 * worst_negative:.1f} % of h")
    assert worst_negative > 0.2


def test_switched_joint_is_the_mirror_image():
    q = np.linspace(-1.5, 1.5, 301)
    assert np.allclose(routed_jacobian_mm(-q, -1, L_MM, H_MM), -jacobian_mm(q, L_MM, H_MM))
    assert np.allclose(routed_delta_length_mm(-q, -1, L_MM, H_MM), delta_length_mm(q, L_MM, H_MM))
    # J is the derivative of the routed length change
    step = 1e-6
    fd = (routed_delta_length_mm(q + step, -1, L_MM, H_MM)
          - routed_delta_length_mm(q - step, -1, L_MM, H_MM)) / (2 * step)
    assert np.allclose(routed_jacobian_mm(q, -1, L_MM, H_MM), fd, rtol=1e-7)


def test_jacobian_and_slope_together_are_each_alone():
    from fabgen.mechanics.tendon import jacobian_and_slope_mm

    q = np.concatenate([np.linspace(-2.0, 2.0, 401), [0.0, 1e-12, -0.05, 0.0999, 0.1, 0.1001]])
    for l, h in ((13.0, 6.0), (5.0, 0.0), (30.0, 2.0)):
        t, dt = jacobian_and_slope_mm(q, l, h)
        assert np.allclose(t, jacobian_mm(q, l, h), rtol=1e-13, atol=1e-12)
        assert np.allclose(dt, jacobian_slope_mm(q, l, h), rtol=1e-10, atol=1e-12)  # cancellation near 0.1
        one, slope = jacobian_and_slope_mm(np.float64(0.01), l, h)
        assert one == pytest.approx(float(jacobian_mm(0.01, l, h)), rel=1e-14)
        assert slope == pytest.approx(float(jacobian_slope_mm(0.01, l, h)), rel=1e-12)

"""Fingertip targets: the path refinement, distances to it, and the residuals of both match modes."""

import numpy as np
import pytest

from fabgen.enums import Match
from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.path import FingertipTarget, densify, signed_distance_mm, tracking_error
from fabgen.mechanics.statics import solve_joint_angles_rad

RADIUS = 50.0
ARC = RADIUS * np.stack([np.cos(np.linspace(0, 2.0, 9)), np.sin(np.linspace(0, 2.0, 9))], axis=1)


def brute_distance(points, poly, per_segment=4000):
    t = np.linspace(0.0, 1.0, per_segment)[None, :, None]
    dense = (poly[:-1, None, :] + t * (poly[1:] - poly[:-1])[:, None, :]).reshape(-1, 2)
    return np.min(np.linalg.norm(points[:, None, :] - dense[None], axis=2), axis=1)


def test_densify_passes_through_every_point_and_removes_most_of_the_sagitta():
    curve = densify(ARC, 8)
    assert curve.shape == (8 * (len(ARC) - 1) + 1, 2)
    assert np.allclose(curve[::8], ARC, atol=1e-12)
    chord_error = RADIUS - np.linalg.norm(0.5 * (ARC[1:] + ARC[:-1]), axis=1)  # the sagitta
    spline_error = np.abs(RADIUS - np.linalg.norm(curve, axis=1))
    inner = spline_error[8:-8]  # the end segments lean on extrapolated neighbours
    print(f"sagitta {chord_error.max():.3g} mm, spline {inner.max():.3g} mm inside, "
          f"{spline_error.max():.3g} mm in the end segments")
    assert inner.max() < 0.02 * chord_error.max()
    assert spline_error.max() < chord_error.max()


def test_signed_distance_matches_brute_force_and_its_gradient_is_its_derivative():
    rng = np.random.default_rng(1)
    poly = densify(ARC)
    angles = rng.uniform(0.2, 1.8, 30)
    radii = RADIUS + rng.uniform(-3.0, 3.0, 30)
    points = radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    dist, grad = signed_distance_mm(points, poly)
    assert np.allclose(np.abs(dist), brute_distance(points, poly), atol=1e-6)
    # the path turns left (counter-clockwise): inside the circle is on its left, +
    inside = radii < RADIUS - 0.01
    assert np.all(dist[inside] > 0) and np.all(dist[radii > RADIUS + 0.01] < 0)
    step = 1e-6
    for axis in range(2):
        offset = np.zeros(2)
        offset[axis] = step
        fd = (signed_distance_mm(points + offset, poly)[0]
              - signed_distance_mm(points - offset, poly)[0]) / (2 * step)
        assert np.allclose(grad[:, axis], fd, atol=1e-6)


@pytest.mark.parametrize("match, phi", [("points", False), ("points", True), ("path", False)])
def test_residual_jacobian_is_the_derivative_of_the_residual(match, phi):
    rng = np.random.default_rng(2)
    samples, m = ARC.shape[0], 3
    xy = ARC + rng.normal(scale=0.5, size=ARC.shape)
    target = FingertipTarget.of(xy, np.linspace(0, 1, samples), match,
                                rng.normal(size=samples) if phi else None, heading_weight_mm=7.0)
    base, dtip = ARC + 0.1, rng.normal(size=(samples, 2, m))
    h0, dphi = rng.normal(size=samples), rng.normal(size=(samples, m))

    def residual(p):
        return target.residual(base + dtip @ p, h0 + dphi @ p)[0]

    p0 = rng.normal(scale=0.1, size=m)
    r, jac = target.residual(base + dtip @ p0, h0 + dphi @ p0, dtip, dphi)
    assert np.array_equal(r, residual(p0))
    expected_rows = samples + 2 if match == "path" else 2 * samples + (samples if phi else 0)
    assert jac.shape == (expected_rows, m)
    step = 1e-6
    fd = np.stack([(residual(p0 + step * e) - residual(p0 - step * e)) / (2 * step)
                   for e in np.eye(m)], axis=1)
    assert np.allclose(jac, fd, atol=1e-6)


def test_tracking_error_of_a_design_against_its_own_path_is_zero():
    chain = Chain.of(13.0, 6.0, 14.0, n_joints=4)
    k, sides, force = np.array([8.0, 10.0, 14.0, 30.0]), np.array([1, -1, 1, 1]), np.linspace(0, 1, 12)
    tip = chain.tip_pose_mm(solve_joint_angles_rad(chain, k, sides, force))[0]
    for match in Match:
        own = tracking_error(chain, k, sides, FingertipTarget.of(tip, force, match))
        assert own.rms_error_mm < 1e-9 and own.end_error_mm < 1e-12
    other = tracking_error(chain, 1.1 * k, sides, FingertipTarget.of(tip, force))
    assert np.allclose(other.error_mm, np.linalg.norm(other.predicted_xy_mm - tip, axis=1))
    assert other.rms_error_mm > 0.1
    # the same target at other forces: a design scaled with them (Remark 1) tracks the same
    scaled = tracking_error(chain, 2 * k, sides, FingertipTarget.of(tip, force).with_force(2 * force))
    assert scaled.rms_error_mm < 1e-9


def test_bad_targets_are_refused():
    force = np.linspace(0, 1, ARC.shape[0])
    with pytest.raises(SolveError, match="samples × 2"):
        FingertipTarget.of(ARC[:, :1], force)
    with pytest.raises(SolveError, match="8 forces for 9 fingertip samples"):
        FingertipTarget.of(ARC, force[:-1])
    with pytest.raises(SolveError, match="at least 2 samples"):
        FingertipTarget.of(ARC[:1], force[:1], "path")
    with pytest.raises(SolveError, match="non-finite"):
        FingertipTarget.of(ARC * np.nan, force)
    with pytest.raises(SolveError, match=">= 0 and not all zero"):
        FingertipTarget.of(ARC, 0 * force)
    with pytest.raises(SolveError, match="phi_rad must be 9 finite values"):
        FingertipTarget.of(ARC, force, phi_rad=np.zeros(3))
    with pytest.raises(SolveError, match="match must be points or path, got 'shape'"):
        FingertipTarget.of(ARC, force, "shape")

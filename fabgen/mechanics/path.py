"""Fingertip targets: resampling, the residuals a fit minimises, and a design's tracking error.

A target is fingertip samples at tendon forces, compared in one of two ways
(:class:`~fabgen.enums.Match`):

- ``points``: the fingertip error at the target's forces, plus the heading
  error times a length when ``phi_rad`` is given;
- ``path``: the shape only: the signed distance from each predicted point to the
  target path (the target polyline refined by a Catmull-Rom spline,
  :func:`densify`, so that a point between two samples does not pay the chord's
  sagitta), plus the end point at the largest force (without it a stiff finger
  that barely leaves the rest pose would lie on every path). The forces only
  order the samples.

Given the derivatives of the fingertip and heading with respect to some
parameters, :meth:`FingertipTarget.residual` also returns the residual's
Jacobian; the fit (:mod:`.fit`) supplies them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..enums import Match
from ..errors import SolveError
from .chain import Chain
from .statics import solve_joint_angles_rad

#: refinement of the target polyline for ``match: path`` (Catmull-Rom points per segment)
PATH_DENSIFY = 8


def densify(points: np.ndarray, factor: int = PATH_DENSIFY) -> np.ndarray:
    """The polyline ``points`` refined ``factor`` times by a uniform Catmull-Rom spline.

    Through every point; the chord error of the raw polyline (its sagitta,
    ~ segment**2 * curvature / 8) would otherwise count as tracking error for a
    predicted point that falls between two target samples.
    """
    ext = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
    p0, p1, p2, p3 = (ext[i:i + len(points) - 1][:, None, :] for i in range(4))
    u = (np.arange(factor) / factor)[None, :, None]
    curve = 0.5 * (2 * p1 + (p2 - p0) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u**2
                   + (3 * p1 - p0 - 3 * p2 + p3) * u**3)
    return np.vstack([curve.reshape(-1, 2), points[-1:]])


def signed_distance_mm(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance from each point to a (dense) polyline and d(distance)/d(point).

    The closest segment is searched next to the closest vertex (the polyline is
    dense, :func:`densify`). The sign is the side of that segment (left of its
    direction is +); the gradient is the unit vector from the closest point, or
    the segment's normal where the point lies on the path.
    """
    gap2 = (points[:, None, 0] - poly[None, :, 0]) ** 2 + (points[:, None, 1] - poly[None, :, 1]) ** 2
    vertex = np.argmin(gap2, axis=1)
    last = poly.shape[0] - 2
    seg = np.stack([np.clip(vertex - 1, 0, last), np.clip(vertex, 0, last)], axis=1)  # M × 2
    a, d = poly[seg], poly[seg + 1] - poly[seg]  # M × 2 × 2
    len2 = np.sum(d * d, axis=2)
    safe = np.where(len2 > 0, len2, 1.0)
    rel = points[:, None, :] - a
    t = np.clip(np.sum(rel * d, axis=2) / safe, 0.0, 1.0)
    gap = rel - t[..., None] * d
    dist2 = np.sum(gap * gap, axis=2)
    pick = np.argmin(dist2, axis=1)
    rows = np.arange(points.shape[0])
    gap, dist, d, safe = gap[rows, pick], np.sqrt(dist2[rows, pick]), d[rows, pick], safe[rows, pick]
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.sqrt(safe)[:, None]
    sign = np.where(np.sum(gap * normal, axis=1) < 0, -1.0, 1.0)
    on_path = dist <= 1e-12
    grad = np.where(on_path[:, None], normal,
                    sign[:, None] * gap / np.where(on_path, 1.0, dist)[:, None])
    return sign * dist, grad


@dataclass(frozen=True)
class TrackingError:
    """How far the forward model's fingertip is from the target, per sample and in summary.

    ``points``: ``error_mm[k] = |p_k - target_k|``. ``path``: ``error_mm[k]`` is the
    distance of predicted sample ``k`` to the target path (the spline through the
    target samples). ``rms_error_mm`` and ``max_error_mm`` summarise ``error_mm``;
    ``end_error_mm`` is the distance between the last predicted and target points
    in both modes (in ``path`` it is the fit's end-point term).
    """

    predicted_xy_mm: np.ndarray  # samples × 2
    angle_rad: np.ndarray  # samples × joints
    error_mm: np.ndarray  # samples
    rms_error_mm: float
    max_error_mm: float
    end_error_mm: float
    heading_error_rad: np.ndarray | None  # samples, points mode with phi only


@dataclass(frozen=True, eq=False)
class FingertipTarget:
    """Fingertip samples at tendon forces, and how a prediction is compared with them."""

    xy_mm: np.ndarray  # samples × 2
    force_n: np.ndarray  # samples
    match: Match
    phi_rad: np.ndarray | None  # samples; compared in points mode (path: it only guides starts)
    heading_weight_mm: float  # the heading residual's weight (points with phi)
    curve_mm: np.ndarray | None  # the densified target path (path mode)

    @classmethod
    def of(cls, xy_mm, force_n, match: Match | str = Match.POINTS, phi_rad=None,
           heading_weight_mm: float = 1.0, minimum_samples: int | None = None) -> "FingertipTarget":
        """A checked target; ``minimum_samples`` defaults to 2 for ``path``, 1 for ``points``."""
        try:
            match = Match(match)
        except ValueError:
            raise SolveError("", f"match must be {' or '.join(Match.values())}, got {match!r}") from None
        target = np.asarray(xy_mm, dtype=float)
        force = np.asarray(force_n, dtype=float).reshape(-1)
        minimum = minimum_samples or (2 if match is Match.PATH else 1)
        if target.ndim != 2 or target.shape[1] != 2:
            raise SolveError("", f"fingertip target must be samples × 2 (x, y), got shape {target.shape}")
        if force.shape != (target.shape[0],):
            raise SolveError("", f"{force.size} forces for {target.shape[0]} fingertip samples")
        if target.shape[0] < minimum:
            raise SolveError("", f"a fingertip trajectory needs at least {minimum} samples")
        if not (np.all(np.isfinite(target)) and np.all(np.isfinite(force))):
            raise SolveError("", "fingertip trajectory has non-finite values")
        if np.any(force < 0) or np.max(force) <= 0:
            raise SolveError("", "tendon forces must be >= 0 and not all zero")
        phi = None
        if phi_rad is not None:
            phi = np.asarray(phi_rad, dtype=float).reshape(-1)
            if phi.shape != force.shape or not np.all(np.isfinite(phi)):
                raise SolveError("", f"phi_rad must be {force.size} finite values")
        return cls(xy_mm=target, force_n=force, match=match, phi_rad=phi,
                   heading_weight_mm=float(heading_weight_mm),
                   curve_mm=densify(target) if match is Match.PATH else None)

    @property
    def samples(self) -> int:
        return int(self.force_n.size)

    @property
    def compared_phi_rad(self) -> np.ndarray | None:
        """The heading the residual compares: ``phi_rad`` in points mode, else None."""
        return self.phi_rad if self.match is Match.POINTS else None

    def with_force(self, force_n) -> "FingertipTarget":
        """The same target at other forces (a scaled design, Remark 1)."""
        return dataclasses.replace(self, force_n=np.asarray(force_n, dtype=float).reshape(-1))

    def residual(self, tip, heading, dtip=None, dphi=None):
        """Residual of ``tip`` (..., S, 2) and ``heading`` (..., S) and, given their derivatives
        ``dtip`` (..., S, 2, m) and ``dphi`` (..., S, m), its Jacobian (None otherwise).

        Leading dimensions are a batch of predictions, each compared with the target."""
        tip = np.asarray(tip, dtype=float)
        batch, samples = tip.shape[:-2], self.samples
        if self.match is Match.PATH:
            dist, grad = signed_distance_mm(tip.reshape(-1, 2), self.curve_mm)
            dist, grad = dist.reshape(batch + (samples,)), grad.reshape(batch + (samples, 2))
            r = np.concatenate([dist, tip[..., -1, :] - self.xy_mm[-1]], axis=-1)
            if dtip is None:
                return r, None
            return r, np.concatenate([np.einsum("...kc,...kcm->...km", grad, dtip),
                                      dtip[..., -1, :, :]], axis=-2)
        r = (tip - self.xy_mm).reshape(batch + (2 * samples,))
        jac = None if dtip is None else dtip.reshape(batch + (2 * samples, dtip.shape[-1]))
        phi = self.compared_phi_rad
        if phi is not None:
            r = np.concatenate([r, self.heading_weight_mm * (heading - phi)], axis=-1)
            jac = None if jac is None else np.concatenate([jac, self.heading_weight_mm * dphi], axis=-2)
        return r, jac

    def subsampled(self, count: int) -> "FingertipTarget":
        """The target at about ``count`` samples spread along it, always with its first and last
        (the fit's quick screen of routings, :mod:`.routing`)."""
        if self.samples <= count:
            return self
        keep = np.unique(np.round(np.linspace(0, self.samples - 1, count)).astype(int))
        return dataclasses.replace(  # the path (curve_mm) stays the whole target's
            self, xy_mm=self.xy_mm[keep], force_n=self.force_n[keep],
            phi_rad=None if self.phi_rad is None else self.phi_rad[keep])

    def errors(self, tip: np.ndarray, angle_rad: np.ndarray, heading: np.ndarray) -> TrackingError:
        """The tracking error of a prediction (``tip``, its joint angles and heading)."""
        phi = self.compared_phi_rad
        if self.match is Match.PATH:
            error = np.abs(signed_distance_mm(tip, self.curve_mm)[0])
        else:
            error = np.linalg.norm(tip - self.xy_mm, axis=1)
        return TrackingError(
            predicted_xy_mm=tip, angle_rad=angle_rad, error_mm=error,
            rms_error_mm=float(np.sqrt(np.mean(error**2))), max_error_mm=float(np.max(error)),
            end_error_mm=float(np.linalg.norm(tip[-1] - self.xy_mm[-1])),
            heading_error_rad=None if phi is None else heading - phi)


def tracking_error(chain: Chain, stiffness_nmm_per_rad, sides, target: FingertipTarget) -> TrackingError:
    """Forward statics of a design against a fingertip target (the check of every design).

    Raises :class:`SolveError` naming a joint that has no stable equilibrium at a target force.
    """
    k = np.asarray(stiffness_nmm_per_rad, dtype=float).reshape(-1)
    q = solve_joint_angles_rad(chain, k, np.asarray(sides, dtype=float).reshape(k.size),
                               target.force_n)
    tip, heading = chain.tip_pose_mm(q)
    return target.errors(tip, q, heading)

"""Inverse kinematics of the planar finger chain, the first step of Sec. II-A.

The paper samples the desired fingertip trajectory ``p_r(t_k)`` and solves the
inverse kinematics per sample for ``q_r(t_k)`` before applying eq. (9). The
chain is the one of :mod:`.statics`: flexure ``i`` is a circular arc of length
``l_i`` turning by ``q_i``, link ``i`` is rigid of length ``a_i``; the origin is
on the flexure mid-plane at the distal face of the base link, x along the
straight finger, y toward the side to which straight routing curls it. The
fingertip is the distal end of the tip link and its heading is
``phi = sum_i q_i``.

Fingertip Jacobian (derived here). Let ``theta_i = q_1 + ... + q_i`` and let
``E_j`` be the distal end of arc ``j``. The arc turning by ``q`` from heading
``theta_(j-1)`` has the chord ``R(theta_(j-1)) c(q)`` with::

    c(q)  = l (sin q / q, (1 - cos q) / q)
    c'(q) = l ((q cos q - sin q) / q**2, (q sin q - 1 + cos q) / q**2)

and everything distal of ``E_j`` is rigidly rotated by ``q_j``, so::

    d p / d q_j = R(theta_(j-1)) c'(q_j) + perp(p - E_j),   perp(x, y) = (-y, x)
    d phi / d q_j = 1

``c'`` is 0/0 at ``q = 0``; below ``|q| < TOLERANCES.series_rad`` it is
evaluated by its Taylor series.

The chain is redundant (``n`` joints, 2 or 3 task coordinates), so each sample
is solved by damped least squares (Levenberg-Marquardt damping adapted per
step) seeded from the previous sample's solution (the first sample from rest,
``q = 0``): the step ``dq = J^T (J J^T + lambda**2 I)^-1 e`` is the
smallest joint motion that reduces the error, which is the redundancy
resolution of this method. The damping changes the path of the iteration, not
its fixed point, so a reachable sample is solved to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SolveError
from ..units import TOLERANCES

# Taylor coefficients of c'(q) / l (odd powers for x, even powers for y).
_DX_COEFFS = (-1.0 / 3.0, 1.0 / 30.0, -1.0 / 840.0, 1.0 / 45360.0, -1.0 / 3991680.0)
_DY_COEFFS = (0.5, -1.0 / 8.0, 1.0 / 144.0, -1.0 / 5760.0, 1.0 / 403200.0)


@dataclass(frozen=True)
class IKResult:
    """Joint angles that put the fingertip on each target sample, and how well they do."""

    angle_rad: np.ndarray  # samples × joints
    residual_mm: np.ndarray  # samples: |tip(q) - target|
    heading_residual_rad: np.ndarray | None  # samples: |phi(q) - phi|, None without phi
    iterations: np.ndarray  # samples: damped least-squares steps taken

    @property
    def max_residual_mm(self) -> float:
        return float(np.max(self.residual_mm, initial=0.0))


def _per_joint(value, n: int, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise SolveError("", f"{name} has {array.size} values for {n} joints")
    return array


def joint_count(*per_joint, n_joints: int | None = None) -> int:
    """Number of joints given by ``n_joints`` or by the length of any per-joint array."""
    sizes = {np.asarray(v).size for v in per_joint if v is not None and np.ndim(v) > 0}
    if n_joints is not None:
        sizes.add(int(n_joints))
    if len(sizes) != 1:
        raise SolveError("", "the number of joints is ambiguous: give n_joints or per-joint "
                         f"arrays of one length (got lengths {sorted(sizes)})")
    n = sizes.pop()
    if n < 1:
        raise SolveError("", "a finger needs at least one joint")
    return n


def _chord_mm(q: np.ndarray, l: np.ndarray):
    """Local chord ``c(q)`` of each arc, (x, y)."""
    sinc_q = np.sinc(q / np.pi)
    half = np.sinc(q / (2.0 * np.pi))
    return l * sinc_q, l * 0.5 * q * half**2


def _chord_slope_mm(q: np.ndarray, l: np.ndarray):
    """``c'(q)`` of each arc, (x, y), with the Taylor series near ``q = 0``."""
    small = np.abs(q) < TOLERANCES.series_rad
    safe = np.where(small, 1.0, q)
    s, c = np.sin(safe), np.cos(safe)
    dx = (safe * c - s) / safe**2
    dy = (safe * s - 1.0 + c) / safe**2
    q2 = q * q
    series_x = np.zeros_like(q)
    series_y = np.zeros_like(q)
    for cx, cy in zip(reversed(_DX_COEFFS), reversed(_DY_COEFFS)):  # Horner in q**2
        series_x = series_x * q2 + cx
        series_y = series_y * q2 + cy
    series_x = series_x * q
    return l * np.where(small, series_x, dx), l * np.where(small, series_y, dy)


def _chain(q: np.ndarray, l: np.ndarray, link: np.ndarray):
    """Tip (S × 2), arc ends (S × n × 2), headings before/after each joint (S × n)."""
    theta = np.cumsum(q, axis=1)
    before = theta - q
    cx, cy = _chord_mm(q, l)
    cb, sb = np.cos(before), np.sin(before)
    ct, st = np.cos(theta), np.sin(theta)
    arc = np.stack([cb * cx - sb * cy, sb * cx + cb * cy], axis=-1)
    bar = link[None, :, None] * np.stack([ct, st], axis=-1)
    link_ends = np.cumsum(arc + bar, axis=1)
    arc_ends = link_ends - bar
    return link_ends[:, -1, :], arc_ends, before, theta


def fingertip_pose(angle_rad, flexure_length_mm, link_length_mm):
    """Fingertip position (samples × 2, mm) and heading ``phi = sum q`` (samples, rad).

    Same chain and frame as :func:`.statics.fingertip_mm`, vectorised over joints.
    """
    q = np.atleast_2d(np.asarray(angle_rad, dtype=float))
    n = q.shape[1]
    l = _per_joint(flexure_length_mm, n, "flexure_length_mm")
    link = _per_joint(link_length_mm, n, "link_length_mm")
    tip, _, _, theta = _chain(q, l, link)
    return tip, theta[:, -1]


def fingertip_jacobian_mm(angle_rad, flexure_length_mm, link_length_mm) -> np.ndarray:
    """Analytic Jacobian ``d tip / d q`` (samples × 2 × joints, mm/rad) of the chain.

    ``d p / d q_j = R(theta_(j-1)) c'(q_j) + perp(p - E_j)`` (module docstring);
    the heading row ``d phi / d q_j = 1`` is not included.
    """
    q = np.atleast_2d(np.asarray(angle_rad, dtype=float))
    n = q.shape[1]
    l = _per_joint(flexure_length_mm, n, "flexure_length_mm")
    link = _per_joint(link_length_mm, n, "link_length_mm")
    return fingertip_pose_and_jacobian(q, l, link)[1]


def fingertip_pose_and_jacobian(q: np.ndarray, l: np.ndarray, link: np.ndarray):
    """Tip (samples × 2), ``d tip / d q`` (samples × 2 × joints) and heading (samples,).

    ``q`` is samples × joints; ``l`` and ``link`` are per-joint arrays (no checks:
    the inner loop of :func:`solve_ik` and of the stiffness fit).
    """
    tip, arc_ends, before, theta = _chain(q, l, link)
    dx, dy = _chord_slope_mm(q, l)
    cb, sb = np.cos(before), np.sin(before)
    lever = tip[:, None, :] - arc_ends
    jx = cb * dx - sb * dy - lever[..., 1]
    jy = sb * dx + cb * dy + lever[..., 0]
    return tip, np.stack([jx, jy], axis=1), theta[:, -1]


def solve_ik(
    target_xy_mm,
    flexure_length_mm,
    link_length_mm,
    phi_rad=None,
    n_joints: int | None = None,
    seed_rad=None,
    heading_weight_mm: float | None = None,
    tolerance_mm: float = 1e-10,
    max_iter: int = 200,
) -> IKResult:
    """Joint angles per target sample by damped least squares (Sec. II-A, first step).

    ``target_xy_mm`` (samples × 2) in the frame of :mod:`.statics`; ``phi_rad``
    (samples,) optionally asks for the fingertip heading ``sum q`` too, its error
    weighted by ``heading_weight_mm`` (default: the straight finger's length, so
    one radian counts like swinging the whole finger). Each sample starts from
    the previous one's solution; the first from ``seed_rad`` (default rest,
    ``q = 0``). A sample that cannot be reached keeps the closest pose found and
    reports its residual; nothing is raised for it.
    """
    target = np.asarray(target_xy_mm, dtype=float)
    if target.ndim != 2 or target.shape[1] != 2 or target.shape[0] < 1:
        raise SolveError("", f"fingertip target must be samples × 2 (x, y), got shape {target.shape}")
    if not np.all(np.isfinite(target)):
        raise SolveError("", "fingertip target has non-finite values")
    n = joint_count(flexure_length_mm, link_length_mm, seed_rad, n_joints=n_joints)
    l = _per_joint(flexure_length_mm, n, "flexure_length_mm")
    link = _per_joint(link_length_mm, n, "link_length_mm")
    weight = float(np.sum(l + link)) if heading_weight_mm is None else float(heading_weight_mm)
    samples = target.shape[0]
    phi = None
    if phi_rad is not None:
        phi = np.asarray(phi_rad, dtype=float).reshape(-1)
        if phi.shape != (samples,) or not np.all(np.isfinite(phi)):
            raise SolveError("", f"phi_rad must be {samples} finite values")
    q = np.zeros(n) if seed_rad is None else np.array(seed_rad, dtype=float).reshape(n)

    def error(qq: np.ndarray, k: int):
        tip, jac, heading = fingertip_pose_and_jacobian(qq[None, :], l, link)
        e = target[k] - tip[0]
        if phi is None:
            return e, jac[0]
        return (np.append(e, weight * (phi[k] - heading[0])),
                np.vstack([jac[0], np.full((1, n), weight)]))

    angles = np.zeros((samples, n))
    iterations = np.zeros(samples, dtype=int)
    scale = max(weight, 1.0)
    lam_min, lam_max = 1e-9 * scale, 1e6 * scale
    for k in range(samples):
        e, jac = error(q, k)
        norm = float(np.linalg.norm(e))
        lam = 1e-2 * scale
        steps = 0
        while norm > tolerance_mm and steps < max_iter:
            steps += 1
            eye = np.eye(jac.shape[0])
            accepted = False
            while lam <= lam_max:
                dq = jac.T @ np.linalg.solve(jac @ jac.T + lam**2 * eye, e)
                e_new, jac_new = error(q + dq, k)
                norm_new = float(np.linalg.norm(e_new))
                if norm_new < norm:
                    q, e, jac, norm = q + dq, e_new, jac_new, norm_new
                    lam = max(lam / 3.0, lam_min)
                    accepted = True
                    break
                lam *= 4.0
            if not accepted:  # no damped step reduces the error: a local minimum (out of reach)
                break
        angles[k], iterations[k] = q, steps
    tip, heading = fingertip_pose(angles, l, link)
    residual = np.linalg.norm(tip - target, axis=1)
    heading_residual = None if phi is None else np.abs(heading - phi)
    return IKResult(angle_rad=angles, residual_mm=residual,
                    heading_residual_rad=heading_residual, iterations=iterations)

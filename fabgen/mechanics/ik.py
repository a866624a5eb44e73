"""Inverse kinematics of the planar finger chain, the first step of Sec. II-A.

The paper samples the desired fingertip trajectory ``p_r(t_k)`` and solves the
inverse kinematics per sample for ``q_r(t_k)`` before applying eq. (9). The
chain, its frame and its analytic fingertip Jacobian are :class:`~.chain.Chain`'s.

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
from .chain import Chain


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


def _damped_steps(error, q: np.ndarray, tolerance_mm: float, max_iter: int, scale: float):
    """Damped least squares from ``q`` on ``error(q) -> (e, J)``; returns (q, steps taken)."""
    lam_min, lam_max = 1e-9 * scale, 1e6 * scale
    e, jac = error(q)
    norm = float(np.linalg.norm(e))
    lam = 1e-2 * scale
    steps = 0
    while norm > tolerance_mm and steps < max_iter:
        steps += 1
        eye = np.eye(jac.shape[0])
        accepted = False
        while lam <= lam_max:
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam**2 * eye, e)
            e_new, jac_new = error(q + dq)
            norm_new = float(np.linalg.norm(e_new))
            if norm_new < norm:
                q, e, jac, norm = q + dq, e_new, jac_new, norm_new
                lam = max(lam / 3.0, lam_min)
                accepted = True
                break
            lam *= 4.0
        if not accepted:  # no damped step reduces the error: a local minimum (out of reach)
            break
    return q, steps


def solve_ik(
    chain: Chain,
    target_xy_mm,
    phi_rad=None,
    seed_rad=None,
    heading_weight_mm: float | None = None,
    tolerance_mm: float = 1e-10,
    max_iter: int = 200,
) -> IKResult:
    """Joint angles per target sample by damped least squares (Sec. II-A, first step).

    ``target_xy_mm`` (samples × 2) in the chain's frame; ``phi_rad`` (samples,)
    optionally asks for the fingertip heading ``sum q`` too, its error weighted
    by ``heading_weight_mm`` (default: the straight finger's length, so one
    radian counts like swinging the whole finger). Each sample starts from the
    previous one's solution; the first from ``seed_rad`` (default rest,
    ``q = 0``). A sample that cannot be reached keeps the closest pose found and
    reports its residual; nothing is raised for it.
    """
    target = np.asarray(target_xy_mm, dtype=float)
    if target.ndim != 2 or target.shape[1] != 2 or target.shape[0] < 1:
        raise SolveError("", f"fingertip target must be samples × 2 (x, y), got shape {target.shape}")
    if not np.all(np.isfinite(target)):
        raise SolveError("", "fingertip target has non-finite values")
    n = chain.n_joints
    weight = chain.length_mm if heading_weight_mm is None else float(heading_weight_mm)
    samples = target.shape[0]
    phi = None
    if phi_rad is not None:
        phi = np.asarray(phi_rad, dtype=float).reshape(-1)
        if phi.shape != (samples,) or not np.all(np.isfinite(phi)):
            raise SolveError("", f"phi_rad must be {samples} finite values")
    q = np.zeros(n) if seed_rad is None else chain.angles(seed_rad)[0].copy()

    angles = np.zeros((samples, n))
    iterations = np.zeros(samples, dtype=int)
    for k in range(samples):
        def error(qq: np.ndarray, k=k):
            tip, jac, heading = chain.tip_jacobian_mm(qq[None, :])
            e = target[k] - tip[0]
            if phi is None:
                return e, jac[0]
            return (np.append(e, weight * (phi[k] - heading[0])),
                    np.vstack([jac[0], np.full((1, n), weight)]))

        q, iterations[k] = _damped_steps(error, q, tolerance_mm, max_iter, max(weight, 1.0))
        angles[k] = q
    tip, heading = chain.tip_pose_mm(angles)
    residual = np.linalg.norm(tip - target, axis=1)
    heading_residual = None if phi is None else np.abs(heading - phi)
    return IKResult(angle_rad=angles, residual_mm=residual,
                    heading_residual_rad=heading_residual, iterations=iterations)

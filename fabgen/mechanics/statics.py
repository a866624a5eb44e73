"""Forward statics and planar kinematics of a single-tendon finger.

With one tendon the joints decouple: each joint satisfies (eq. 6 with
``tau_a = T^T f``, eq. 3, and ``tau_p = -k q``)::

    k_i q_i = f J_i(q_i),    J_i(q) = s_i T(s_i q)

solved here by a safeguarded Newton iteration vectorised over samples and
joints. The kinematics treat each flexure as a circular arc of length ``l`` and
each link as rigid, in the frame of the README: origin on the flexure mid-plane
at the distal face of the base link, x along the straight finger, y toward the
side to which straight routing curls it.
"""

from __future__ import annotations

import numpy as np

from ..errors import SolveError
from ..units import TOLERANCES
from .tendon import TendonModel, routed_jacobian_mm, routed_jacobian_slope_mm


def solve_joint_angles_rad(
    stiffness_nmm_per_rad: np.ndarray,
    sides: np.ndarray,
    force_n: np.ndarray,
    flexure_length_mm: np.ndarray,
    offset_mm: np.ndarray,
    model: TendonModel = "exact",
    max_iter: int = 60,
) -> np.ndarray:
    """Joint angles (samples × joints) that balance tendon force ``force_n`` (samples,).

    Per joint ``i`` and force ``f``: the root of ``k_i q - f J_i(q)`` that
    continues from ``q = 0`` at ``f = 0``. Raises :class:`SolveError` when a
    joint has no stable equilibrium (``k_i <= f dJ_i/dq``: it would snap).
    """
    k = np.asarray(stiffness_nmm_per_rad, dtype=float)[None, :]
    s = np.asarray(sides, dtype=float)[None, :]
    l = np.broadcast_to(np.asarray(flexure_length_mm, dtype=float), k.shape[1:])[None, :]
    h = np.broadcast_to(np.asarray(offset_mm, dtype=float), k.shape[1:])[None, :]
    f = np.asarray(force_n, dtype=float)[:, None]
    q = f * s * h / k  # linear model as the first guess
    for _ in range(max_iter):
        residual = k * q - f * routed_jacobian_mm(q, s, l, h, model)
        slope = k - f * routed_jacobian_slope_mm(q, s, l, h, model)
        if np.any(slope <= 0.0):
            bad = int(np.argwhere(np.any(slope <= 0.0, axis=0))[0][0])
            raise SolveError(
                "", f"joint {bad + 1} has no stable equilibrium at the requested force "
                "(tendon stiffening exceeds the joint stiffness)")
        step = residual / slope
        q = q - step
        if np.max(np.abs(step), initial=0.0) < TOLERANCES.equilibrium_rad:
            break
    else:
        raise SolveError("", "joint equilibrium did not converge")
    return q


def arc_chord_mm(angle_rad, length_mm):
    """Local displacement of an arc of length ``l`` turning by ``q``: (l sin q / q, l (1 - cos q) / q)."""
    q = angle_rad
    sinc_q = np.sinc(q / np.pi)  # sin(q)/q, exact at 0
    half = np.sinc(q / (2.0 * np.pi))  # sin(q/2)/(q/2)
    return length_mm * sinc_q, length_mm * 0.5 * q * half**2


def chain_poses_mm(
    angle_rad: np.ndarray,
    flexure_length_mm: np.ndarray,
    link_length_mm: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Planar poses along the chain for joint angles ``angle_rad`` (samples × joints).

    Returns ``points`` (samples × (2n+1) × 2): the origin, then for each module
    the end of its flexure and the end of its link; and ``heading_rad``
    (samples × (2n+1)). The last point is the fingertip.
    """
    q = np.atleast_2d(np.asarray(angle_rad, dtype=float))
    n_samples, n = q.shape
    l = np.broadcast_to(np.asarray(flexure_length_mm, dtype=float), (n,))
    link = np.broadcast_to(np.asarray(link_length_mm, dtype=float), (n,))
    points = np.zeros((n_samples, 2 * n + 1, 2))
    heading = np.zeros((n_samples, 2 * n + 1))
    pos = np.zeros((n_samples, 2))
    theta = np.zeros(n_samples)
    for i in range(n):
        dx, dy = arc_chord_mm(q[:, i], l[i])
        c, s = np.cos(theta), np.sin(theta)
        pos = pos + np.stack([c * dx - s * dy, s * dx + c * dy], axis=1)
        theta = theta + q[:, i]
        points[:, 2 * i + 1], heading[:, 2 * i + 1] = pos, theta
        pos = pos + link[i] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        points[:, 2 * i + 2], heading[:, 2 * i + 2] = pos, theta
    return points, heading


def fingertip_mm(angle_rad, flexure_length_mm, link_length_mm) -> np.ndarray:
    """Fingertip position (samples × 2) of the chain."""
    points, _ = chain_poses_mm(angle_rad, flexure_length_mm, link_length_mm)
    return points[:, -1, :]

"""The grasp force: how hard the fingertip presses on an object it touches, as the tendon pulls on.

The finger closes freely to a target sample's pose ``q_s`` at that sample's tendon force
``f_s``, where an object stops its fingertip at ``p* = p(q_s)``. As the tendon force
rises to the actuator's full force, the fingertip stays there (a point contact: its
heading is free) and the joints find a new equilibrium. Virtual work with the contact
force ``lambda`` (N, the object's push on the fingertip, in the base frame)::

    k_i q_i - f_i J_i(q_i) - Q_i(q) - (dp/dq_i) . lambda = 0     (n joint equations)
    p(q) - p* = 0                                                 (2 constraints)

``n + 2`` equations in the ``n`` joint angles and the two components of ``lambda``:
``f_i`` are the span tensions (flexing, :mod:`.friction`), ``Q`` the weight's
generalised forces (:mod:`.gravity`). The force the fingertip presses on the object
is ``-lambda``.

The fingertip is a unit point mass's position (:func:`.gravity.generalised_force` with
the tip as the only mass and ``G = 1000 lambda``), so ``(dp/dq)^T lambda`` and its
derivative, the term ``sum lambda . d²p/dq dq`` of the Jacobian, come exact from the
weight's own formulas. Newton's method on all ``n + 2`` unknowns, force level by force
level (each from the last, the first from the free pose with ``lambda = 0``); a level
whose equilibrium leaves the model's range (:mod:`.weighted`'s bounds) ends the
curve there.

Without friction the held finger minimises the total potential energy ``E`` on the
constraint, and ``lambda`` is the derivative of that minimum with respect to ``p*``
(a virtual-work check in ``tests/test_grasp.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .friction import friction_sign, signed_span_tensions_n
from .gravity import FingerMasses, Gravity, generalised_force
from .tendon import jacobian_and_slope_mm

#: Newton iterations per force level, and the residual that counts as balanced (N·mm, mm)
MAX_ITER, BALANCED = 50, 1e-10
#: no Newton step turns a joint by more than this (rad)
MAX_STEP_RAD = 0.3


@dataclass(frozen=True, eq=False)
class Grasp:
    """The contact force on an object held at one target sample's fingertip, against tendon force."""

    sample: int  # the target sample (0-based)
    hold_mm: np.ndarray  # (2,) where the object stops the fingertip
    tendon_force_n: np.ndarray  # (L,) from the sample's force to full force
    contact_force_n: np.ndarray  # (L, 2): the fingertip's push on the object (-lambda)
    angle_rad: np.ndarray  # (L, n) the held finger's joints
    complete: bool  # every level found an equilibrium inside the model's range

    @property
    def magnitude_n(self) -> np.ndarray:
        return np.linalg.norm(self.contact_force_n, axis=1)

    @property
    def direction_deg(self) -> np.ndarray:
        """The push's direction in the base frame, degrees from +x toward +y."""
        return np.degrees(np.arctan2(self.contact_force_n[:, 1], self.contact_force_n[:, 0]))


def _tip_masses(chain) -> FingerMasses:
    """A unit mass at the fingertip (the tip link's distal end) and nothing else."""
    n = chain.n_joints
    mass = np.zeros(n + 1)
    mass[-1] = 1.0
    com = np.zeros((n + 1, 3))
    com[-1, 0] = chain.link_length_mm[-1]
    return FingerMasses(link_mass_g=mass, link_com_mm=com, arc_mass_g=np.zeros(n))


def _equations(chain, k, sides, force, q, lam, sigma, before, tip_masses):
    """The residual (n + 2,) and its Jacobian (n + 2, n + 2) at ``q`` (n,) and ``lambda`` (2,)."""
    n = chain.n_joints
    u = sides * q
    tension = signed_span_tensions_n(force, u, before, sigma)
    t, dt = jacobian_and_slope_mm(u, chain.flexure_length_mm, chain.offset_mm, chain.model)
    j = sides * t  # J_i(q_i) = s T(s q)
    contact = Gravity(np.array([1000.0 * lam[0], 1000.0 * lam[1], 0.0]), tip_masses)
    push, push_h = generalised_force(chain, contact, q[None])
    weight, weight_h = (np.zeros((1, n)), np.zeros((1, n, n))) if chain.gravity is None else \
        generalised_force(chain, chain.gravity, q[None])
    r = k * q - tension * j - weight[0] - push[0]
    matrix = np.zeros((n + 2, n + 2))
    sign = np.where(u < 0, -1.0, 1.0)
    block = -weight_h[0] - push_h[0]
    block[np.arange(n), np.arange(n)] += k - tension * (dt + 0.5 * sigma * sign * t)
    lower = np.tril(np.ones((n, n)), -1)
    block -= lower * (sigma * (sign * sides)[None, :] * (tension * j)[:, None])
    matrix[:n, :n] = block
    tip, tip_jac, _ = chain.tip_jacobian_mm(q[None])  # (1, 2), (1, 2, n)
    matrix[:n, n:] = -tip_jac[0].T
    matrix[n:, :n] = tip_jac[0]
    return np.concatenate([r, tip[0]]), matrix


def _newton_step(matrix: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Newton step of the held finger's equations. Where the hold over-constrains the finger
    (one joint: two fingertip equations and one angle; or a pose where the fingertip's Jacobian
    loses rank) the matrix is singular and the contact force is not unique: the least-squares step
    of smallest norm then gives the smallest contact force that holds it (for one joint: the
    push across the link, none along it)."""
    try:
        return np.linalg.solve(matrix, r)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(matrix, r, rcond=None)[0]


def hold(chain, stiffness_nmm_per_rad, sides, angle_rad, force_levels_n, sample: int = -1) -> Grasp:
    """The grasp of an object that stops the fingertip at the pose ``angle_rad`` (n,), reached freely
    at ``force_levels_n[0]``, as the tendon force rises through ``force_levels_n`` (module docstring)."""
    k = np.asarray(stiffness_nmm_per_rad, dtype=float)
    s = np.sign(np.asarray(sides, dtype=float))
    q = np.asarray(angle_rad, dtype=float).copy()
    levels = np.asarray(force_levels_n, dtype=float)
    n = chain.n_joints
    sigma = friction_sign(chain.friction_mu, "flexing")
    before = chain.turning_before_rad(s)
    masses = _tip_masses(chain)
    target = chain.tip_pose_mm(q[None])[0][0]
    from .weighted import _range

    low, high, _, _ = _range(chain)
    lam = np.zeros(2)
    angles, forces, complete = [], [], True
    for force in levels:
        ok = False
        for _ in range(MAX_ITER):
            r, matrix = _equations(chain, k, s, force, q, lam, sigma, before, masses)
            r[n:] -= target
            if np.max(np.abs(r)) < BALANCED:
                ok = True
                break
            step = -_newton_step(matrix, r)
            scale = min(1.0, MAX_STEP_RAD / max(float(np.max(np.abs(step[:n]))), 1e-300))
            q, lam = q + scale * step[:n], lam + scale * step[n:]
        u = s * q
        if not ok or np.any(u > high) or np.any(u < low):
            complete = False
            break
        angles.append(q.copy())
        forces.append(-lam.copy())
    count = len(angles)
    return Grasp(sample=sample, hold_mm=target, tendon_force_n=levels[:count],
                 contact_force_n=np.array(forces).reshape(count, 2),
                 angle_rad=np.array(angles).reshape(count, n), complete=complete)

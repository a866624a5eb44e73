"""Forward statics of a single-tendon finger.

With one tendon the joints decouple: each joint satisfies (eq. 6 with
``tau_a = T^T f``, eq. 3, and ``tau_p = -k q``)::

    k_i q_i = f J_i(q_i),    J_i(q) = s_i T(s_i q)

solved here by a safeguarded Newton iteration vectorised over samples and
joints. The geometry (flexure lengths, tendon offsets, tendon model) is the
:class:`~.chain.Chain`'s; its kinematics turn the angles into poses.
"""

from __future__ import annotations

import numpy as np

from ..errors import SolveError
from ..units import TOLERANCES
from .chain import Chain


def solve_joint_angles_rad(
    chain: Chain,
    stiffness_nmm_per_rad: np.ndarray,
    sides: np.ndarray,
    force_n: np.ndarray,
    max_iter: int = 60,
) -> np.ndarray:
    """Joint angles (samples × joints) that balance tendon force ``force_n`` (samples,).

    ``sides`` per joint: +1 straight, -1 switched (:class:`~fabgen.enums.Side`).
    Per joint ``i`` and force ``f``: the root of ``k_i q - f J_i(q)`` that
    continues from ``q = 0`` at ``f = 0``. Raises :class:`SolveError` naming the
    joint that has no stable equilibrium (``k_i <= f dJ_i/dq``: it would snap).
    """
    k = np.asarray(stiffness_nmm_per_rad, dtype=float)[None, :]
    s = np.asarray(sides, dtype=float)
    f = np.asarray(force_n, dtype=float)[:, None]
    if k.shape[1] != chain.n_joints or s.shape != (chain.n_joints,):
        raise SolveError("", f"{k.shape[1]} stiffness values and {s.size} sides for a chain of "
                         f"{chain.n_joints} joints")
    q = f * s[None, :] * chain.offset_mm[None, :] / k  # linear model as the first guess
    step = np.zeros_like(q)
    for _ in range(max_iter):
        residual = k * q - f * chain.tendon_jacobian_mm(q, s)
        slope = k - f * chain.tendon_slope_mm(q, s)
        unstable = slope <= 0.0
        if np.any(unstable):
            joint = int(np.argmax(np.any(unstable, axis=0)))
            sample = int(np.argmax(unstable[:, joint]))
            raise SolveError(
                "", f"no stable equilibrium at a tendon force of {f[sample, 0]:.4g} N (tendon "
                "stiffening exceeds the joint stiffness)", joint=joint + 1)
        step = residual / slope
        q = q - step
        if np.max(np.abs(step), initial=0.0) < TOLERANCES.equilibrium_rad:
            return q
    joint = int(np.argmax(np.max(np.abs(step), axis=0))) + 1
    raise SolveError("", f"equilibrium did not converge in {max_iter} Newton steps", joint=joint)

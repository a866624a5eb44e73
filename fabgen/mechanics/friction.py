"""Tendon friction in the channels: the capstan model, its span tensions and their derivatives.

The actuator pulls with ``f0`` at the base link's proximal face; the tendon is
anchored in the tip. From the base toward the tip it turns

- by ``|q_i| / 2`` at each of the two channel mouths that bound joint i's free
  span (the tendon leaves link i - 1 and enters link i along the chord of eq. 10);
- by ``beta_j`` inside link j (links numbered from the base, link 0; joint i joins
  links i - 1 and i): the total turning of link j's channel centre line, 0 for a
  straight channel (:func:`fabgen.geometry.shapes.channel_turning_rad`).

Every turn by ``theta`` multiplies the tension by ``exp(-mu theta)`` while the
finger flexes (the tendon is pulled through the channels) and by ``exp(+mu
theta)`` while it extends (the tendon is let out): Euler-Eytelwein's capstan
law. The free span across joint i touches nothing, so its tension is uniform::

    f_i = f0 exp(sigma (sum_{j<i} |q_j| + sum_{j<=i-1} beta_j + |q_i| / 2)),
    sigma = -mu (flexing), +mu (extending)

and joint i is in equilibrium when ``|k_i| u_i = f_i T(u_i)``, ``u_i = s_i q_i``
(the mirror model of Remark 3; :mod:`.statics` solves it). Joint i depends on
joints 1..i only, so the joints are solved in order, and ``mu = 0`` is the
frictionless finger exactly.

Relation to the paper's eq. (5). The paper approximates the tension lost up to
joint i as ``Delta f_i = f_r sum_{k<=i} (1 - exp(-mu_s q_k))`` and the friction
torque as ``tau_f,i = -f_r h sum_{k<=i} (1 - exp(-mu_s q_k))``, then leaves
friction out of its design. With the linear tendon model (``T = h``) this model's
torque loss at joint i is ``(f_i - f0) h = -f0 h (1 - exp(-mu theta_i))`` with
``theta_i`` the turning above. To first order in ``mu`` both are ``-f0 h mu``
times a sum of joint angles; they differ in three ways: eq. (5) adds the losses
of the joints (this model multiplies them, as a capstan does, which matters once
``mu theta`` is not small), eq. (5) counts joint i's whole angle (here only its
proximal mouth, ``|q_i| / 2``, lies before the span), and eq. (5) has no turning
inside the links (``beta_j``: a crossing channel turns the tendon twice).

Derivatives. Write the equilibrium of joint i, divided by ``k_i``, as
``Psi_i = u_i - f_i T(u_i) / k_i = 0``. Then::

    d Psi_i / d u_i = 1 - (f_i / k_i) (T'(u_i) + sigma T(u_i) / 2) = margin_i
    d Psi_i / d u_j = -sigma u_i                         (j < i)
    d Psi_i / d log k_i = u_i

so ``du / dp = -A^-1 dPsi/dp`` with ``A`` lower triangular, ``margin`` on its
diagonal and every entry left of it in row i equal to ``-sigma u_i``:
:func:`solve_lower` does the forward substitution with a running sum, O(n) per
right-hand side. The stability margin of the coupled joints is the diagonal.
"""

from __future__ import annotations

import numpy as np

from ..enums import Branch


def friction_sign(mu: float, branch: Branch | str) -> float:
    """``sigma`` of the span tensions: ``-mu`` while flexing, ``+mu`` while extending."""
    return -float(mu) if Branch(branch) is Branch.FLEXING else float(mu)


def span_tensions_n(force_n, bend_rad, turning_before_rad, mu: float,
                    branch: Branch | str = Branch.FLEXING) -> np.ndarray:
    """The tension of every joint's free span (..., S, n) for bends ``u = |q|`` (..., S, n).

    ``force_n`` (..., S) is the actuator's pull ``f0``; ``turning_before_rad`` (n,)
    the channel turning in the links before each joint (:meth:`.chain.Chain.turning_before_rad`).
    """
    return signed_span_tensions_n(force_n, bend_rad, turning_before_rad, friction_sign(mu, branch))


def signed_span_tensions_n(force_n, bend_rad, turning_before_rad, sigma) -> np.ndarray:
    """:func:`span_tensions_n` with ``sigma`` (a number, or (..., S) one per row) given:
    ``f0 exp(sigma (sum_{k<i} u_k + turning_i + u_i / 2))``."""
    u = np.abs(np.asarray(bend_rad, dtype=float))
    before = np.cumsum(u, axis=-1) - u  # sum over the proximal joints
    wrap = before + np.asarray(turning_before_rad, dtype=float) + 0.5 * u
    return np.asarray(force_n, dtype=float)[..., None] * np.exp(np.asarray(sigma, dtype=float)[..., None] * wrap)


def solve_lower(margin: np.ndarray, bend_rad: np.ndarray, sigma: float,
                rhs: np.ndarray) -> np.ndarray:
    """``x`` with ``A x = rhs``, ``A`` the equilibrium's lower-triangular derivative (module docstring).

    ``margin`` and ``bend_rad`` are (..., n); ``rhs`` is (..., n) or (..., n, m) for
    ``m`` right-hand sides. Row i: ``margin_i x_i - sigma u_i sum_{j<i} x_j = rhs_i``.
    """
    matrix = rhs.ndim == margin.ndim + 1
    b = rhs if matrix else rhs[..., None]
    if sigma == 0.0:
        x = b / margin[..., None]
        return x if matrix else x[..., 0]
    x = np.empty_like(b, dtype=float)
    running = np.zeros(b.shape[:-2] + b.shape[-1:])
    for i in range(margin.shape[-1]):
        x[..., i, :] = (b[..., i, :] + sigma * bend_rad[..., i, None] * running) / margin[..., i, None]
        running = running + x[..., i, :]
    return x if matrix else x[..., 0]

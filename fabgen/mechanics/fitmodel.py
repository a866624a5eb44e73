"""The forward model the stiffness fit solves, in its two parametrisations (Remarks 1 and 3).

The fit (:mod:`.fit`) asks for one constant stiffness vector ``k`` and routing
``s`` whose forward statics (``k_i q_i = f J_i(q_i)``, eqs. 6, 3, 10-11,
:func:`.statics.solve_joint_angles_rad`) put the fingertip on the target
(:class:`.path.FingertipTarget`).

Jacobian, analytic: from ``k q = f J(q)``, ``dq_i / d log k_i = -q_i / (1 - f
J_i'(q_i) / k_i)``, times the fingertip Jacobian of :class:`.chain.Chain`;
for the signed compliance ``c = s / k``, ``dq / dc = q / (c margin)`` (``f h``
at ``c -> 0``).

Two parametrisations:

- **Signed compliance** ``c_i = s_i / k_i`` (:meth:`FitModel.compliance`):
  passes continuously through a rigid joint (``c = 0``) to the other routing,
  so a least-squares fit in ``c`` finds the routing too (Remark 3).
- **Gauge** ``x = (v, a)`` (:meth:`FitModel.gauge`): ``v_i = log k_i^mat`` is
  boxed in the material's ``[log k_min, log k_max]`` and ``a = log alpha`` is
  the force factor, so the stiffness at the target's forces is
  ``exp(v_i - a)``. The box keeps the ratio span inside ``k_max / k_min``
  exactly (Remark 1: only ratios shape the path); the flat gauge direction is
  harmless to the trust-region steps.

Both are bounded so that every joint stays stable (``k > 2 f dJ/dq``) and stays
inside the statics' range (:func:`.statics.limits_rad`: the root of ``k u = f T(u)``
lies below the limit ``u_max`` when ``k > f T(u_max) / u_max``) at the largest force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..enums import Match, Side
from ..errors import SolveError
from .chain import Chain
from .path import FingertipTarget
from .statics import limits_rad, solve_joint_angles_rad

#: the final polish stops below this RMS (mm): an exact fit (``points``), or one as good as
#: the spline a ``path`` target is matched to (:func:`.path.densify`)
EXACT_RMS_MM, PATH_EXACT_RMS_MM = 1e-9, 1e-5
#: a signed compliance below this (rad per N·mm) counts as a rigid joint
RIGID_COMPLIANCE = 1e-9


def stiffness_floor(chain: Chain, force_n: float) -> np.ndarray:
    """Per joint, the least stiffness that keeps its equilibrium at ``force_n`` (frictionless, the
    largest tension) stable with a margin of 2 (``k > 2 f max dT/du``) and inside the statics'
    range with 1 % to spare (``k > 1.01 f T(u_max) / u_max``)."""
    limit, _ = limits_rad(chain)
    u = np.linspace(0.0, 1.0, 257)[:, None] * limit[None, :]
    ones = np.ones(chain.n_joints)
    slope = np.max(chain.tendon_slope_mm(u, ones), axis=0)
    reach = chain.tendon_jacobian_mm(limit[None, :], ones)[0] / limit
    return force_n * np.maximum(2.0 * slope, 1.01 * reach)


def sides_of(compliance: np.ndarray, default) -> tuple[Side, ...]:
    """The routing a signed compliance gives: its sign, ``default`` where it is exactly 0."""
    return tuple(Side.SWITCHED if c < 0 else Side.STRAIGHT if c > 0 else Side(int(d))
                 for c, d in zip(compliance, default))


@dataclass(frozen=True, eq=False)
class FitModel:
    """A chain, a target and the material's span: the residuals and bounds of the fit."""

    chain: Chain
    target: FingertipTarget
    log_lo: float  # log of the material's stiffness range, N·mm/rad
    log_hi: float
    k_floor: float  # smallest stiffness at the target's largest force: stable, under half a turn

    @classmethod
    def of(cls, chain: Chain, target: FingertipTarget, k_lo: float, k_hi: float) -> "FitModel":
        f_max = float(np.max(target.force_n))
        k_floor = np.max(stiffness_floor(chain, f_max))
        return cls(chain=chain, target=target, log_lo=float(np.log(k_lo)),
                   log_hi=float(np.log(k_hi)), k_floor=float(k_floor))

    @property
    def n(self) -> int:
        return self.chain.n_joints

    @property
    def span(self) -> float:
        """``log(k_max / k_min)``."""
        return self.log_hi - self.log_lo

    @property
    def a_max(self) -> float:
        """Largest log force factor: the softest material joint still at ``k_floor``."""
        return self.log_lo - float(np.log(self.k_floor))

    @property
    def exact_cost(self) -> float:
        """Cost below which the target counts as met (:data:`EXACT_RMS_MM`)."""
        rms = PATH_EXACT_RMS_MM if self.target.match is Match.PATH else EXACT_RMS_MM
        return rms**2 * self.target.samples

    def rms_mm(self, cost: float) -> float:
        return float(np.sqrt(cost / self.target.samples))

    def gauge_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.append(np.full(self.n, self.log_lo), self.a_max - 60.0),
                np.append(np.full(self.n, self.log_hi), self.a_max))

    def compliance_bounds(self, sides, free) -> tuple[np.ndarray, np.ndarray]:
        """``|c| <= 1 / k_floor``; a forced joint keeps its sign (it may go rigid)."""
        c_max = 1.0 / self.k_floor
        s = np.asarray(sides, dtype=float)
        return (np.where(free | (s < 0), -c_max, 0.0), np.where(free | (s > 0), c_max, 0.0))

    @staticmethod
    def stiffness_of(x: np.ndarray) -> np.ndarray:
        """Stiffness at the target's forces, ``exp(v - a)``, of gauge parameters ``x``."""
        return np.exp(x[:-1] - x[-1])

    def equilibrium(self, k, sides, jacobian: bool = True):
        """Forward statics at the target forces: angles, tip, heading and, with ``jacobian``,
        ``d tip / d q`` and the stability margin ``1 - f J'(q) / k``."""
        force = self.target.force_n
        q = solve_joint_angles_rad(self.chain, k, sides, force)
        if not jacobian:
            tip, heading = self.chain.tip_pose_mm(q)
            return q, tip, heading, None, None
        margin = 1.0 - force[:, None] * self.chain.tendon_slope_mm(q, sides) / k
        tip, jac_q, heading = self.chain.tip_jacobian_mm(q)
        return q, tip, heading, jac_q, margin

    def forward(self, log_k: np.ndarray, sides):
        """Angles, tip, heading and ``d tip / d log k`` (samples × 2 × joints) of a design."""
        q, tip, heading, jac_q, margin = self.equilibrium(np.exp(log_k), sides)
        return q, tip, heading, jac_q * (-q / margin)[:, None, :]

    def gauge(self, sides, x: np.ndarray, jacobian: bool = True):
        """Residual (and Jacobian) in the gauge parameters, routing fixed; (None, None) where
        a joint has no equilibrium."""
        try:
            q, tip, heading, jac_q, margin = self.equilibrium(self.stiffness_of(x), sides, jacobian)
        except SolveError:
            return None, None
        if not jacobian:
            return self.target.residual(tip, heading)[0], None
        dq = -q / margin
        r, jw = self.target.residual(tip, heading, jac_q * dq[:, None, :], dq)
        return r, np.hstack([jw, -jw.sum(axis=1, keepdims=True)])

    def compliance(self, c: np.ndarray, jacobian: bool = True):
        """Residual (and Jacobian) in the signed compliance (routing from its sign)."""
        sides = np.where(c < 0, -1.0, 1.0)
        moving = np.abs(c) > RIGID_COMPLIANCE
        try:
            q, tip, heading, jac_q, margin = self.equilibrium(
                1.0 / np.where(moving, np.abs(c), RIGID_COMPLIANCE), sides, jacobian)
        except SolveError:
            return None, None
        if not jacobian:
            return self.target.residual(tip, heading)[0], None
        dq = np.where(moving, q / (np.where(moving, c, 1.0) * margin),
                      self.target.force_n[:, None] * self.chain.offset_mm)
        return self.target.residual(tip, heading, jac_q * dq[:, None, :], dq)

    def gauge_start(self, log_k: np.ndarray, sides) -> np.ndarray:
        """Gauge parameters for a log-stiffness ``log_k`` (at the target's forces) in the span.

        Of the windows that keep the stiffest joint, the softest, or clip least, the one
        whose start tracks best (stiffest at the top if that is stable).
        """
        lower, upper = self.gauge_bounds()
        best_x, best_cost = None, np.inf
        for low in (np.max(log_k) - self.span, np.min(log_k),
                    0.5 * (np.max(log_k) + np.min(log_k)) - 0.5 * self.span):
            clipped = np.clip(log_k, low, low + self.span)
            a = min(self.log_hi - np.max(clipped), self.a_max)
            x = np.append(clipped + a, a)
            r, _ = self.gauge(sides, np.clip(x, lower, upper), jacobian=False)
            cost = np.inf if r is None else float(r @ r)
            if best_x is None or cost < best_cost:
                best_x, best_cost = x, cost
            if np.max(log_k) - np.min(log_k) <= self.span:
                break  # already inside: every window is the same
        return best_x

    def bending_start(self, log_k_mat: np.ndarray, total_turn_rad: float) -> np.ndarray:
        """Log-stiffness at the target force that gives the linear model ``total_turn_rad``
        for material-scale log-stiffness ``log_k_mat``."""
        f_max = float(np.max(self.target.force_n))
        a = np.log(total_turn_rad) - np.log(np.sum(self.chain.offset_mm * f_max * np.exp(-log_k_mat)))
        return log_k_mat - a

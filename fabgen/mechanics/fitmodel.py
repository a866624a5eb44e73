"""The forward model the stiffness fit solves, in its parametrisations (Remarks 1 and 3).

The fit (:mod:`.fit`) asks for one constant stiffness vector ``k`` and routing
``s`` whose forward statics (``k_i u_i = f_i T(u_i)``, eqs. 6, 3, 10-11, with the
flexing branch's friction, :func:`.statics.equilibrium`) put the fingertip on
the target (:class:`.path.FingertipTarget`).

Jacobian, analytic: from the equilibrium, ``du / d log k = -A^-1 diag(u)`` with
``A`` the lower-triangular derivative of :mod:`.friction` (diagonal without
friction: ``dq_i / d log k_i = -q_i / (1 - f J_i'(q_i) / k_i)``), times the
fingertip Jacobian of :class:`.chain.Chain`; for the signed compliance
``c = s / k``, ``du / dc = A^-1 diag(s f T(u))`` (``f h`` at ``c -> 0``).

Parametrisations:

- **Signed compliance** ``c_i = s_i / k_i`` (:meth:`FitModel.compliance`):
  passes continuously through a rigid joint (``c = 0``) to the other routing,
  so a least-squares fit in ``c`` finds the routing too (Remark 3).
- **Gauge** ``x = (w, alpha)`` (:meth:`FitModel.gauge`, ``scale: fit-material``):
  ``w_i = 1 / k_i^mat``, the material-scale compliance, is boxed in the
  material's ``[1 / k_max, 1 / k_min]`` and ``alpha`` is the force factor, so the
  signed compliance at the target's forces is ``c_i = s_i w_i alpha`` and the
  stiffness ``1 / (w_i alpha)``. The box keeps the ratio span inside ``k_max /
  k_min`` exactly (Remark 1: only ratios shape the path); the flat gauge direction
  is harmless to the damped steps. In compliance the joint angles are nearly
  linear (``u ~ c f h``), and so is the residual: measured from the paper's start on
  the three targets of ``tests/data``, 200 evaluations of trf reach 2.7e-8, 2.8e-10
  and 3.134 mm RMS here against 3.0e-6, 5.9e-4 and 3.162 mm in ``(log k, log alpha)``.
- **Absolute** ``x = w`` (``scale: fixed-force``): the force factor is the
  user's, ``alpha = max_force_n / f_max``, and ``w_i`` is boxed in joint i's own
  material range at that force: every design the fit can return is one the
  scale step accepts.

With the finger's weight (``chain.gravity``, :mod:`.gravity`) the motion depends on
the absolute scale (the weight does not scale with the tendon force): the gauge
parameters then give the physical finger, stiffness ``K = 1 / w`` at the tendon
forces ``alpha f``, solved with every joint at once (:mod:`.weighted`), and the
derivatives use the whole matrix ``A`` of the equilibrium::

    du / dw = A^-1 diag(K u),    du / d alpha = A^-1 (F T / (alpha K))

(``Psi_i = u_i - w_i (alpha f_i T_i + s_i Q_i)``, ``F`` the physical tensions). The
signed compliance has no absolute scale: its relaxed search (:mod:`.routing`) runs
weightless (:meth:`FitModel.weightless`), and the refinement, the polish and the
quantisation, in the gauge, carry the weight.

All are bounded so that every joint stays stable (``k > 2 f dJ/dq``) and inside
the statics' range (:func:`stiffness_floor`) at the largest force.
Every evaluation takes a batch of designs (leading dimensions) as well as one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..enums import Branch, Match, Side
from ..errors import SolveError
from .chain import Chain
from .friction import solve_lower
from .path import FingertipTarget
from .statics import equilibrium, limits_rad
from .tendon import jacobian_mm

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
class Motion:
    """A batch of designs' forward statics at the target's forces, and their derivatives."""

    ok: np.ndarray  # (...,) every joint of the design found its equilibrium
    angle_rad: np.ndarray  # (..., S, n)
    tip_mm: np.ndarray  # (..., S, 2)
    heading_rad: np.ndarray  # (..., S)
    dtip_dq: np.ndarray | None  # (..., S, 2, n)
    margin: np.ndarray | None  # (..., S, n): the diagonal of A
    tension_n: np.ndarray | None  # (..., S, n)
    sigma: float
    coupling: np.ndarray | None = None  # (..., S, n, n): A of a finger with weight
    sides: np.ndarray | None = None  # (..., 1, n) with weight: q = s u, u of either sign

    def dq(self, rhs: np.ndarray) -> np.ndarray:
        """``s ⊙ A^-1 rhs`` (..., S, n, m): joint-angle derivatives for equilibrium sources ``rhs``."""
        if self.coupling is not None:
            return self.sides[..., None] * np.linalg.solve(self.coupling, rhs)
        u = np.abs(self.angle_rad)
        s = np.where(self.angle_rad < 0, -1.0, 1.0)
        return s[..., None] * solve_lower(self.margin, u, self.sigma, rhs)

    @property
    def bend_rad(self) -> np.ndarray:
        """``u = s q`` (..., S, n)."""
        return np.abs(self.angle_rad) if self.sides is None else self.sides * self.angle_rad

    def dq_dlogk(self) -> np.ndarray:
        """``d q / d log k`` (..., S, n, n)."""
        u = self.bend_rad
        return -self.dq(u[..., :, None] * np.eye(u.shape[-1]))

    def chained(self, dq: np.ndarray):
        """Tip and heading derivatives (..., S, 2, m) and (..., S, m) for ``dq`` (..., S, n, m)."""
        return np.einsum("...cn,...nm->...cm", self.dtip_dq, dq), dq.sum(axis=-2)

    def by_logk(self):
        """``d tip / d log k`` (..., S, 2, n) and ``d heading / d log k`` (..., S, n).

        Without friction ``dq / d log k`` is diagonal, ``-q / margin``: no matrix is formed."""
        if self.sigma == 0.0 and self.coupling is None:
            diagonal = -self.angle_rad / self.margin
            return self.dtip_dq * diagonal[..., None, :], diagonal
        return self.chained(self.dq_dlogk())


@dataclass(frozen=True, eq=False)
class FitModel:
    """A chain, a target and the material's bounds: the residuals and bounds of the fit."""

    chain: Chain
    target: FingertipTarget
    log_lo: np.ndarray  # (n,) log of the least material-scale stiffness of each joint
    log_hi: np.ndarray  # (n,) log of the largest
    k_floor: float  # smallest stiffness at the target's largest force: stable and in range
    fixed_a: float | None = None  # absolute bounds: log of the user's force factor

    @classmethod
    def of(cls, chain: Chain, target: FingertipTarget, k_lo, k_hi,
           max_force_n: float | None = None) -> "FitModel":
        """``k_lo``, ``k_hi`` per joint or one for all. Without ``max_force_n`` the span they all
        share bounds the ratios (fit-material); with it each joint's own range at that force
        bounds its stiffness (fixed-force). Raises :class:`SolveError` when no joint can fit."""
        n = chain.n_joints
        lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (k_lo, k_hi))
        f_max = float(np.max(target.force_n))
        floor = stiffness_floor(chain, f_max)
        if max_force_n is None:
            return cls(chain=chain, target=target, log_lo=np.full(n, np.log(np.max(lo))),
                       log_hi=np.full(n, np.log(np.min(hi))), k_floor=float(np.max(floor)))
        factor = float(max_force_n) / float(target.force_n[-1])
        least = np.maximum(lo, factor * floor * 1.0001)
        for j in np.flatnonzero(least >= hi):
            raise SolveError("", (
                f"at {max_force_n:g} N even the stiffest material ({hi[j]:.4g} N·mm/rad) would let "
                "the joint snap or bend past its range; lower actuation.max_force_n"), joint=j + 1)
        return cls(chain=chain, target=target, log_lo=np.log(least), log_hi=np.log(hi),
                   k_floor=float(np.max(floor)), fixed_a=float(np.log(factor)))

    @property
    def n(self) -> int:
        return self.chain.n_joints

    @property
    def absolute(self) -> bool:
        return self.fixed_a is not None

    @property
    def span(self) -> float:
        """``log(k_max / k_min)`` the joints share."""
        return float(np.min(self.log_hi) - np.max(self.log_lo))

    @property
    def a_max(self) -> float:
        """Largest log force factor (ratio mode): the softest material joint still at ``k_floor``."""
        return float(np.max(self.log_lo)) - float(np.log(self.k_floor))

    @property
    def exact_cost(self) -> float:
        """Cost below which the target counts as met (:data:`EXACT_RMS_MM`)."""
        rms = PATH_EXACT_RMS_MM if self.target.match is Match.PATH else EXACT_RMS_MM
        return rms**2 * self.target.samples

    def rms_mm(self, cost):
        return np.sqrt(np.asarray(cost, dtype=float) / self.target.samples)

    def with_target(self, target: FingertipTarget) -> "FitModel":
        return FitModel(self.chain, target, self.log_lo, self.log_hi, self.k_floor, self.fixed_a)

    @property
    def weighted(self) -> bool:
        """The finger has weight in its bending plane: the scale matters (module docstring)."""
        return self.chain.gravity is not None and self.chain.gravity.in_plane != 0

    def weightless(self) -> "FitModel":
        """The same fit without the finger's weight (the relaxed routing search)."""
        if self.chain.gravity is None:
            return self
        return FitModel(self.chain.replaced(gravity=None), self.target, self.log_lo, self.log_hi,
                        self.k_floor, self.fixed_a)

    def gauge_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        w_lo, w_hi = np.exp(-self.log_hi), np.exp(-self.log_lo)
        if self.absolute:
            return w_lo, w_hi
        alpha = np.exp(self.a_max)
        return np.append(w_lo, alpha * 1e-9), np.append(w_hi, alpha)

    def compliance_bounds(self, sides, free) -> tuple[np.ndarray, np.ndarray]:
        """``|c| <= 1 / k_floor``; a forced joint keeps its sign (it may go rigid)."""
        c_max = 1.0 / self.k_floor
        s = np.asarray(sides, dtype=float)
        return (np.where(free | (s < 0), -c_max, 0.0), np.where(free | (s > 0), c_max, 0.0))

    def force_factor(self, x: np.ndarray) -> np.ndarray:
        """``alpha`` of gauge parameters (..., P)."""
        x = np.asarray(x, dtype=float)
        return np.full(x.shape[:-1], np.exp(self.fixed_a)) if self.absolute else x[..., -1]

    def stiffness_of(self, x: np.ndarray) -> np.ndarray:
        """Stiffness at the target's forces, ``1 / (w alpha)``, of gauge parameters ``x`` (..., P)."""
        x = np.asarray(x, dtype=float)
        return 1.0 / (x[..., :self.n] * self.force_factor(x)[..., None])

    def gauge_of(self, log_k: np.ndarray, log_a) -> np.ndarray:
        """Gauge parameters of log-stiffness at the target's forces and a log force factor."""
        log_k = np.asarray(log_k, dtype=float)
        log_a = np.asarray(log_a, dtype=float)
        w = np.exp(-(log_k + log_a[..., None]))
        return w if self.absolute else np.concatenate([w, np.exp(log_a)[..., None]], axis=-1)

    def motion(self, k, sides, jacobian: bool = True, force_factor=None) -> Motion:
        """Forward statics (flexing) of designs ``k`` (..., n) at the target's forces (times
        ``force_factor`` (...,) when given: the physical finger of a weighted fit)."""
        force = self.target.force_n if force_factor is None else (
            np.asarray(force_factor, dtype=float)[..., None] * self.target.force_n)
        eq = equilibrium(self.chain, k, sides, force, Branch.FLEXING)
        ok = np.all(eq.ok, axis=(-2, -1))
        q = np.where(eq.ok, eq.angle_rad, 0.0)
        flat = q.reshape(-1, self.n)
        if not jacobian:
            tip, heading = self.chain.tip_pose_mm(flat)
            return Motion(ok, q, tip.reshape(q.shape[:-1] + (2,)), heading.reshape(q.shape[:-1]),
                          None, None, None, eq.sigma)
        tip, dtip, heading = self.chain.tip_jacobian_mm(flat)
        coupling = None if eq.coupling is None else np.where(
            ok[..., None, None, None], eq.coupling, np.eye(self.n))
        side = None if eq.coupling is None else np.sign(np.broadcast_to(
            np.asarray(sides, dtype=float), np.shape(k)))[..., None, :]
        return Motion(ok, q, tip.reshape(q.shape[:-1] + (2,)), heading.reshape(q.shape[:-1]),
                      dtip.reshape(q.shape[:-1] + (2, self.n)), np.where(eq.ok, eq.margin, 1.0),
                      np.where(eq.ok, eq.tension_n, 0.0), eq.sigma, coupling, side)

    def forward(self, log_k: np.ndarray, sides, force_factor: float = 1.0):
        """Angles, tip, heading and ``d tip / d log k`` (samples × 2 × joints) of one design
        (with weight: the physical finger, stiffness and forces times ``force_factor``)."""
        if self.weighted:
            m = self.motion(np.exp(log_k) * force_factor, sides, force_factor=force_factor)
        else:
            m = self.motion(np.exp(log_k), sides)
        if not np.all(m.ok):
            raise SolveError("", "the design has no equilibrium at a target force")
        return m.angle_rad, m.tip_mm, m.heading_rad, m.by_logk()[0]

    def by_compliance(self, c: np.ndarray, sides, jacobian: bool = True):
        """Residuals (..., r), ``d r / d c`` (..., r, n) and which designs have an equilibrium,
        of signed compliances ``c`` (..., n) with the routing ``sides``."""
        moving = np.abs(c) > RIGID_COMPLIANCE
        m = self.motion(1.0 / np.where(moving, np.abs(c), RIGID_COMPLIANCE), sides, jacobian)
        if not jacobian:
            return self.target.residual(m.tip_mm, m.heading_rad)[0], None, m.ok
        u = np.abs(m.angle_rad)
        source = np.asarray(sides, dtype=float)[..., None, :] * m.tension_n * jacobian_mm(
            u, self.chain.flexure_length_mm, self.chain.offset_mm, self.chain.model)
        if m.sigma == 0.0:
            diagonal = np.where(m.angle_rad < 0, -1.0, 1.0) * source / m.margin
            dtip, dphi = m.dtip_dq * diagonal[..., None, :], diagonal
        else:
            dtip, dphi = m.chained(m.dq(source[..., :, None] * np.eye(self.n)))
        r, jac = self.target.residual(m.tip_mm, m.heading_rad, dtip, dphi)
        return r, jac, m.ok

    def gauge_batch(self, sides, x: np.ndarray, jacobian: bool = True):
        """Residuals (..., r) and Jacobians (..., r, P) of gauge parameters ``x`` (..., P), routing
        fixed, and which designs have an equilibrium (the others' rows are not meaningful)."""
        x = np.asarray(x, dtype=float)
        s = np.broadcast_to(np.asarray(sides, dtype=float), x.shape[:-1] + (self.n,))
        if self.weighted:
            return self._weighted_gauge(s, x, jacobian)
        w, alpha = x[..., :self.n], self.force_factor(x)[..., None]
        r, jac, ok = self.by_compliance(s * w * alpha, s, jacobian)
        if not jacobian:
            return r, None, ok
        jw = jac * (s * alpha)[..., None, :]
        if not self.absolute:
            jw = np.concatenate([jw, np.einsum("...rn,...n->...r", jac, s * w)[..., None]], axis=-1)
        return r, jw, ok

    def _weighted_gauge(self, s, x: np.ndarray, jacobian: bool):
        """:meth:`gauge_batch` of a finger with weight: the physical finger (module docstring)."""
        w, alpha = x[..., :self.n], self.force_factor(x)
        m = self.motion(1.0 / w, s, jacobian, force_factor=alpha)
        if not jacobian:
            return self.target.residual(m.tip_mm, m.heading_rad)[0], None, m.ok
        stiffness = (1.0 / w)[..., None, :]
        u = m.bend_rad
        source = (stiffness * u)[..., :, None] * np.eye(self.n)
        t = jacobian_mm(u, self.chain.flexure_length_mm, self.chain.offset_mm, self.chain.model)
        if not self.absolute:
            by_alpha = m.tension_n * t / (alpha[..., None, None] * stiffness)
            source = np.concatenate([source, by_alpha[..., None]], axis=-1)
        dtip, dphi = m.chained(m.dq(source))
        r, jac = self.target.residual(m.tip_mm, m.heading_rad, dtip, dphi)
        return r, jac, m.ok

    def gauge(self, sides, x: np.ndarray, jacobian: bool = True):
        """Residual (and Jacobian) of one design in the gauge parameters; (None, None) where a
        joint has no equilibrium."""
        r, jac, ok = self.gauge_batch(sides, x, jacobian)
        return (r, jac) if ok else (None, None)

    def compliance(self, c: np.ndarray, jacobian: bool = True):
        """Residual (and Jacobian) in the signed compliance (routing from its sign)."""
        r, jac, ok = self.by_compliance(c, np.where(c < 0, -1.0, 1.0), jacobian)
        return (r, jac) if ok else (None, None)

    def gauge_start(self, log_k: np.ndarray, sides) -> np.ndarray:
        """Gauge parameters for a log-stiffness ``log_k`` (at the target's forces) in the bounds.

        Ratio mode: of the windows that keep the stiffest joint, the softest, or clip least,
        the one whose start tracks best. Absolute mode: ``log_k`` at the user's force, clipped.
        """
        lower, upper = self.gauge_bounds()
        if self.absolute:
            return np.clip(self.gauge_of(log_k, self.fixed_a), lower, upper)
        starts = []
        for low in (np.max(log_k) - self.span, np.min(log_k),
                    0.5 * (np.max(log_k) + np.min(log_k)) - 0.5 * self.span):
            clipped = np.clip(log_k, low, low + self.span)
            a = min(float(np.min(self.log_hi)) - np.max(clipped), self.a_max)
            starts.append(np.clip(self.gauge_of(clipped, a), lower, upper))
            if np.max(log_k) - np.min(log_k) <= self.span:
                break  # already inside: every window is the same
        r, _, ok = self.gauge_batch(sides, np.array(starts), jacobian=False)
        cost = np.where(ok, np.sum(r * r, axis=-1), np.inf)
        return starts[int(np.argmin(cost))]

    def bending_start(self, log_k_mat: np.ndarray, total_turn_rad: float) -> np.ndarray:
        """Log-stiffness at the target force that gives the linear model ``total_turn_rad``
        for material-scale log-stiffness ``log_k_mat``."""
        f_max = float(np.max(self.target.force_n))
        a = np.log(total_turn_rad) - np.log(np.sum(self.chain.offset_mm * f_max * np.exp(-log_k_mat)))
        return log_k_mat - a

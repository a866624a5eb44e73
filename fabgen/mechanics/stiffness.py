"""Joint stiffness from a sampled joint trajectory: eq. (9) and Remarks 2-3.

For samples ``k = 1..N-1`` of a trajectory ``q_k`` driven by tendon force
``f_k`` (sample 0 is the rest pose, ``f_0 = 0``, ``q_0 = 0``), eq. (9) gives per
joint ``i``::

    k_ik = J_i(q_ik) * df_k / dq_ik                       (eq. 9 as printed)

Eq. (9) holds ``J`` constant within a step and so drops ``f dJ/dq dq``. The
stiffness that is consistent with the nonlinear equilibrium
``k_i q_i = f J_i(q_i)`` restores it::

    k_ik = (f_k J_i(q_ik) - f_(k-1) J_i(q_i(k-1))) / dq_ik   (consistent)

The two coincide for the linear tendon model (``J = h``). A constant stiffness
vector reproduces its own trajectory exactly under the consistent form, so a
forward-statics round trip recovers it to round-off.

With tendon friction (:mod:`.friction`) joint i is driven by its span's tension
``f_i``, known along the target from the angles of joints 1..i: the design uses
``f_i`` of the flexing branch for ``f`` in both forms, so the designed finger,
with friction, follows the target exactly as the frictionless one does without. Samples where a joint does
not move (``|dq| < TOLERANCES.still_joint_rad``) are left out for that joint.
The design value per joint is the mean over samples; Remark 2's spread is the
min, max and coefficient of variation of the per-sample values.

With the finger's weight (:mod:`.gravity`) the equilibrium is ``k_i q_i = f_i J_i(q_i)
+ Q_i(q)``: both forms gain ``dQ_ik / dq_ik`` (``Q`` along the target, in absolute
units). It does not scale with the tendon force, so it is kept apart, as
``offset_nmm_per_rad``: the stiffness at a scale ``alpha`` (Remark 1) is then
``alpha k + offset`` (:func:`.scale.material_window`).

Routing, Remark 3: computed with straight routing, a joint whose mean stiffness
is negative is turned the other way by switched routing, ``J(q) = -T(-q)``, and
designed with that Jacobian, which makes its stiffness positive. A design asks
per joint with :class:`~fabgen.enums.Routing`; the result is a
:class:`~fabgen.enums.Side` per joint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..enums import Branch, Routing, Side
from ..errors import SolveError
from ..units import TOLERANCES
from .chain import Chain
from .friction import span_tensions_n


@dataclass(frozen=True)
class JointSpread:
    """Remark 2: how much the per-sample stiffness of one joint varies."""

    min_nmm_per_rad: float
    max_nmm_per_rad: float
    cv: float  # standard deviation / |mean|
    samples_used: int
    samples_left_out: int


@dataclass(frozen=True)
class StiffnessDesign:
    """Designed stiffness of every joint, in the force units of the trajectory."""

    sides: tuple[Side, ...]
    stiffness_nmm_per_rad: np.ndarray  # consistent (designed), mean per joint
    eq9_nmm_per_rad: np.ndarray  # eq. (9) as printed, mean per joint
    per_sample_nmm_per_rad: np.ndarray  # consistent, (N-1) × n, NaN where left out
    per_sample_eq9_nmm_per_rad: np.ndarray
    spread: tuple[JointSpread, ...]
    offset_nmm_per_rad: np.ndarray | None = None  # the weight's share, dQ/dq (mean), absolute
    per_sample_offset_nmm_per_rad: np.ndarray | None = None  # (N-1) × n, NaN where left out

    def offset(self) -> np.ndarray:
        """The weight's share of the stiffness per joint (zeros for a weightless finger)."""
        n = len(self.sides)
        return np.zeros(n) if self.offset_nmm_per_rad is None else self.offset_nmm_per_rad

    def per_sample_offset(self) -> np.ndarray:
        if self.per_sample_offset_nmm_per_rad is None:
            return np.zeros_like(self.per_sample_nmm_per_rad)
        return self.per_sample_offset_nmm_per_rad

    @property
    def routing(self) -> tuple[str, ...]:
        """``straight`` or ``switched`` per joint."""
        return tuple(side.label for side in self.sides)


def per_sample_stiffness(
    chain: Chain, angle_rad: np.ndarray, force_n: np.ndarray, sides: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample stiffness, consistent and eq. (9), (N-1) × n with NaN where a joint is still."""
    q = np.asarray(angle_rad, dtype=float)
    f = span_tensions_n(force_n, q, chain.turning_before_rad(sides), chain.friction_mu,
                        Branch.FLEXING)  # f0 for every joint without friction
    torque = f * chain.tendon_jacobian_mm(q, sides)  # f J(q)
    dq = np.diff(q, axis=0)
    df = np.diff(f, axis=0)
    moving = np.abs(dq) >= TOLERANCES.still_joint_rad
    safe_dq = np.where(moving, dq, 1.0)
    consistent = np.where(moving, np.diff(torque, axis=0) / safe_dq, np.nan)
    jac_k = chain.tendon_jacobian_mm(q[1:], sides)
    eq9 = np.where(moving, jac_k * df / safe_dq, np.nan)
    return consistent, eq9


def weight_stiffness(chain: Chain, angle_rad: np.ndarray) -> np.ndarray | None:
    """Per sample, the weight's share ``dQ_i / dq_i`` along the motion, (N-1) × n, NaN where a
    joint is still; None for a weightless finger (:mod:`.gravity`)."""
    if chain.gravity is None or chain.gravity.in_plane == 0:
        return None
    from .gravity import generalised_force

    q = np.asarray(angle_rad, dtype=float)
    force, _ = generalised_force(chain, chain.gravity, q, hessian=False)
    dq = np.diff(q, axis=0)
    moving = np.abs(dq) >= TOLERANCES.still_joint_rad
    return np.where(moving, np.diff(force, axis=0) / np.where(moving, dq, 1.0), np.nan)


def _spread(values: np.ndarray) -> tuple[JointSpread, ...]:
    out = []
    for column in values.T:
        used = column[np.isfinite(column)]
        mean = float(np.mean(used))
        out.append(JointSpread(
            min_nmm_per_rad=float(np.min(used)),
            max_nmm_per_rad=float(np.max(used)),
            cv=float(np.std(used) / abs(mean)) if mean != 0 else float("inf"),
            samples_used=int(used.size),
            samples_left_out=int(column.size - used.size),
        ))
    return tuple(out)


def stiffness_along(
    chain: Chain, angle_rad: np.ndarray, force_n: np.ndarray, sides: Sequence[int],
    stiffness_nmm_per_rad: np.ndarray | None = None,
) -> StiffnessDesign:
    """Eq. (9), its consistent form and Remark 2 along a motion with known routing.

    The designed value per joint is ``stiffness_nmm_per_rad`` when given (a
    finger that is known to make this motion, e.g. a fit's), otherwise the
    mean of the consistent per-sample values.
    """
    sides = tuple(Side(int(s)) for s in sides)
    consistent, eq9 = per_sample_stiffness(chain, angle_rad, force_n, np.array(sides))
    for i in np.flatnonzero(~np.any(np.isfinite(consistent), axis=0)):  # Remark 2 needs a motion
        raise SolveError("", "does not move along the finger's motion: its stiffness is "
                         "undetermined", joint=int(i) + 1)
    designed = (np.nanmean(consistent, axis=0) if stiffness_nmm_per_rad is None
                else np.array(stiffness_nmm_per_rad, dtype=float))
    weight = weight_stiffness(chain, angle_rad)
    return StiffnessDesign(
        sides=sides,
        stiffness_nmm_per_rad=designed,
        eq9_nmm_per_rad=np.nanmean(eq9, axis=0),
        per_sample_nmm_per_rad=consistent,
        per_sample_eq9_nmm_per_rad=eq9,
        spread=_spread(consistent),
        offset_nmm_per_rad=None if weight is None else np.nanmean(weight, axis=0),
        per_sample_offset_nmm_per_rad=weight,
    )


def design_stiffness(
    chain: Chain,
    angle_rad: np.ndarray,
    force_n: np.ndarray,
    routing: Sequence[Routing | str] | None = None,
) -> StiffnessDesign:
    """Stiffness and routing of every joint for a target joint trajectory (eq. 9, Remarks 2-3).

    ``routing`` gives per joint ``auto`` (sign of the solved stiffness decides,
    Remark 3), ``straight`` or ``switched``; ``None`` means all ``auto``.
    Raises :class:`SolveError` naming a joint that never moves, or one whose
    forced routing gives a negative stiffness.
    """
    q = chain.angles(angle_rad)
    n = chain.n_joints
    requested = tuple(Routing(r) for r in routing) if routing is not None else (Routing.AUTO,) * n
    if len(requested) != n:
        raise SolveError("", f"routing lists {len(requested)} joints for a chain of {n}")
    k_straight, _ = per_sample_stiffness(chain, q, force_n, np.ones(n))
    for i in range(n):
        if not np.any(np.isfinite(k_straight[:, i])):
            raise SolveError("", "does not move in the target trajectory: its stiffness is "
                             "undetermined", joint=i + 1)
    mean_straight = np.nanmean(k_straight, axis=0)
    sides = tuple(
        r.side if r.side is not None else (Side.STRAIGHT if mean_straight[i] > 0 else Side.SWITCHED)
        for i, r in enumerate(requested)
    )
    design = stiffness_along(chain, q, force_n, sides)
    k_mean = design.stiffness_nmm_per_rad
    for i in np.flatnonzero(k_mean <= 0):
        raise SolveError("", f"{sides[i].label} routing gives a negative stiffness "
                         f"({k_mean[i]:.4g} N·mm/rad); use the other routing or auto", joint=i + 1)
    return design

"""One calibration coupon's joint stiffness from hanging weights and lever angles (the elastica, :mod:`.elastica`).

A coupon (``fabgen calibrate coupons``) always carries its own loads: the
lever's weight at its centre of mass, the flexure tab inside the lever's
pocket, and half the free length's own weight lumped at its end (the
distributed weight of a 0.4-0.8 g flexure moves the result by well under
1 %; lumping half of it at the end is exact to first order). A reading adds
one hanging mass at an arm along the lever.

:func:`fit_coupon` finds ``k`` and an angle offset ``q0`` that minimise the
squared angle residuals ``q0 + q_elastica(k; loads) - q_measured`` over a
coupon's readings, with :func:`~fabgen.mechanics.lsq.solve_least_squares`
(SciPy's trf). The offset takes up what the angle reading cannot know: markers
stuck a little askew, a flexure printed slightly bent, the set a tab takes in
its pocket. Since the lever's weight acts in every reading, most of an error in
its stated mass goes into ``q0`` too (tested). ``k``'s standard error comes
from the Jacobian at the solution (``s^2 (J^T J)^-1``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .elastica import LeverLoads, angle_for_stiffness, stiffness_for_angle, weight_n
from .lsq import solve_least_squares

LOG_K_BOUNDS = (np.log(1e-3), np.log(1e6))
"""The stiffness range a fit searches, N·mm/rad."""
OFFSET_BOUND_RAD = 0.5
"""The largest angle offset a fit accepts (about 29 degrees)."""
_STEP = 1e-7  # forward difference in log k (the angles are solved to round-off)


@dataclass(frozen=True)
class CouponLoading:
    """The loads a coupon always carries, in its lever's frame (see :class:`~.elastica.LeverLoads`).

    Attributes:
        length_mm: The flexure's free length ``l``.
        own_mass_g: (J,) masses that always hang from the lever (lever, tab, half the free length).
        own_along_mm, own_across_mm: (J,) where each of them acts.
    """

    length_mm: float
    own_mass_g: tuple[float, ...]
    own_along_mm: tuple[float, ...]
    own_across_mm: tuple[float, ...]

    def loads(self, mass_g, arm_mm, across_mm=0.0) -> LeverLoads:
        """The coupon's own loads plus one hanging mass per reading (arrays of readings)."""
        mass = np.atleast_1d(np.asarray(mass_g, dtype=float))
        rows = mass.size
        own = np.broadcast_to(np.asarray(self.own_mass_g, dtype=float), (rows, len(self.own_mass_g)))
        along = np.broadcast_to(np.asarray(self.own_along_mm, dtype=float), own.shape)
        across = np.broadcast_to(np.asarray(self.own_across_mm, dtype=float), own.shape)
        arm = np.broadcast_to(np.asarray(arm_mm, dtype=float), (rows,))
        side = np.broadcast_to(np.asarray(across_mm, dtype=float), (rows,))
        return LeverLoads(force_n=weight_n(np.column_stack([own, mass])),
                          along_mm=np.column_stack([along, arm]),
                          across_mm=np.column_stack([across, side]))

    def angle_rad(self, stiffness_nmm_per_rad, mass_g, arm_mm, across_mm=0.0) -> np.ndarray:
        """The tip angle of each reading at stiffness ``k`` (no offset)."""
        return angle_for_stiffness(stiffness_nmm_per_rad, self.loads(mass_g, arm_mm, across_mm),
                                   self.length_mm)


@dataclass(frozen=True)
class CouponFit:
    """What the readings of one coupon say."""

    stiffness_nmm_per_rad: float
    stiffness_se_nmm_per_rad: float  # NaN when the readings leave no degree of freedom
    offset_rad: float
    residual_rad: tuple[float, ...]  # per reading: model - measured
    r2: float  # 1 - SS_res / SS_tot of the angles
    evaluations: int


def _start(coupon: CouponLoading, loads: LeverLoads, angle_rad, offset_rad) -> float:
    """log k from each reading's own inverse (offset as given, or 0), the median."""
    phi = np.asarray(angle_rad) - (0.0 if offset_rad is None else offset_rad)
    usable = (phi > 1e-3) & (phi < 1.5)
    if not usable.any():
        return float(np.log(10.0))
    chosen = LeverLoads(loads.force_n[usable], loads.along_mm[usable], loads.across_mm[usable])
    return float(np.log(np.median(stiffness_for_angle(phi[usable], chosen, coupon.length_mm))))


def fit_coupon(coupon: CouponLoading, mass_g, arm_mm, angle_rad,
               offset_rad: float | None = None, across_mm=0.0) -> CouponFit:
    """Fit ``k`` (and the angle offset, unless ``offset_rad`` is given) to a coupon's readings.

    Args:
        coupon: The coupon's own loads and free length.
        mass_g, arm_mm, angle_rad: One hanging mass, its arm along the lever
            (from the lever's face) and the measured tip angle, per reading.
        offset_rad: Hold the offset at this value (a one-parameter fit).
        across_mm: Each hanging mass's offset across the lever (its hole's).
    """
    mass, arm, angle = (np.asarray(x, dtype=float) for x in (mass_g, arm_mm, angle_rad))
    loads = coupon.loads(mass, arm, across_mm)
    free_offset = offset_rad is None

    def model(x: np.ndarray) -> np.ndarray:
        return angle_for_stiffness(np.exp(x[0]), loads, coupon.length_mm)

    def evaluate(x: np.ndarray):
        q0 = x[1] if free_offset else offset_rad
        centre = model(x)
        if not np.all(np.isfinite(centre)):
            return None, None
        step = np.zeros_like(x)
        step[0] = _STEP
        jac = [(model(x + step) - centre) / _STEP] + ([np.ones_like(centre)] if free_offset else [])
        return centre + q0 - angle, np.column_stack(jac)

    x0 = [_start(coupon, loads, angle, offset_rad)] + ([0.0] if free_offset else [])
    bounds = [LOG_K_BOUNDS] + ([(-OFFSET_BOUND_RAD, OFFSET_BOUND_RAD)] if free_offset else [])
    lower, upper = np.array(bounds).T
    result = solve_least_squares(evaluate, np.array(x0), lower, upper, max_evaluations=200)
    residual, jac = evaluate(result.x)
    if residual is None:
        raise ValueError("the readings bend the coupon past 90 degrees at every stiffness tried")
    k = float(np.exp(result.x[0]))
    dof = angle.size - result.x.size
    ss = float(residual @ residual)
    se = np.nan
    if dof > 0:
        covariance = ss / dof * np.linalg.pinv(jac.T @ jac)
        se = k * float(np.sqrt(max(covariance[0, 0], 0.0)))
    spread = float(np.sum((angle - angle.mean()) ** 2))
    return CouponFit(stiffness_nmm_per_rad=k, stiffness_se_nmm_per_rad=se,
                     offset_rad=float(result.x[1]) if free_offset else float(offset_rad),
                     residual_rad=tuple(float(r) for r in residual),
                     r2=1.0 - ss / spread if spread > 0 else float("nan"),
                     evaluations=result.evaluations)

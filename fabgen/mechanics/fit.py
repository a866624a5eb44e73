"""Design from a fingertip trajectory: the paper's method and a constant-stiffness fit.

The paper's method (Sec. II-A, Sec. III-B): inverse kinematics per sample of
the target fingertip path (:mod:`.ik`), then eq. (9) per sample and the mean per
joint, routing from the sign (Remark 3), as :func:`.stiffness.design_stiffness`
does. It is exact only if the path is one constant stiffness can produce *and*
the inverse kinematics of the redundant chain picks the joint motion the finger
really makes; the mean of eq. (9) over samples where a joint barely moves is
dominated by outliers (Remark 2).

The fit asks the forward model directly: one constant stiffness vector ``k``
and routing ``s`` whose forward statics (``k_i q_i = f J_i(q_i)``, eqs. 6, 3,
10-11, :func:`.statics.solve_joint_angles_rad`) put the fingertip on the target,
by least squares on

- ``points``: the fingertip error at the target's forces (plus the heading
  error times a length when ``phi_rad`` is given), or
- ``path``: the shape only: the signed distance from each predicted point to the
  target path (the target polyline refined by a Catmull-Rom spline, so that a
  point between two samples does not pay the chord's sagitta), plus the end
  point at the largest force (without it a stiff finger that barely leaves the
  rest pose would lie on every path). The forces only order the samples.

Jacobian, analytic: from ``k q = f J(q)``, ``dq_i / d log k_i = -q_i / (1 - f
J_i'(q_i) / k_i)``, times the fingertip Jacobian of :mod:`.ik`.

Parametrisation and the material's span (Remark 1: only ratios shape the
path). The refinement works with a gauge: ``v_i = log k_i^mat`` is boxed in
the material's ``[log k_min, log k_max]`` and ``a = log alpha`` is the force
factor, so the stiffness at the target's forces is ``exp(v_i - a)``. The box
keeps the ratio span inside ``k_max / k_min`` exactly; the flat gauge direction
is harmless to the damped steps. ``a`` is bounded so that every joint stays
stable (``k > 2 f dJ/dq``) and turns less than half a turn (``k > f h / pi``)
at the largest force. After the fit the vector is scaled so that the stiffest
joint sits at ``k_max`` and the force factor is reported.

Routing, in three stages:

1. *Signed compliance.* Every start is fitted in ``c_i = s_i / k_i``, which
   passes continuously through a rigid joint (``c = 0``) to the other routing, so
   the routing is found by the same least squares as the stiffness (no span
   constraint yet). Starts: the paper's design and routing, equal stiffness,
   then ``seed``-ed log-uniform random vectors, each scaled so that the linear
   model turns the finger as much as the inverse kinematics does.
2. *Span.* The best few distinct stage-1 fits are refined in the gauge
   parameters, with the routing their signs give.
3. *Flips.* If the best still misses the target (RMS above
   :data:`SETTLED_RMS_MM`), greedy single flips of free joints, warm-started,
   keep the flip that helps most, until none helps; then a final polish.

The local solver is a box-constrained Levenberg-Marquardt with geodesic
acceleration (:func:`_levenberg_marquardt`), in numpy: the problem is "sloppy"
(the singular values of ``d tip / d log k`` fall geometrically, about 10x per
combination on the reference finger) and its valleys are curved; plain
Gauss-Newton steps (``scipy.optimize.least_squares``, tried: trf, dogbox, lm)
crawl along them for hundreds of evaluations.

What the path determines. Sensitivity per joint is reported two ways:
``sensitivity_mm``, the RMS fingertip motion per unit change of ``log k_j`` with
the other joints fixed (does this joint's infill matter?), and
``identifiability_mm``, the same when all the other joints re-adjust to
compensate (can the path tell this stiffness apart?). On the reference finger
the second is 3 to 5 orders of magnitude below the first: a 1 % change of the
most identifiable joint can be compensated to 2e-4 mm RMS, of the distal ones to
below 1e-6 mm, and the objective has spurious local minima about 1e-6 mm deep. A
joint is *poorly determined* when a 1 % change, compensated, moves the tip by
less than :data:`IDENTIFY_RMS_MM` (1e-5 mm): even from an exact target its
stiffness cannot then be recovered to 1 %. At practical tolerances (0.01 mm)
no single ratio is pinned to 1 %; only a few combinations of them are
(``singular_values_mm``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import SolveError
from .ik import (
    IKResult,
    fingertip_pose,
    fingertip_pose_and_jacobian,
    joint_count,
    solve_ik,
)
from .statics import solve_joint_angles_rad
from .stiffness import ROUTING_OF, StiffnessDesign, design_stiffness
from .tendon import TendonModel, routed_jacobian_slope_mm

Match = Literal["points", "path"]

#: Table I: stiffness of the paper's flexure at 10 % and 100 % infill, N·mm/rad
TABLE_I_RANGE_NMM_PER_RAD = (4.693, 46.052)
#: warn when the best compromise's RMS error exceeds this fraction of the straight finger's
#: length (1.89 mm on the reference finger): the paper measured 3-5 mm mean error between model
#: and print for its best case (Sec. III-C, second synergy, a ~190 mm finger), so above ~1 % the
#: constant-stiffness compromise is itself a visible part of what the user will see
WARN_RMS_FRACTION_OF_LENGTH = 0.01
#: a joint is poorly determined when a 1 % change of its stiffness, with every other joint
#: re-adjusted to compensate (linearised), moves the fingertip by less than this RMS (mm):
#: 10x the depth of the objective's spurious local minima (module docstring)
IDENTIFY_RMS_MM = 1e-5
#: relative change of stiffness used to state identifiability (1 %)
IDENTIFY_STEP = 0.01
#: the final polish stops below this RMS (mm): an exact fit (``points``), or one as good as
#: the spline a ``path`` target is matched to (:func:`_densify`)
EXACT_RMS_MM, PATH_EXACT_RMS_MM = 1e-9, 1e-5
#: below this RMS (mm) no further start or routing flip is tried: a micron, two orders of
#: magnitude below what a printed finger repeats, so no routing change can matter
SETTLED_RMS_MM = 1e-3
#: refinement of the target polyline for ``match: path`` (Catmull-Rom points per segment)
PATH_DENSIFY = 8
#: a local fit stops when its cost fell by less than this fraction over this many iterations
STALL_DECREASE, STALL_ITER = 1e-6, 10
#: a signed compliance below this (rad per N·mm) counts as a rigid joint (stage 1 of the fit)
RIGID_COMPLIANCE = 1e-9
#: how many of the best (distinct) stage-1 fits are refined under the material's span
STARTS_REFINED = 3
#: iterations of each start, of each routing flip, and of the final polish of the best
EXPLORE_ITER, FLIP_ITER, POLISH_ITER = 40, 25, 400


@dataclass(frozen=True)
class TrackingError:
    """How far the forward model's fingertip is from the target, per sample and in summary.

    ``points``: ``error_mm[k] = |p_k - target_k|``. ``path``: ``error_mm[k]`` is the
    distance of predicted sample ``k`` to the target path (the spline through the
    target samples). ``rms_error_mm`` and ``max_error_mm`` summarise ``error_mm``;
    ``end_error_mm`` is the distance between the last predicted and target points
    in both modes (in ``path`` it is the fit's end-point term).
    """

    predicted_xy_mm: np.ndarray  # samples × 2
    angle_rad: np.ndarray  # samples × joints
    error_mm: np.ndarray  # samples
    rms_error_mm: float
    max_error_mm: float
    end_error_mm: float
    heading_error_rad: np.ndarray | None  # samples, points mode with phi only


@dataclass(frozen=True)
class FitProblem:
    """The inputs of a fit, kept so that a quantised design can be re-checked."""

    target_xy_mm: np.ndarray
    force_n: np.ndarray
    flexure_length_mm: np.ndarray  # per joint
    offset_mm: np.ndarray  # per joint
    link_length_mm: np.ndarray  # per joint
    model: TendonModel
    match: Match
    phi_rad: np.ndarray | None
    heading_weight_mm: float
    k_range_nmm_per_rad: tuple[float, float]


@dataclass(frozen=True)
class FitResult:
    """Constant stiffness and routing that best put the fingertip on the target.

    ``stiffness_nmm_per_rad`` is at the material scale (stiffest joint at the top of
    the range, Remark 1) and needs a tendon force of ``force_factor`` times the
    target's; ``fitted_nmm_per_rad`` is the same vector at the target's own forces.
    ``sensitivity_mm`` and ``identifiability_mm`` are RMS fingertip displacements (over
    the samples, at the fitted design) per unit change of ``log k_j``, with the other
    joints fixed and re-adjusted respectively (module docstring); ``poorly_determined``
    lists the joints whose 1 % change, compensated, moves the tip by less than
    :data:`IDENTIFY_RMS_MM`. Joint indices in ``poorly_determined`` and ``flipped``
    are 0-based.
    """

    sides: tuple[int, ...]  # +1 straight, -1 switched
    stiffness_nmm_per_rad: np.ndarray
    force_factor: float
    fitted_nmm_per_rad: np.ndarray
    tracking: TrackingError
    sensitivity: np.ndarray  # sensitivity_mm / its max
    sensitivity_mm: np.ndarray  # RMS tip motion per unit log k_j, other joints fixed
    identifiability_mm: np.ndarray  # RMS tip motion per unit log k_j, others compensating
    singular_values_mm: np.ndarray  # RMS tip motion per unit step along each principal combination
    poorly_determined: tuple[int, ...]
    span_limited: bool  # the ratio span sits at the material's k_max / k_min
    warning: str | None
    start_rms_mm: tuple[float, ...]  # each start's local optimum (diagnostic)
    flipped: tuple[int, ...]  # joints whose routing the search changed from the paper's
    problem: FitProblem

    @property
    def rms_error_mm(self) -> float:
        return self.tracking.rms_error_mm

    @property
    def max_error_mm(self) -> float:
        return self.tracking.max_error_mm

    @property
    def end_error_mm(self) -> float:
        return self.tracking.end_error_mm

    @property
    def routing(self) -> tuple[str, ...]:
        return tuple(ROUTING_OF[s] for s in self.sides)

    @property
    def ratios(self) -> np.ndarray:
        """Stiffness relative to the stiffest joint, the anchor of the material scale (Remark 1).

        The stiffest joint is often the least determined one (distal); compare ratios
        to a well-determined joint when checking them.
        """
        return self.stiffness_nmm_per_rad / np.max(self.stiffness_nmm_per_rad)


# --------------------------------------------------------------------------- inputs


def _per_joint(value, n: int, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,) or not np.all(np.isfinite(array)):
        raise SolveError("", f"{name} must be one value or {n} finite values")
    return array


def _target(target_xy_mm, force_n, phi_rad, minimum: int):
    target = np.asarray(target_xy_mm, dtype=float)
    force = np.asarray(force_n, dtype=float).reshape(-1)
    if target.ndim != 2 or target.shape[1] != 2:
        raise SolveError("", f"fingertip target must be samples × 2 (x, y), got shape {target.shape}")
    if force.shape != (target.shape[0],):
        raise SolveError("", f"{force.size} forces for {target.shape[0]} fingertip samples")
    if target.shape[0] < minimum:
        raise SolveError("", f"a fingertip trajectory needs at least {minimum} samples")
    if not (np.all(np.isfinite(target)) and np.all(np.isfinite(force))):
        raise SolveError("", "fingertip trajectory has non-finite values")
    if np.any(force < 0) or np.max(force) <= 0:
        raise SolveError("", "tendon forces must be >= 0 and not all zero")
    phi = None
    if phi_rad is not None:
        phi = np.asarray(phi_rad, dtype=float).reshape(-1)
        if phi.shape != force.shape or not np.all(np.isfinite(phi)):
            raise SolveError("", f"phi_rad must be {force.size} finite values")
    return target, force, phi


# --------------------------------------------------------------------------- forward model


def _equilibrium(k, sides, force, l, h, link, model, jacobian: bool = True):
    """Forward statics at the target forces: angles, tip, heading, and for the derivatives
    the fingertip Jacobian ``d tip / d q`` and the stability margin ``1 - f J'(q) / k``.

    From ``k q = f J(q)``: ``dq / d log k = -q / margin`` and, for the signed
    compliance ``c = s / k``, ``dq / dc = q / (c margin)`` (``f h`` at ``c -> 0``).
    """
    q = solve_joint_angles_rad(k, sides, force, l, h, model)
    if not jacobian:
        tip, heading = fingertip_pose(q, l, link)
        return q, tip, heading, None, None
    margin = 1.0 - force[:, None] * routed_jacobian_slope_mm(q, sides, l, h, model) / k
    tip, jac_q, heading = fingertip_pose_and_jacobian(q, l, link)
    return q, tip, heading, jac_q, margin


def _forward(log_k, sides, force, l, h, link, model):
    """Angles, tip, heading, ``d tip / d log k`` (samples × 2 × joints), ``d q / d log k``."""
    q, tip, heading, jac_q, margin = _equilibrium(np.exp(log_k), sides, force, l, h, link, model)
    dq = -q / margin
    return q, tip, heading, jac_q * dq[:, None, :], dq


def _densify(points: np.ndarray, factor: int = PATH_DENSIFY) -> np.ndarray:
    """The target polyline refined ``factor`` times by a uniform Catmull-Rom spline.

    Through every target point; the chord error of the raw polyline (its sagitta,
    ~ segment**2 * curvature / 8) would otherwise count as tracking error for a
    predicted point that falls between two target samples.
    """
    ext = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
    p0, p1, p2, p3 = (ext[i:i + len(points) - 1][:, None, :] for i in range(4))
    u = (np.arange(factor) / factor)[None, :, None]
    curve = 0.5 * (2 * p1 + (p2 - p0) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u**2
                   + (3 * p1 - p0 - 3 * p2 + p3) * u**3)
    return np.vstack([curve.reshape(-1, 2), points[-1:]])


def _to_polyline(points: np.ndarray, poly: np.ndarray):
    """Signed distance from each point to a (dense) polyline and d(distance)/d(point).

    The closest segment is searched next to the closest vertex (the polyline is
    dense, :func:`_densify`). The sign is the side of that segment (left of its
    direction is +); the gradient is the unit vector from the closest point, or
    the segment's normal where the point lies on the path.
    """
    gap2 = (points[:, None, 0] - poly[None, :, 0]) ** 2 + (points[:, None, 1] - poly[None, :, 1]) ** 2
    vertex = np.argmin(gap2, axis=1)
    last = poly.shape[0] - 2
    seg = np.stack([np.clip(vertex - 1, 0, last), np.clip(vertex, 0, last)], axis=1)  # M × 2
    a, d = poly[seg], poly[seg + 1] - poly[seg]  # M × 2 × 2
    len2 = np.sum(d * d, axis=2)
    safe = np.where(len2 > 0, len2, 1.0)
    rel = points[:, None, :] - a
    t = np.clip(np.sum(rel * d, axis=2) / safe, 0.0, 1.0)
    gap = rel - t[..., None] * d
    dist2 = np.sum(gap * gap, axis=2)
    pick = np.argmin(dist2, axis=1)
    rows = np.arange(points.shape[0])
    gap, dist, d, safe = gap[rows, pick], np.sqrt(dist2[rows, pick]), d[rows, pick], safe[rows, pick]
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.sqrt(safe)[:, None]
    sign = np.where(np.sum(gap * normal, axis=1) < 0, -1.0, 1.0)
    on_path = dist <= 1e-12
    grad = np.where(on_path[:, None], normal,
                    sign[:, None] * gap / np.where(on_path, 1.0, dist)[:, None])
    return sign * dist, grad


def _path_residual(pred, curve, end, dpred=None):
    """Signed distance of each predicted point to the target curve, then the end-point error.

    Returns the residual (N + 2) and, given ``dpred`` (N × 2 × m), its Jacobian.
    """
    dist, grad = _to_polyline(pred, curve)
    residual = np.concatenate([dist, pred[-1] - end])
    if dpred is None:
        return residual, None
    return residual, np.vstack([np.einsum("kc,kcm->km", grad, dpred), dpred[-1]])


def _errors(pred, q, heading, target, phi, match) -> TrackingError:
    if match == "path":
        error = np.abs(_to_polyline(pred, _densify(target))[0])
        heading_error = None
    else:
        error = np.linalg.norm(pred - target, axis=1)
        heading_error = None if phi is None else heading - phi
    return TrackingError(
        predicted_xy_mm=pred, angle_rad=q, error_mm=error,
        rms_error_mm=float(np.sqrt(np.mean(error**2))), max_error_mm=float(np.max(error)),
        end_error_mm=float(np.linalg.norm(pred[-1] - target[-1])), heading_error_rad=heading_error)


def tracking_error(
    stiffness_nmm_per_rad,
    sides,
    target_xy_mm,
    force_n,
    flexure_length_mm,
    offset_mm,
    link_length_mm,
    model: TendonModel = "exact",
    match: Match = "points",
    phi_rad=None,
) -> TrackingError:
    """Forward statics of a design against a fingertip target (the check of every design).

    Raises :class:`SolveError` when a joint has no stable equilibrium at a target force.
    """
    target, force, phi = _target(target_xy_mm, force_n, phi_rad, 2 if match == "path" else 1)
    k = np.asarray(stiffness_nmm_per_rad, dtype=float).reshape(-1)
    n = k.size
    s = np.asarray(sides, dtype=float).reshape(n)
    l = _per_joint(flexure_length_mm, n, "flexure_length_mm")
    h = _per_joint(offset_mm, n, "offset_mm")
    link = _per_joint(link_length_mm, n, "link_length_mm")
    q = solve_joint_angles_rad(k, s, force, l, h, model)
    tip, _, heading = fingertip_pose_and_jacobian(q, l, link)
    return _errors(tip, q, heading, target, phi, match)


def recheck(fit: FitResult, stiffness_nmm_per_rad, sides=None) -> TrackingError:
    """Errors of a fit after the caller quantised its stiffness (e.g. to the infill step).

    ``stiffness_nmm_per_rad`` is at the material scale of ``fit.stiffness_nmm_per_rad``
    (so the tendon force is ``fit.force_factor`` times the target's); ``sides`` default
    to the fit's routing.
    """
    p = fit.problem
    return tracking_error(
        stiffness_nmm_per_rad, fit.sides if sides is None else sides, p.target_xy_mm,
        p.force_n * fit.force_factor, p.flexure_length_mm, p.offset_mm, p.link_length_mm,
        p.model, p.match, p.phi_rad)


# --------------------------------------------------------------------------- paper's method


def paper_method(
    target_xy_mm,
    force_n,
    flexure_length_mm,
    offset_mm,
    link_length_mm,
    model: TendonModel = "exact",
    phi_rad=None,
    n_joints: int | None = None,
    routing=None,
) -> tuple[IKResult, StiffnessDesign]:
    """The paper's design from a fingertip path (Sec. II-A, III-B).

    Inverse kinematics per sample (damped least squares seeded from the previous
    sample, :func:`.ik.solve_ik`), then eq. (9) per sample and the mean per joint
    with routing from the sign (Remark 3), :func:`.stiffness.design_stiffness`.
    The stiffness is in the target's force units.
    """
    target, force, phi = _target(target_xy_mm, force_n, phi_rad, 2)
    n = joint_count(flexure_length_mm, offset_mm, link_length_mm, n_joints=n_joints)
    l = _per_joint(flexure_length_mm, n, "flexure_length_mm")
    h = _per_joint(offset_mm, n, "offset_mm")
    link = _per_joint(link_length_mm, n, "link_length_mm")
    ik = solve_ik(target, l, link, phi_rad=phi)
    return ik, design_stiffness(ik.angle_rad, force, l, h, model, routing)


# --------------------------------------------------------------------------- the fit


@dataclass(frozen=True)
class _Objective:
    """What a fit compares: the finger, the target forces and the target in its match."""

    force: np.ndarray
    l: np.ndarray
    h: np.ndarray
    link: np.ndarray
    model: TendonModel
    match: Match
    target: np.ndarray
    curve: np.ndarray | None  # densified target (path)
    phi: np.ndarray | None  # heading target (points with phi)
    weight_mm: float  # heading residual weight


def _residual(obj: _Objective, tip, heading, dtip=None, dphi=None):
    """Residual of the objective and, given the derivatives of tip and heading, its Jacobian."""
    if obj.match == "path":
        return _path_residual(tip, obj.curve, obj.target[-1], dtip)
    r = (tip - obj.target).ravel()
    jac = None if dtip is None else dtip.reshape(r.size, -1)
    if obj.phi is not None:
        r = np.concatenate([r, obj.weight_mm * (heading - obj.phi)])
        jac = None if jac is None else np.vstack([jac, obj.weight_mm * dphi])
    return r, jac


def _evaluate_gauge(obj: _Objective, sides, x, jacobian=True):
    """Residual in the gauge parameters ``x = (log k_mat, log alpha)``, routing fixed."""
    n = sides.size
    try:
        q, tip, heading, jac_q, margin = _equilibrium(
            np.exp(x[:n] - x[n]), sides, obj.force, obj.l, obj.h, obj.link, obj.model, jacobian)
    except SolveError:
        return None, None
    if not jacobian:
        return _residual(obj, tip, heading)[0], None
    dq = -q / margin
    r, jw = _residual(obj, tip, heading, jac_q * dq[:, None, :], dq)
    return r, np.hstack([jw, -jw.sum(axis=1, keepdims=True)])


def _evaluate_compliance(obj: _Objective, c, jacobian=True):
    """Residual in the signed compliance ``c_i = s_i / k_i`` (routing from its sign)."""
    sides = np.where(c < 0, -1.0, 1.0)
    moving = np.abs(c) > RIGID_COMPLIANCE
    try:
        q, tip, heading, jac_q, margin = _equilibrium(
            1.0 / np.where(moving, np.abs(c), RIGID_COMPLIANCE), sides, obj.force, obj.l, obj.h,
            obj.link, obj.model, jacobian)
    except SolveError:
        return None, None
    if not jacobian:
        return _residual(obj, tip, heading)[0], None
    dq = np.where(moving, q / (np.where(moving, c, 1.0) * margin), obj.force[:, None] * obj.h)
    return _residual(obj, tip, heading, jac_q * dq[:, None, :], dq)


def _max_tendon_slope_mm(l: np.ndarray, h: np.ndarray, model: TendonModel) -> np.ndarray:
    """Largest ``dT/du`` over ``0 <= u <= 2 pi`` per joint (the stability margin's scale)."""
    u = np.linspace(0.0, 2.0 * np.pi, 257)[:, None]
    return np.max(routed_jacobian_slope_mm(u, np.ones_like(l), l, h, model), axis=0)


def _signs(sides, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Requested routing per joint: (+1/-1 forced, 0 free) -> (sides, free mask)."""
    if sides is None:
        return np.ones(n), np.ones(n, dtype=bool)
    s = np.asarray(sides, dtype=float).reshape(-1)
    if s.shape != (n,) or not np.all(np.isin(s, (-1.0, 0.0, 1.0))):
        raise SolveError("", f"sides must be {n} values of +1 (straight), -1 (switched) or 0 (free)")
    return np.where(s == 0, 1.0, s), s == 0


def _identifiability(jac: np.ndarray) -> np.ndarray:
    """Per column: its norm orthogonal to the span of the other columns.

    That is ``1 / sqrt([(J^T J)^-1]_jj)``: the smallest residual a unit change of
    ``log k_j`` leaves when every other joint re-adjusts to compensate (linearised).
    """
    out = np.zeros(jac.shape[1])
    for j in range(jac.shape[1]):
        others = np.delete(jac, j, axis=1)
        column = jac[:, j]
        if others.shape[1]:
            coef, *_ = np.linalg.lstsq(others, column, rcond=None)
            column = column - others @ coef
        out[j] = np.linalg.norm(column)
    return out


def _levenberg_marquardt(evaluate, x0, lower, upper, max_iter: int, exact_cost: float):
    """Box-constrained Levenberg-Marquardt with geodesic acceleration; returns (x, cost).

    ``evaluate(x, jacobian=True)`` gives the residual and its Jacobian (``None`` when
    not asked for), or ``(None, None)`` where
    the model has no solution (the step is then refused and the damping raised).
    Marquardt's scaling keeps the largest ``diag(J^T J)`` seen so far; variables
    at a bound whose gradient pushes outward are held (active set); the
    acceleration term (second directional derivative of the residual, by one
    extra evaluation) is what lets the step follow the curved, nearly flat
    valleys of this problem (Transtrum & Sethna, "Improvements to the
    Levenberg-Marquardt algorithm for nonlinear least-squares minimization", 2012).
    """
    x = np.clip(x0, lower, upper)
    r, jac = evaluate(x)
    if r is None:
        return x, np.inf
    cost = float(r @ r)
    history = [cost]
    scale = np.zeros(x.size)
    lam, probe = 1e-3, 0.1
    for _ in range(max_iter):
        if cost <= exact_cost:
            break
        grad = jac.T @ r
        normal = jac.T @ jac
        scale = np.maximum(scale, np.diag(normal))
        held = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
        free = ~held
        if not np.any(free):
            break
        a = normal[np.ix_(free, free)]
        d = np.maximum(scale[free], 1e-12 * np.max(scale))
        accepted = False
        while lam < 1e16:
            try:
                m = a + lam * np.diag(d)
                dv = np.zeros(x.size)
                dv[free] = -np.linalg.solve(m, grad[free])
                step = dv
                r_probe, _ = evaluate(x + probe * dv, jacobian=False)
                if r_probe is not None:
                    rvv = (2.0 / probe) * ((r_probe - r) / probe - jac @ dv)
                    da = np.zeros(x.size)
                    da[free] = -np.linalg.solve(m, (jac.T @ rvv)[free])
                    if 2.0 * np.linalg.norm(da) <= 0.75 * np.linalg.norm(dv):
                        step = dv + 0.5 * da
            except np.linalg.LinAlgError:
                lam *= 4.0
                continue
            x_new = np.clip(x + step, lower, upper)
            r_new, jac_new = evaluate(x_new)
            if r_new is not None and float(r_new @ r_new) < cost:
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            break
        moved = float(np.max(np.abs(x_new - x)))
        x, r, jac, cost = x_new, r_new, jac_new, float(r_new @ r_new)
        history.append(cost)
        lam = max(lam / 3.0, 1e-12)
        stalled = len(history) > STALL_ITER and history[-1 - STALL_ITER] - cost <= STALL_DECREASE * cost
        if moved <= 1e-12 or stalled:
            break
    return x, cost


def fit_stiffness(
    target_xy_mm,
    force_n,
    flexure_length_mm,
    offset_mm,
    link_length_mm,
    model: TendonModel = "exact",
    match: Match = "points",
    phi_rad=None,
    k_range_nmm_per_rad: tuple[float, float] = TABLE_I_RANGE_NMM_PER_RAD,
    starts: int = 8,
    seed: int = 0,
    sides: Sequence[int] | None = None,
    n_joints: int | None = None,
    warn_rms_mm: float | None = None,
    heading_weight_mm: float | None = None,
) -> FitResult:
    """One constant stiffness vector and routing whose forward statics track the target.

    ``target_xy_mm`` (samples × 2) at tendon forces ``force_n`` (samples,); ``match``
    ``points`` (error at each force) or ``path`` (shape only, see the module
    docstring). ``phi_rad`` adds the fingertip heading to the ``points`` objective,
    weighted by ``heading_weight_mm`` (default the straight finger's length); in
    ``path`` mode it only steers the inverse kinematics of the first start.
    ``sides`` per joint: +1 straight, -1 switched (forced) or 0 (searched); ``None``
    searches all. ``starts`` local fits (the paper's design, equal stiffness, then
    ``seed``-ed random log-uniform vectors) in signed compliance choose the routing;
    the best is refined under the material's span, then single routing flips are
    tried. The result warns when the RMS error exceeds ``warn_rms_mm`` (default 1 %
    of the straight finger's length, :data:`WARN_RMS_FRACTION_OF_LENGTH`).
    Deterministic for a given ``seed``. Raises :class:`SolveError` for bad input.
    """
    target, force, phi = _target(target_xy_mm, force_n, phi_rad, 2)
    if match not in ("points", "path"):
        raise SolveError("", f"match must be points or path, got {match!r}")
    n = joint_count(flexure_length_mm, offset_mm, link_length_mm,
                    None if sides is None else np.asarray(sides), n_joints=n_joints)
    l = _per_joint(flexure_length_mm, n, "flexure_length_mm")
    h = _per_joint(offset_mm, n, "offset_mm")
    link = _per_joint(link_length_mm, n, "link_length_mm")
    k_lo, k_hi = (float(v) for v in k_range_nmm_per_rad)
    if not 0 < k_lo < k_hi:
        raise SolveError("", f"stiffness range must satisfy 0 < min < max, got {k_lo}, {k_hi}")
    if starts < 1:
        raise SolveError("", "starts must be >= 1")
    length_mm = float(np.sum(l + link))
    weight = length_mm if heading_weight_mm is None else float(heading_weight_mm)
    warn_rms = WARN_RMS_FRACTION_OF_LENGTH * length_mm if warn_rms_mm is None else warn_rms_mm
    samples = target.shape[0]
    f_max = float(np.max(force))
    log_lo, log_hi = np.log(k_lo), np.log(k_hi)
    span = log_hi - log_lo
    obj = _Objective(force=force, l=l, h=h, link=link, model=model, match=match, target=target,
                     curve=_densify(target) if match == "path" else None,
                     phi=phi if match == "points" else None, weight_mm=weight)
    exact_cost = (PATH_EXACT_RMS_MM if match == "path" else EXACT_RMS_MM) ** 2 * samples

    def rms_of(cost):
        return float(np.sqrt(cost / samples))

    # stiffness at the target force must exceed 2 f dJ/dq (stable) and f h / pi (< half a turn)
    k_floor = np.max(np.maximum(2.0 * f_max * _max_tendon_slope_mm(l, h, model), f_max * h / np.pi))
    a_max = log_lo - np.log(k_floor)
    lower = np.append(np.full(n, log_lo), a_max - 60.0)
    upper = np.append(np.full(n, log_hi), a_max)

    def gauge_fit(x0, s, max_iter):
        x, cost = _levenberg_marquardt(lambda x, jacobian=True: _evaluate_gauge(obj, s, x, jacobian),
                                       x0, lower, upper, max_iter, exact_cost)
        return rms_of(cost), x, s

    def gauge_start(log_k, s):
        """Fit ``log k`` into the material's span: of the windows that keep the stiffest joint,
        the softest, or clip least, the one whose start tracks best (stiffest at the top if
        that is stable)."""
        best_x, best_cost = None, np.inf
        for low in (np.max(log_k) - span, np.min(log_k),
                    0.5 * (np.max(log_k) + np.min(log_k)) - 0.5 * span):
            clipped = np.clip(log_k, low, low + span)
            a = min(log_hi - np.max(clipped), a_max)
            x = np.append(clipped + a, a)
            r, _ = _evaluate_gauge(obj, s, np.clip(x, lower, upper), jacobian=False)
            cost = np.inf if r is None else float(r @ r)
            if best_x is None or cost < best_cost:
                best_x, best_cost = x, cost
            if np.max(log_k) - np.min(log_k) <= span:
                break  # already inside: every window is the same
        return best_x

    # the paper's method: routing and the first start
    s0, free = _signs(sides, n)
    k_paper, total_turn = None, 1.0
    try:
        ik = solve_ik(target, l, link, phi_rad=phi)
        total_turn = max(float(np.sum(np.abs(ik.angle_rad[-1]))), 1e-3)
        routing = [("auto" if free[i] else ROUTING_OF[int(s0[i])]) for i in range(n)]
        design = design_stiffness(ik.angle_rad, force, l, h, model, routing)
        s0 = np.array(design.sides, dtype=float)
        k_paper = design.stiffness_nmm_per_rad
    except SolveError:
        pass  # a joint the IK does not move, or a forced routing it contradicts: other starts

    def bending_start(log_k_mat):
        """Stiffness at the target force that gives the linear model the IK's total turning."""
        a = np.log(total_turn) - np.log(np.sum(h * f_max * np.exp(-log_k_mat)))
        return log_k_mat - a

    rng = np.random.default_rng(seed)
    log_k_starts = [np.log(k_paper)] if k_paper is not None else []
    log_k_starts.append(bending_start(np.full(n, 0.5 * (log_lo + log_hi))))
    while len(log_k_starts) < starts:
        log_k_starts.append(bending_start(rng.uniform(log_lo, log_hi, n)))

    # stage 1, routing: signed compliance c = s / k, free to pass through rigid (c = 0)
    c_max = 1.0 / k_floor
    c_lower = np.where(free | (s0 < 0), -c_max, 0.0)
    c_upper = np.where(free | (s0 > 0), c_max, 0.0)
    stage1 = []
    for log_k in log_k_starts[:starts]:
        c0 = np.clip(s0 * np.exp(-log_k), c_lower, c_upper)
        c, cost = _levenberg_marquardt(lambda c, jacobian=True: _evaluate_compliance(obj, c, jacobian),
                                       c0, c_lower, c_upper, EXPLORE_ITER, exact_cost)
        stage1.append((rms_of(cost), c))
        if rms_of(cost) < SETTLED_RMS_MM:
            break

    # stage 2, span: the best few stage-1 fits, refined in log-stiffness inside the material range
    best = None
    tried = set()
    refined = []
    for _, c in sorted(stage1, key=lambda t: t[0]):
        if any(np.allclose(c, other, rtol=1e-6, atol=1e-9) for other in refined):
            continue
        refined.append(c)
        s = np.where(c < 0, -1.0, np.where(c > 0, 1.0, s0))
        tried.add(tuple(s))
        found = gauge_fit(gauge_start(-np.log(np.maximum(np.abs(c), RIGID_COMPLIANCE)), s), s,
                          EXPLORE_ITER)
        if best is None or found[0] < best[0]:
            best = found
        if len(refined) == STARTS_REFINED or best[0] < SETTLED_RMS_MM:
            break

    # stage 3, routing flips under the span: greedy single flips of free joints
    for _ in range(int(np.sum(free))):
        if best[0] < SETTLED_RMS_MM:
            break
        trials = []
        for j in np.flatnonzero(free):
            s = best[2].copy()
            s[j] = -s[j]
            if tuple(s) not in tried:
                tried.add(tuple(s))
                trials.append(gauge_fit(best[1], s, FLIP_ITER))
        if not trials or min(t[0] for t in trials) >= best[0]:
            break
        best = min(trials, key=lambda t: t[0])
    _, x_best, s_best = gauge_fit(best[1], best[2], POLISH_ITER)

    log_k = x_best[:n] - x_best[n]
    k_fit = np.exp(log_k)
    q, tip, heading, dtip, _ = _forward(log_k, s_best, force, l, h, link, model)
    tracking = _errors(tip, q, heading, target, obj.phi, match)

    jac = dtip.reshape(2 * samples, n) / np.sqrt(samples)  # RMS over samples
    sensitivity_mm = np.linalg.norm(jac, axis=0)
    identifiability_mm = _identifiability(jac)
    poorly = tuple(int(j) for j in np.flatnonzero(IDENTIFY_STEP * identifiability_mm
                                                   < IDENTIFY_RMS_MM))
    span_limited = bool(np.max(log_k) - np.min(log_k) >= span * (1.0 - 1e-9))

    factor = k_hi / float(np.max(k_fit))
    notes = []
    if tracking.rms_error_mm > warn_rms:
        notes.append(
            f"constant stiffness cannot follow this fingertip path: the best compromise misses it "
            f"by {tracking.rms_error_mm:.3g} mm RMS, {tracking.max_error_mm:.3g} mm at worst and "
            f"{tracking.end_error_mm:.3g} mm at the end (warning above {warn_rms:.3g} mm RMS)")
        if span_limited:
            notes.append(f"the stiffness ratios sit at the material's limit ({k_hi / k_lo:.3g}x)")
    return FitResult(
        sides=tuple(int(v) for v in s_best),
        stiffness_nmm_per_rad=factor * k_fit,
        force_factor=factor,
        fitted_nmm_per_rad=k_fit,
        tracking=tracking,
        sensitivity=sensitivity_mm / np.max(sensitivity_mm),
        sensitivity_mm=sensitivity_mm,
        identifiability_mm=identifiability_mm,
        singular_values_mm=np.linalg.svd(jac, compute_uv=False),
        poorly_determined=poorly,
        span_limited=span_limited,
        warning="; ".join(notes) if notes else None,
        start_rms_mm=tuple(r for r, _ in stage1),
        flipped=tuple(int(j) for j in np.flatnonzero(s_best != s0)),
        problem=FitProblem(
            target_xy_mm=target, force_n=force, flexure_length_mm=l, offset_mm=h,
            link_length_mm=link, model=model, match=match, phi_rad=phi,
            heading_weight_mm=weight, k_range_nmm_per_rad=(k_lo, k_hi)),
    )

"""Design from a fingertip trajectory: a constant-stiffness fit of the forward model.

The paper's method (:mod:`.paper`) inverts the kinematics first; the fit asks
the forward model directly: one constant stiffness vector ``k`` and routing
``s`` whose forward statics put the fingertip on the target, by least squares
(:mod:`.lsq`) on the residuals of :class:`.path.FingertipTarget` (``points``
or ``path``), in the parametrisations of :class:`.fitmodel.FitModel`.

The driver, :func:`fit_stiffness`, is a sequence of named steps that pass one
record, :class:`Candidate` (RMS, parameters, routing):

1. :func:`_starts`: the paper's design and routing, equal stiffness, then
   ``seed``-ed log-uniform random vectors, each scaled so that the linear
   model turns the finger as much as the inverse kinematics does.
2. :func:`_explore_routing`, *signed compliance*: every start is fitted in
   ``c_i = s_i / k_i``, which passes through a rigid joint to the other
   routing, so the routing is found by the same least squares as the
   stiffness (no span constraint yet).
3. :func:`_refine_span`: the best few distinct stage-2 fits, refined in the
   gauge parameters inside the material's span, with the routing their signs give.
4. :func:`_flip_routing`: if the best still misses the target (RMS above
   :data:`SETTLED_RMS_MM`), greedy single flips of free joints, warm-started,
   keep the flip that helps most, until none helps.
5. :func:`_polish` the best, and :func:`_result`: its motion, eq. (9) along
   it, the material's window of scales (Remark 1) and what the path determines.

The solver, measured (``bench/bench_fit.py --method M``, the three targets of
``tests/data``, 41 samples, 7 joints; median of 5 (3 for dogbox and lm) on a
2-core machine; ``ev`` counts forward-model evaluations; RMS in mm). The
hand-written Levenberg-Marquardt with geodesic acceleration is fabgen's
former solver (d262f86), run with the same starts and budgets:

=============  ===========================  ===========================  ==========================
points         (a) first synergy            (b) proximal switched        (c) log spiral
=============  ===========================  ===========================  ==========================
hand LM        0.048 s,   55 ev, 5.7e-10    0.152 s,  246 ev, 6.7e-7     0.818 s, 1373 ev, 3.08
scipy trf      0.169 s,  155 ev, 6.2e-10    0.092 s,  102 ev, 4.0e-13    0.597 s,  686 ev, 3.08
scipy dogbox   0.051 s,   34 ev, 4.0e-13    0.173 s,  186 ev, 4.0e-13    3.95 s,  4289 ev, 3.13
scipy lm       0.078 s,   64 ev, 3.9e-13    0.149 s,  199 ev, 6.7e-7     fails: ratios 9.97x > 9.81x
=============  ===========================  ===========================  ==========================

In path mode trf took 0.03 s (a, 4.2e-6 mm), 0.24 s (b, 8.0e-6 mm; the hand LM
0.17 s and 2.5e-4 mm with a wrong distal routing) and 0.97 s (c, 0.942 mm; hand
LM 1.11 s, the same). ``trf`` (``x_scale="jac"``, the caller's stopping rules,
:mod:`.lsq`) meets the targets (first synergy <= 0.3 s, spiral <= 1.5 s, the
exact paths to below 1e-9 mm, the spiral's 3.08 mm) and keeps the material range
as a real bound, so the fit uses it. ``dogbox`` is 6x too slow on the spiral;
``lm`` has no bounds and leaves the material's range. The budgets below are in
evaluations. (dogbox found a better path-mode spiral, 0.243 mm with routing
``+--++++``: the routing search is local, see issue 11.)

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

import numpy as np

from ..enums import Match, Routing, ScaleMode, Side
from ..errors import SolveError
from .chain import Chain
from .fitmodel import RIGID_COMPLIANCE, FitModel, sides_of
from .ik import solve_ik
from .lsq import solve_least_squares
from .path import FingertipTarget, TrackingError
from .scale import Scaling, ScaleWindow, material_window
from .stiffness import StiffnessDesign, design_stiffness, stiffness_along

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
#: below this RMS (mm) no further start or routing flip is tried: a micron, two orders of
#: magnitude below what a printed finger repeats, so no routing change can matter
SETTLED_RMS_MM = 1e-3
#: a local fit stops when its cost fell by less than this fraction over this many iterations
STALL_DECREASE, STALL_ITER = 1e-6, 10
#: how many of the best (distinct) stage-2 fits are refined under the material's span
STARTS_REFINED = 3
#: evaluations of each start, of each routing flip, and of the final polish of the best
EXPLORE_EVALUATIONS, FLIP_EVALUATIONS, POLISH_EVALUATIONS = 160, 100, 1600


@dataclass(frozen=True, eq=False)
class Candidate:
    """One local fit: its RMS error (mm), its parameters and its routing.

    ``parameters`` are the signed compliance ``c`` after :func:`_explore_routing`, and
    the gauge parameters ``(log k_mat, log alpha)`` from :func:`_refine_span` on.
    """

    rms_mm: float
    parameters: np.ndarray
    sides: tuple[Side, ...]


@dataclass(frozen=True, eq=False)
class FitResult:
    """Constant stiffness and routing that best put the fingertip on the target.

    ``fitted_nmm_per_rad`` is the stiffness at the target's own forces; ``window``
    the material's scale factors for it (Remark 1), and ``stiffness_nmm_per_rad``
    the vector at the material scale (the largest factor), which needs a tendon
    force of ``force_factor`` times the target's. ``design`` is eq. (9) and
    Remark 2 along the fitted finger's own motion (its designed value is the fit's).
    ``sensitivity_mm`` and ``identifiability_mm`` are RMS fingertip displacements
    (over the samples, at the fitted design) per unit change of ``log k_j``, with
    the other joints fixed and re-adjusted respectively (module docstring);
    ``poorly_determined`` lists the joints whose 1 % change, compensated, moves the
    tip by less than :data:`IDENTIFY_RMS_MM`. Joint indices in
    ``poorly_determined`` and ``flipped`` are 0-based.
    """

    sides: tuple[Side, ...]
    fitted_nmm_per_rad: np.ndarray
    window: ScaleWindow
    design: StiffnessDesign
    tracking: TrackingError
    sensitivity: np.ndarray  # sensitivity_mm / its max
    sensitivity_mm: np.ndarray  # RMS tip motion per unit log k_j, other joints fixed
    identifiability_mm: np.ndarray  # RMS tip motion per unit log k_j, others compensating
    singular_values_mm: np.ndarray  # RMS tip motion per unit step along each principal combination
    poorly_determined: tuple[int, ...]
    span_limited: bool  # the ratio span sits at the material's k_max / k_min
    warning: str | None
    flipped: tuple[int, ...]  # joints whose routing the search changed from the paper's

    @property
    def scaling(self) -> Scaling:
        """The material scale: the stiffest joint (relative to its range) at its top."""
        return self.window.scaling(ScaleMode.FIT_MATERIAL)

    @property
    def stiffness_nmm_per_rad(self) -> np.ndarray:
        return self.scaling.stiffness_nmm_per_rad

    @property
    def force_factor(self) -> float:
        return self.scaling.factor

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
        return tuple(side.label for side in self.sides)

    @property
    def ratios(self) -> np.ndarray:
        """Stiffness relative to the stiffest joint, the anchor of the material scale (Remark 1).

        The stiffest joint is often the least determined one (distal); compare ratios
        to a well-determined joint when checking them.
        """
        return self.fitted_nmm_per_rad / np.max(self.fitted_nmm_per_rad)


# --------------------------------------------------------------------------- the steps


def _gauge_fit(model: FitModel, x0: np.ndarray, sides: tuple[Side, ...],
               max_evaluations: int) -> Candidate:
    """A local fit in the gauge parameters with the routing fixed."""
    s = np.array(sides, dtype=float)
    result = solve_least_squares(lambda x: model.gauge(s, x), x0, *model.gauge_bounds(),
                                 max_evaluations, model.exact_cost, STALL_ITER, STALL_DECREASE)
    return Candidate(model.rms_mm(result.cost), result.x, sides)


def _requested(routing, n: int) -> tuple[np.ndarray, tuple[Routing, ...]]:
    """The requested routing per joint and the mask of the free (``auto``) joints."""
    try:
        requested = tuple(Routing(r) for r in routing) if routing is not None else (Routing.AUTO,) * n
    except ValueError:
        requested = ()
    if len(requested) != n:
        raise SolveError("", f"routing must be {n} values of {', '.join(Routing.values())}")
    return np.array([r is Routing.AUTO for r in requested]), requested


def _starts(model: FitModel, routing: tuple[Routing, ...], starts: int, seed: int):
    """The paper's routing (the default of free joints) and the start log-stiffnesses."""
    target, chain = model.target, model.chain
    sides, log_k, total_turn = np.array([float(r.side or 1) for r in routing]), [], 1.0
    try:
        ik = solve_ik(chain, target.xy_mm, phi_rad=target.phi_rad)
        total_turn = max(float(np.sum(np.abs(ik.angle_rad[-1]))), 1e-3)
        paper = design_stiffness(chain, ik.angle_rad, target.force_n, routing)
        sides = np.array(paper.sides, dtype=float)
        log_k.append(np.log(paper.stiffness_nmm_per_rad))
    except SolveError:
        pass  # a joint the IK does not move, or a forced routing it contradicts: other starts
    rng = np.random.default_rng(seed)
    log_k.append(model.bending_start(np.full(model.n, 0.5 * (model.log_lo + model.log_hi)),
                                     total_turn))
    while len(log_k) < starts:
        log_k.append(model.bending_start(rng.uniform(model.log_lo, model.log_hi, model.n),
                                         total_turn))
    return sides, log_k[:starts]


def _explore_routing(model: FitModel, starts, sides0: np.ndarray, free: np.ndarray):
    """Step 2: each start fitted in signed compliance, until one settles."""
    lower, upper = model.compliance_bounds(sides0, free)
    explored = []
    for log_k in starts:
        c0 = np.clip(sides0 * np.exp(-log_k), lower, upper)
        result = solve_least_squares(model.compliance, c0, lower, upper, EXPLORE_EVALUATIONS,
                                     model.exact_cost, STALL_ITER, STALL_DECREASE)
        explored.append(Candidate(model.rms_mm(result.cost), result.x,
                                  sides_of(result.x, sides0)))
        if explored[-1].rms_mm < SETTLED_RMS_MM:
            break
    return explored


def _refine_span(model: FitModel, explored) -> tuple[Candidate, set]:
    """Step 3: the best distinct explored fits, refined in the gauge inside the material's span."""
    best, tried, refined = None, set(), []
    for found in sorted(explored, key=lambda candidate: candidate.rms_mm):
        c = found.parameters
        if any(np.allclose(c, other, rtol=1e-6, atol=1e-9) for other in refined):
            continue
        refined.append(c)
        tried.add(found.sides)
        log_k = -np.log(np.maximum(np.abs(c), RIGID_COMPLIANCE))
        fit = _gauge_fit(model, model.gauge_start(log_k, np.array(found.sides, dtype=float)),
                         found.sides, EXPLORE_EVALUATIONS)
        if best is None or fit.rms_mm < best.rms_mm:
            best = fit
        if len(refined) == STARTS_REFINED or best.rms_mm < SETTLED_RMS_MM:
            break
    return best, tried


def _flip_routing(model: FitModel, best: Candidate, free: np.ndarray, tried: set) -> Candidate:
    """Step 4: greedy single routing flips of free joints while the best misses the target."""
    for _ in range(int(np.sum(free))):
        if best.rms_mm < SETTLED_RMS_MM:
            break
        trials = []
        for j in np.flatnonzero(free):
            sides = tuple(Side(-s) if i == j else s for i, s in enumerate(best.sides))
            if sides not in tried:
                tried.add(sides)
                trials.append(_gauge_fit(model, best.parameters, sides, FLIP_EVALUATIONS))
        if not trials or min(t.rms_mm for t in trials) >= best.rms_mm:
            break
        best = min(trials, key=lambda t: t.rms_mm)
    return best


def _polish(model: FitModel, best: Candidate) -> Candidate:
    """Step 5: the best, fitted on to the target (or to a stall)."""
    return _gauge_fit(model, best.parameters, best.sides, POLISH_EVALUATIONS)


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


def _warning(tracking: TrackingError, span_limited: bool, warn_rms: float, span_x: float):
    if tracking.rms_error_mm <= warn_rms:
        return None
    notes = [
        f"constant stiffness cannot follow this fingertip path: the best compromise misses it "
        f"by {tracking.rms_error_mm:.3g} mm RMS, {tracking.max_error_mm:.3g} mm at worst and "
        f"{tracking.end_error_mm:.3g} mm at the end (warning above {warn_rms:.3g} mm RMS)"]
    if span_limited:
        notes.append(f"the stiffness ratios sit at the material's limit ({span_x:.3g}x)")
    return "; ".join(notes)


def _result(model: FitModel, best: Candidate, sides0: np.ndarray, k_range, warn_rms: float):
    """Step 5: the fitted finger's motion, eq. (9) along it, its scale window and diagnostics."""
    target, sides = model.target, np.array(best.sides, dtype=float)
    log_k = best.parameters[:-1] - best.parameters[-1]
    k_fit = np.exp(log_k)
    q, tip, heading, dtip = model.forward(log_k, sides)
    tracking = target.errors(tip, q, heading)
    jac = dtip.reshape(2 * target.samples, model.n) / np.sqrt(target.samples)  # RMS over samples
    sensitivity_mm = np.linalg.norm(jac, axis=0)
    identifiability_mm = _identifiability(jac)
    span_limited = bool(np.max(log_k) - np.min(log_k) >= model.span * (1.0 - 1e-9))
    return FitResult(
        sides=best.sides,
        fitted_nmm_per_rad=k_fit,
        window=material_window(k_fit, float(target.force_n[-1]), *k_range),
        design=stiffness_along(model.chain, q, target.force_n, best.sides, k_fit),
        tracking=tracking,
        sensitivity=sensitivity_mm / np.max(sensitivity_mm),
        sensitivity_mm=sensitivity_mm,
        identifiability_mm=identifiability_mm,
        singular_values_mm=np.linalg.svd(jac, compute_uv=False),
        poorly_determined=tuple(int(j) for j in np.flatnonzero(
            IDENTIFY_STEP * identifiability_mm < IDENTIFY_RMS_MM)),
        span_limited=span_limited,
        warning=_warning(tracking, span_limited, warn_rms, float(np.exp(model.span))),
        flipped=tuple(int(j) for j in np.flatnonzero(sides != sides0)),
    )


# --------------------------------------------------------------------------- the driver


def fit_stiffness(
    chain: Chain,
    target_xy_mm,
    force_n,
    match: Match | str = Match.POINTS,
    phi_rad=None,
    k_range_nmm_per_rad=TABLE_I_RANGE_NMM_PER_RAD,
    starts: int = 8,
    seed: int = 0,
    routing: Sequence[Routing | str] | None = None,
    warn_rms_mm: float | None = None,
    heading_weight_mm: float | None = None,
) -> FitResult:
    """One constant stiffness vector and routing whose forward statics track the target.

    ``target_xy_mm`` (samples × 2) at tendon forces ``force_n`` (samples,); ``match``
    ``points`` (error at each force) or ``path`` (shape only, :mod:`.path`).
    ``phi_rad`` adds the fingertip heading to the ``points`` objective, weighted by
    ``heading_weight_mm`` (default the straight finger's length); in ``path`` mode
    it only steers the inverse kinematics of the first start.
    ``k_range_nmm_per_rad`` is the material's (min, max), one for all joints or per
    joint: the fit keeps the ratios inside the range every joint shares, and the
    result's window is per joint. ``routing`` per joint: ``straight`` or
    ``switched`` (forced) or ``auto`` (searched); ``None`` searches all. The result
    warns when the RMS error exceeds ``warn_rms_mm`` (default 1 % of the straight
    finger's length, :data:`WARN_RMS_FRACTION_OF_LENGTH`). Deterministic for a given
    ``seed``. Raises :class:`SolveError` for bad input.
    """
    weight = chain.length_mm if heading_weight_mm is None else float(heading_weight_mm)
    target = FingertipTarget.of(target_xy_mm, force_n, match, phi_rad, weight, minimum_samples=2)
    k_lo, k_hi = (np.broadcast_to(np.asarray(v, dtype=float), (chain.n_joints,))
                  for v in k_range_nmm_per_rad)
    common_lo, common_hi = float(np.max(k_lo)), float(np.min(k_hi))
    if not 0 < common_lo < common_hi:
        raise SolveError("", "stiffness range must satisfy 0 < min < max, got "
                         f"{common_lo:g}, {common_hi:g}")
    if starts < 1:
        raise SolveError("", "starts must be >= 1")
    free, requested = _requested(routing, chain.n_joints)
    warn_rms = WARN_RMS_FRACTION_OF_LENGTH * chain.length_mm if warn_rms_mm is None else warn_rms_mm

    model = FitModel.of(chain, target, common_lo, common_hi)
    paper_sides, log_k_starts = _starts(model, requested, starts, seed)
    explored = _explore_routing(model, log_k_starts, paper_sides, free)
    best, tried = _refine_span(model, explored)
    best = _polish(model, _flip_routing(model, best, free, tried))
    return _result(model, best, paper_sides, (k_lo, k_hi), warn_rms)

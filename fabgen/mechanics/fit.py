"""Design from a fingertip trajectory: a constant-stiffness fit of the forward model.

The paper's method (:mod:`.paper`) inverts the kinematics first; the fit asks
the forward model directly: one constant stiffness vector ``k`` and routing
``s`` whose forward statics put the fingertip on the target, by least squares
(:mod:`.lsq`) on the residuals of :class:`.path.FingertipTarget` (``points``
or ``path``), in the parametrisations of :class:`.fitmodel.FitModel`.

The driver, :func:`fit_stiffness`, is a sequence of named steps that pass one
record, :class:`Candidate` (RMS, parameters, routing):

1. :func:`_starts`: the paper's design and routing, and equal stiffness, each
   scaled so that the linear model turns the finger as much as the inverse
   kinematics does.
2. :func:`_global_routing`: the global search of :mod:`.routing`: those starts and
   ``seed``-ed random ones fitted at once in *signed compliance* (``c_i = s_i /
   k_i``, which passes through a rigid joint to the other routing, the material's
   span not yet imposed), then the best routings they reach refined inside the
   material's bounds from their own basins. The best is the design; the best of the
   other routings is the runner-up (:class:`RunnerUp`), and a warning says so when it
   tracks the path within :data:`ROUTING_WARN_FACTOR` of the design (the path does
   not determine the routing).
3. :func:`_polish` the best with SciPy's trf on the whole target, and
   :func:`_result`: its motion, eq. (9) along it, the material's window of scales
   (Remark 1) and what the path determines.

With the finger's weight (``chain.gravity``) the steps after the relaxed search fit the
physical finger, in the gauge (:class:`.fitmodel.FitModel`), and the result's scale is
the fit's own: the weight does not scale with the tendon force (Remark 1 no longer
holds), so its window of scales is the one factor the fit found.

The bounds (:class:`.fitmodel.FitModel`): with ``max_force_n`` (``scale:
fixed-force``) every joint's own material range at that force, so that the
scale step never refuses a design the fit returns when a feasible one exists;
without it (``fit-material``) the ratio span the joints share.

The solvers. The final polish is ``scipy.optimize.least_squares(method="trf",
x_scale="jac")`` with the caller's stopping rules (:mod:`.lsq`): issue 8 measured it
against SciPy's dogbox and lm and fabgen's former hand-written Levenberg-Marquardt
(dogbox was 6x slower on the spiral; lm has no bounds and left the material's range).
The search runs many independent fits at once, which one SciPy call cannot: the
batched projected Levenberg-Marquardt of :func:`.lsq.solve_batched`. Measured
figures of the whole fit are in ``bench/bench_fit.py`` and the README.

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

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..enums import Match, Routing, ScaleMode, Side
from ..errors import SolveError
from .chain import Chain
from .fitmodel import FitModel
from .ik import solve_ik
from .lsq import solve_least_squares
from .path import FingertipTarget, TrackingError
from .routing import candidates, refine, relaxed_minima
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
#: a local fit stops when its cost fell by less than this fraction over this many iterations
STALL_DECREASE, STALL_ITER = 1e-6, 10
#: the final polish's stall: the cost falls by 0.1 % (the RMS by 0.05 %) over STALL_ITER
#: iterations; an exact target stops at EXACT_RMS_MM long before (its convergence is fast)
POLISH_STALL = 1e-3
#: evaluations of the final polish of the best
POLISH_EVALUATIONS = 1600
#: warn that the path does not determine the routing when the runner-up's RMS is at most this
#: factor times the best's, or than ROUTING_WARN_FLOOR_MM: a hundredth of a millimetre is far
#: below what a printed finger repeats, so two designs below it are equally good
ROUTING_WARN_FACTOR, ROUTING_WARN_FLOOR_MM = 2.0, 0.01


@dataclass(frozen=True, eq=False)
class Candidate:
    """One local fit: its RMS error (mm), its gauge parameters (:class:`.fitmodel.FitModel`)
    and its routing."""

    rms_mm: float
    parameters: np.ndarray
    sides: tuple[Side, ...]


@dataclass(frozen=True, eq=False)
class RunnerUp:
    """The best design whose routing differs from the fit's: its routing, RMS and stiffness."""

    sides: tuple[Side, ...]
    rms_error_mm: float
    fitted_nmm_per_rad: np.ndarray  # at the target's forces

    @property
    def routing(self) -> tuple[str, ...]:
        return tuple(side.label for side in self.sides)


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
    runner_up: RunnerUp | None = None  # the best other routing (None: none was fitted)
    routing_warning: str | None = None  # the runner-up tracks the path about as well
    routings_searched: int = 0  # distinct routings refined inside the material's bounds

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
               max_evaluations: int, stall: float = STALL_DECREASE) -> Candidate:
    """A local fit in the gauge parameters with the routing fixed."""
    s = np.array(sides, dtype=float)
    result = solve_least_squares(lambda x: model.gauge(s, x), x0, *model.gauge_bounds(),
                                 max_evaluations, model.exact_cost, STALL_ITER, stall)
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
    return sides, log_k[:starts], total_turn


def _global_routing(model: FitModel, starts, total_turn: float, sides0: np.ndarray,
                    free: np.ndarray, seed: int):
    """Step 2: the global search of :mod:`.routing`. Returns the best candidate, the best with
    another routing (or None) and the number of routings refined."""
    relaxed = relaxed_minima(model.weightless(), sides0, free, starts[:2], total_turn, seed)
    routings, routing_starts = candidates(model, relaxed, free)
    refined = refine(model, routings, routing_starts)
    found = [Candidate(float(rms), x, tuple(Side(int(v)) for v in routing))
             for routing, x, rms in zip(refined.routings, refined.x, refined.rms_mm)]
    return found[0], (found[1] if len(found) > 1 else None), routings.shape[0]


def _routing_warning(best: Candidate, runner: Candidate | None) -> str | None:
    if runner is None or runner.rms_mm > ROUTING_WARN_FACTOR * max(best.rms_mm, ROUTING_WARN_FLOOR_MM):
        return None
    text = lambda c: "".join("+" if s > 0 else "-" for s in c.sides)  # noqa: E731
    return (f"the path does not determine the routing: {text(runner)} (+ straight, - switched) "
            f"tracks it to {runner.rms_mm:.3g} mm RMS, against {best.rms_mm:.3g} mm for the "
            f"chosen {text(best)}")


def _polish(model: FitModel, best: Candidate) -> Candidate:
    """Step 3: the best, fitted on to the target (or until its cost falls by less than
    :data:`POLISH_STALL` over :data:`STALL_ITER` iterations)."""
    return _gauge_fit(model, best.parameters, best.sides, POLISH_EVALUATIONS, POLISH_STALL)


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


def _result(model: FitModel, best: Candidate, sides0: np.ndarray, k_range, warn_rms: float,
            runner: Candidate | None = None, searched: int = 0):
    """Step 5: the fitted finger's motion, eq. (9) along it, its scale window and diagnostics."""
    target, sides = model.target, np.array(best.sides, dtype=float)
    k_fit = model.stiffness_of(best.parameters)
    log_k = np.log(k_fit)
    alpha = float(model.force_factor(best.parameters))
    q, tip, heading, dtip = model.forward(log_k, sides, alpha)
    tracking = target.errors(tip, q, heading)
    window = material_window(k_fit, float(target.force_n[-1]), *k_range)
    if model.weighted:  # the weight fixes the scale: the fit's own (module docstring)
        window = dataclasses.replace(window, lowest=np.full(model.n, alpha),
                                     highest=np.full(model.n, alpha))
    jac = dtip.reshape(2 * target.samples, model.n) / np.sqrt(target.samples)  # RMS over samples
    sensitivity_mm = np.linalg.norm(jac, axis=0)
    identifiability_mm = _identifiability(jac)
    span_limited = bool(np.max(log_k) - np.min(log_k) >= model.span * (1.0 - 1e-9))
    return FitResult(
        sides=best.sides,
        fitted_nmm_per_rad=k_fit,
        window=window,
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
        runner_up=None if runner is None else RunnerUp(
            sides=runner.sides, rms_error_mm=float(runner.rms_mm),
            fitted_nmm_per_rad=model.stiffness_of(runner.parameters)),
        routing_warning=_routing_warning(best, runner),
        routings_searched=searched,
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
    max_force_n: float | None = None,
) -> FitResult:
    """One constant stiffness vector and routing whose forward statics track the target.

    ``target_xy_mm`` (samples × 2) at tendon forces ``force_n`` (samples,); ``match``
    ``points`` (error at each force) or ``path`` (shape only, :mod:`.path`).
    ``phi_rad`` adds the fingertip heading to the ``points`` objective, weighted by
    ``heading_weight_mm`` (default the straight finger's length); in ``path`` mode
    it only steers the inverse kinematics of the first start.
    ``k_range_nmm_per_rad`` is the material's (min, max), one for all joints or per
    joint. Without ``max_force_n`` the fit keeps the ratios inside the range every
    joint shares (``scale: fit-material``); with it, the forces are scaled so that the
    last is ``max_force_n`` and every joint keeps inside its own range there
    (``scale: fixed-force``). The result's window is per joint. ``routing`` per joint:
    ``straight`` or ``switched`` (forced) or ``auto`` (searched); ``None`` searches
    all. The result warns when the RMS error exceeds ``warn_rms_mm`` (default 1 % of
    the straight finger's length, :data:`WARN_RMS_FRACTION_OF_LENGTH`). Deterministic
    for a given ``seed``. Raises :class:`SolveError` for bad input.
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

    model = FitModel.of(chain, target, k_lo, k_hi, max_force_n)
    paper_sides, log_k_starts, total_turn = _starts(model, requested, starts, seed)
    best, runner, searched = _global_routing(model, log_k_starts, total_turn, paper_sides, free, seed)
    return _result(model, _polish(model, best), paper_sides, (k_lo, k_hi), warn_rms, runner,
                   searched)

"""Bounded nonlinear least squares for the stiffness fit: SciPy's trust-region reflective solver.

:func:`solve_least_squares` minimises ``|r(x)|**2`` inside the box
``lower <= x <= upper`` with ``scipy.optimize.least_squares(method="trf",
x_scale="jac")``, imported here, when a fit runs: ``scipy.optimize`` costs
0.38 s to import (fastest of 11 fresh processes, over numpy's 0.15 s), and a
build from a joint trajectory never needs it.
The box is a real bound: the fit's material range (:mod:`.fit`).

The model may have no solution at some ``x`` (a joint that would snap):
``evaluate`` then returns ``(None, None)``; the solver sees a non-finite
residual there and shrinks its trust region, and a start without a solution
is returned as it is with an infinite cost. Two stopping rules are the
caller's, checked after every iteration: the cost reaches ``exact_cost`` (the
target is met: going on only polishes round-off), or it fell by less than
``stall_decrease`` of itself over ``stall_iter`` iterations.

Why these settings (measured, the figures are in :mod:`.fit`'s docstring):
``trf`` with Jacobian scaling meets the fit's speed and accuracy targets;
``dogbox`` took 4289 evaluations (4 s) on the log spiral; ``lm`` has no
bounds. Without the stall rule the log spiral's fit took 1.0 s instead of 0.5 s
(trf polishes starts that cannot settle). The stopping rules use
``least_squares``'s ``callback`` (SciPy >= 1.16).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: the solver's own tolerances on the step, the cost and the gradient (scaled): tight, so
#: that the caller's stopping rules decide
SOLVER_TOLERANCE = 1e-12

Evaluate = Callable[[np.ndarray], tuple[np.ndarray | None, np.ndarray | None]]


@dataclass(frozen=True)
class LeastSquaresResult:
    """Where the solver stopped."""

    x: np.ndarray
    cost: float  # r @ r at x; inf when the start has no solution
    evaluations: int  # calls of evaluate


class _Counted:
    """``evaluate`` with a count and a one-entry cache, so that the solver's ``jac(x)`` right
    after ``fun(x)`` costs nothing (both come from one evaluation)."""

    def __init__(self, evaluate: Evaluate) -> None:
        self.evaluate, self.calls, self.size = evaluate, 0, 0
        self.key: bytes | None = None
        self.value: tuple[np.ndarray | None, np.ndarray | None] = (None, None)

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        key = x.tobytes()
        if key != self.key:
            self.calls += 1
            r, jac = self.evaluate(x)
            if r is not None:
                self.size = r.size
            elif self.size:  # no solution here: a non-finite residual makes trf step back
                r, jac = np.full(self.size, np.inf), np.zeros((self.size, x.size))
            self.key, self.value = key, (r, jac)
        return self.value


def solve_least_squares(
    evaluate: Evaluate,
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_evaluations: int,
    exact_cost: float = 0.0,
    stall_iter: int = 10,
    stall_decrease: float = 1e-6,
) -> LeastSquaresResult:
    """Minimise ``|r(x)|**2`` for ``lower <= x <= upper`` (every ``lower < upper``) from ``x0``.

    ``evaluate(x)`` returns the residual and its Jacobian, or ``(None, None)``
    where the model has no solution. Stops at ``max_evaluations``, when the cost
    is at most ``exact_cost``, or when it fell by at most ``stall_decrease`` of
    itself over the last ``stall_iter`` iterations. Deterministic.
    """
    from scipy.optimize import least_squares

    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    x0 = np.clip(np.asarray(x0, dtype=float), lower, upper)
    counted = _Counted(lambda x: evaluate(np.clip(x, lower, upper)))
    if counted(x0)[0] is None:
        return LeastSquaresResult(x=x0, cost=np.inf, evaluations=counted.calls)
    history: list[float] = []

    def stop(intermediate_result) -> None:
        cost = 2.0 * float(intermediate_result.cost)  # scipy's cost is half the sum of squares
        history.append(cost)
        stalled = (len(history) > stall_iter
                   and history[-1 - stall_iter] - cost <= stall_decrease * cost)
        if cost <= exact_cost or stalled:
            raise StopIteration

    result = least_squares(
        lambda x: counted(x)[0], x0, jac=lambda x: counted(x)[1], bounds=(lower, upper),
        method="trf", x_scale="jac", max_nfev=max_evaluations, xtol=SOLVER_TOLERANCE,
        ftol=SOLVER_TOLERANCE, gtol=SOLVER_TOLERANCE, callback=stop)
    return LeastSquaresResult(x=result.x, cost=float(result.fun @ result.fun),
                              evaluations=counted.calls)


@dataclass(frozen=True)
class BatchResult:
    """Where the batched solver stopped, per problem."""

    x: np.ndarray  # (D, P)
    cost: np.ndarray  # (D,) r @ r; inf where the problem never had a solution
    iterations: int


BatchEvaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def solve_batched(evaluate: BatchEvaluate, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  iterations: int, exact_cost: float = 0.0, stall_decrease: float = 1e-6,
                  stall_iter: int = 10, give_up=None) -> BatchResult:
    """Minimise ``|r_d(x_d)|**2`` for many independent problems at once inside the box.

    ``evaluate(x, rows)`` takes ``x`` (D', P) for the problems ``rows`` (indices into
    the batch) and returns their residuals (D', R), Jacobians (D', R, P) and which
    have a solution (D',). A projected Levenberg-Marquardt step per problem and
    iteration (one evaluation each, of the problems still running): the variables at
    a bound whose gradient pushes outward are held, the rest take the damped
    Gauss-Newton step, clipped into the box; a step that lowers the cost is taken and
    the damping falls, otherwise it rises. A problem stops at ``exact_cost``, when its
    cost fell by less than ``stall_decrease`` of itself over ``stall_iter``
    iterations, or when ``give_up(iteration, cost)`` (costs of the whole batch) marks it.

    Why by hand: SciPy's ``least_squares`` solves one problem per call, and the fit's
    global search (:mod:`.routing`) runs 56 on a 7-joint finger: measured here on the
    log spiral (15 samples), one batched evaluation of 56 designs costs 3.2 ms of CPU
    against 27 ms for 56 single ones, and SciPy's trf adds its own per-call and
    per-iteration work on top. The search's winner is still polished by SciPy's trf.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    d, p = x.shape
    lower, upper = np.broadcast_to(lower, x.shape), np.broadcast_to(upper, x.shape)
    every = np.arange(d)
    r, jac, ok = evaluate(x, every)
    cost = np.where(ok, np.einsum("dr,dr->d", r, r), np.inf)
    lam, grow = np.full(d, 1e-3), np.full(d, 2.0)
    scale = np.zeros((d, p))  # Moré's scaling: the largest diagonal of J^T J seen so far
    active = np.isfinite(cost) & (cost > exact_cost)
    history = [cost.copy()]
    eye = np.eye(p)
    done = 0
    for done in range(1, iterations + 1):
        rows = np.flatnonzero(active)
        if not rows.size:
            break
        xa, ra, ja, la, lo, hi = x[rows], r[rows], jac[rows], lam[rows], lower[rows], upper[rows]
        g = np.einsum("drp,dr->dp", ja, ra)
        h = np.einsum("drp,drq->dpq", ja, ja)
        free = ~(((xa <= lo) & (g > 0)) | ((xa >= hi) & (g < 0)))
        scale[rows] = np.maximum(scale[rows], np.einsum("dpp->dp", h))
        damp = la[:, None] * np.maximum(scale[rows], 1e-12)
        system = (h * (free[:, :, None] & free[:, None, :])
                  + eye * np.where(free, damp, 1.0)[:, None, :])
        step = -np.linalg.solve(system, np.where(free, g, 0.0)[..., None])[..., 0]
        trial = np.clip(xa + np.where(free, step, 0.0), lo, hi)
        taken = trial - xa
        predicted = -2.0 * np.einsum("dp,dp->d", g, taken) - np.einsum("dp,dpq,dq->d", taken, h, taken)
        r_new, jac_new, ok_new = evaluate(trial, rows)
        cost_new = np.where(ok_new, np.einsum("dr,dr->d", r_new, r_new), np.inf)
        better = cost_new < cost[rows]
        gain = np.where(better, (cost[rows] - cost_new) / np.maximum(predicted, 1e-300), 0.0)
        take = rows[better]
        x[take], r[take], jac[take], cost[take] = trial[better], r_new[better], jac_new[better], cost_new[better]
        # Nielsen's damping: fall as far as the step's gain allows, rise faster on each failure
        lam[rows] = np.where(better, la * np.maximum(1 / 3, 1 - (2 * np.minimum(gain, 1.0) - 1) ** 3),
                             la * grow[rows])
        grow[rows] = np.where(better, 2.0, grow[rows] * 2.0)
        history.append(cost.copy())
        if len(history) > stall_iter:
            with np.errstate(invalid="ignore"):  # inf - inf: a design never balanced, not stalled
                active &= ~(history[-1 - stall_iter] - cost <= stall_decrease * cost)
        active &= (cost > exact_cost) & (lam < 1e12)
        if give_up is not None:
            active &= ~give_up(done, cost)
    return BatchResult(x=x, cost=cost, iterations=done)

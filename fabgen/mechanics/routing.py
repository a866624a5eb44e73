"""The fit's global routing search: many starts in signed compliance, the best routings refined.

Two routings can track one fingertip path almost equally well, and for one routing
the objective has several basins (a path that no design follows exactly can be
approximated by bending different joints). A local search from the paper's design
finds the nearest basin, not the best one. The search here:

1. :func:`relaxed_minima`: :data:`RELAXED_STARTS` starts (the driver's: the paper's
   design and equal stiffness; then ``seed``-ed random signs and log-uniform
   magnitudes, bent by a random fraction of what the inverse kinematics bends)
   fitted at once in the *signed compliance* ``c_i = s_i / k_i`` of
   :class:`.fitmodel.FitModel`, bounded only by ``|c| <= 1 / k_floor``: a joint passes
   through rigid to the other routing, and the material's span is not yet imposed
   (the relaxation: its minimum is no worse than any routing's). With friction the
   relaxation leaves out the crossing links' turning (it switches on where a sign
   changes, a jump no gradient sees); the refinement has it. A batched projected
   Levenberg-Marquardt (:func:`.lsq.solve_batched`) on the target thinned to
   :data:`SEARCH_SAMPLES` samples, :data:`RELAXED_ITERATIONS` iterations at most; a
   start :data:`GIVE_UP_FACTOR` times worse (RMS) than the best so far (or than
   :data:`GIVE_UP_FLOOR_MM`) after :data:`GIVE_UP_AFTER` iterations is dropped.
2. :func:`candidates`: the relaxed minima's routings (their signs), best first, and for
   the best few the single flips of the joints the material's span would clip
   (nearly rigid in the relaxation, so either routing may do), at most
   :data:`CANDIDATES` routings; each starts from its own relaxed minima (up to
   :data:`REFINE_STARTS` distinct basins) moved into the material's bounds.
3. :func:`refine`: every candidate from its starts at once in the gauge parameters
   (the material's bounds imposed), then each routing's best on the whole target.
   The driver (:mod:`.fit`) polishes the best with SciPy's trf; the best of the
   other routings is the runner-up.

Checked against an exhaustive search of every routing from several starts each
(``tests/test_routing.py``: 20 generated targets, 4 to 8 joints). Scaling: the cost
is that of the starts and candidates, not of the ``2**m`` routings of ``m`` free
joints: one batched evaluation of the 56 starts of a 7-joint finger at 15 samples costs
3.2 ms of CPU (``lsq.solve_batched``), the starts grow linearly with the joints
(:func:`start_count`) and the refined routings not at all. Measured
(``bench/bench_fit.py``, exact targets): 0.49 s at 10 joints, 1.4 s at 12, 2.4 s at 16,
1.3 s at 20. What grows with ``m`` is the chance that the best routing's basin is
reached by no start: at 20 joints the search missed an exact design by 0.12 mm, and
above 8 joints it is no longer checked against an exhaustive search.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .fitmodel import FitModel, sides_of
from .lsq import solve_batched

#: the search's thinned target; the driver polishes the best on the whole target
SEARCH_SAMPLES = 15
#: relaxed starts: at least this many, and this many per joint
RELAXED_STARTS, RELAXED_STARTS_PER_JOINT = 48, 8
RELAXED_ITERATIONS = 80
#: a start is dropped after GIVE_UP_AFTER iterations when its RMS is GIVE_UP_FACTOR times the
#: larger of the best RMS so far and GIVE_UP_FLOOR_MM
GIVE_UP_AFTER, GIVE_UP_FACTOR, GIVE_UP_FLOOR_MM = 10, 4.0, 0.02
#: routings refined, starts per routing, refinement iterations; a refined start is dropped as
#: a relaxed one is, but only after REFINE_GIVE_UP_AFTER iterations (it starts at the bounds)
CANDIDATES, REFINE_STARTS, REFINE_ITERATIONS, REFINE_GIVE_UP_AFTER = 6, 4, 80, 25
#: the refinement stops a fit whose cost fell by less than this fraction over 10 iterations
STALL_DECREASE = 1e-4
#: relaxed minima closer than this in every log-compliance are one basin
SAME_BASIN = 1e-3
#: how many of the best relaxed minima also offer their clipped joints' flips
FLIPPED_MINIMA = 3


#: the random starts' total bend, relative to the inverse kinematics'
TURN_RANGE = (0.3, 2.0)


def start_count(n_joints: int) -> int:
    return max(RELAXED_STARTS, RELAXED_STARTS_PER_JOINT * n_joints)


def all_routings(sides: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Every routing (R, n) that keeps the forced joints' sides and tries both on the free ones.

    The first is ``sides`` itself; the order is deterministic (tests' exhaustive search).
    """
    sides = np.asarray(sides, dtype=float)
    free_joints = np.flatnonzero(free)
    out = [sides.copy()]
    for signs in itertools.product((1.0, -1.0), repeat=free_joints.size):
        routing = sides.copy()
        routing[free_joints] = signs
        if not np.array_equal(routing, sides):
            out.append(routing)
    return np.array(out)


def project_start(model: FitModel, log_k: np.ndarray) -> np.ndarray:
    """Gauge parameters (..., P) for log-stiffness at the target's forces (..., n), clipped into
    the bounds: the stiffest joint at the top of the span (ratio mode), or at the user's force."""
    lower, upper = model.gauge_bounds()
    log_k = np.asarray(log_k, dtype=float)
    if model.absolute:
        return np.clip(model.gauge_of(log_k, model.fixed_a), lower, upper)
    top = np.max(log_k, axis=-1, keepdims=True)
    clipped = np.clip(log_k, top - model.span, top)
    a = np.minimum(float(np.min(model.log_hi)) - top[..., 0], model.a_max)
    return np.clip(model.gauge_of(clipped, a), lower, upper)


@dataclass(frozen=True, eq=False)
class Found:
    """Fits of a search stage: routings (R, n), parameters (R, P) and RMS (R,), best first."""

    routings: np.ndarray
    x: np.ndarray
    rms_mm: np.ndarray


def _give_up(floor_cost: float, after: int = GIVE_UP_AFTER):
    def give_up(iteration: int, cost: np.ndarray) -> np.ndarray:
        if iteration < after:
            return np.zeros(cost.shape, dtype=bool)
        return cost > GIVE_UP_FACTOR**2 * max(float(np.min(cost)), floor_cost)
    return give_up


def relaxed_minima(model: FitModel, sides0: np.ndarray, free: np.ndarray, starts_log_k,
                   total_turn_rad: float, seed: int) -> Found:
    """Step 1: the starts fitted at once in signed compliance; one row per start, best first.

    The random starts bend the finger (linear model, at the largest force) by
    :data:`TURN_RANGE` times ``total_turn_rad`` (what the inverse kinematics bends it by).
    """
    thin = model.with_target(model.target.subsampled(SEARCH_SAMPLES))
    thin = FitModel(thin.chain.replaced(crossing_turn_rad=np.zeros(model.n)), thin.target,
                    thin.log_lo, thin.log_hi, thin.k_floor, thin.fixed_a)  # continuous in c
    n, rng = model.n, np.random.default_rng(seed)
    lower, upper = thin.compliance_bounds(sides0, free)
    rows = [sides0 * np.exp(-np.asarray(log_k, dtype=float)) for log_k in starts_log_k]
    while len(rows) < start_count(n):
        v = rng.uniform(np.max(model.log_lo), np.min(model.log_hi), n)
        signs = np.where(free & (rng.uniform(size=n) < 0.5), -sides0, sides0)
        turn = rng.uniform(*TURN_RANGE) * total_turn_rad
        rows.append(signs * np.exp(-model.bending_start(v, turn)))
    c0 = np.clip(np.array(rows), lower, upper)
    found = solve_batched(lambda c, r: thin.by_compliance(c, np.where(c < 0, -1.0, 1.0)), c0,
                          lower, upper, RELAXED_ITERATIONS, thin.exact_cost,
                          give_up=_give_up(GIVE_UP_FLOOR_MM**2 * thin.target.samples))
    order = np.argsort(found.cost, kind="stable")
    order = order[np.isfinite(found.cost[order])]
    routings = np.array([sides_of(c, sides0) for c in found.x[order]], dtype=float)
    return Found(routings=routings, x=found.x[order], rms_mm=thin.rms_mm(found.cost[order]))


def candidates(model: FitModel, relaxed: Found, free: np.ndarray):
    """Step 2: routings to refine (M, n) and their gauge starts (M, REFINE_STARTS, P)."""
    routings: list[tuple] = []
    basins: dict[tuple, list[np.ndarray]] = {}
    for rank, (routing, c) in enumerate(zip(relaxed.routings, relaxed.x)):
        key = tuple(routing)
        log_k = -np.log(np.maximum(np.abs(c), 1e-300))
        own = basins.setdefault(key, [])
        if key not in routings:
            routings.append(key)
        if len(own) < REFINE_STARTS and all(np.max(np.abs(log_k - b)) > SAME_BASIN for b in own):
            own.append(log_k)
        if rank < FLIPPED_MINIMA:
            clipped = free & (log_k > np.min(log_k) + model.span)
            for j in np.flatnonzero(clipped):
                flipped = np.array(routing)
                flipped[j] = -flipped[j]
                if tuple(flipped) not in routings:
                    routings.append(tuple(flipped))
                basins.setdefault(tuple(flipped), []).append(log_k)
    routings = routings[:CANDIDATES]
    starts = np.empty((len(routings), REFINE_STARTS, model.gauge_bounds()[0].size))
    for i, key in enumerate(routings):
        own = basins[key]
        starts[i] = project_start(model, np.array([own[j % len(own)] for j in range(REFINE_STARTS)]))
    return np.array(routings, dtype=float), starts


def refine(model: FitModel, routings: np.ndarray, starts: np.ndarray) -> Found:
    """Step 3: every candidate from its starts at once (material bounds imposed), best first,
    RMS on the whole target."""
    thin = model.with_target(model.target.subsampled(SEARCH_SAMPLES))
    count = starts.shape[1]
    sides = np.repeat(routings, count, axis=0)
    lower, upper = thin.gauge_bounds()
    result = solve_batched(lambda x, rows: thin.gauge_batch(sides[rows], x),
                           starts.reshape(-1, starts.shape[-1]), lower, upper, REFINE_ITERATIONS,
                           thin.exact_cost, stall_decrease=STALL_DECREASE,
                           give_up=_give_up(GIVE_UP_FLOOR_MM**2 * thin.target.samples,
                                            REFINE_GIVE_UP_AFTER))
    cost = result.cost.reshape(routings.shape[0], count)
    pick = np.argmin(cost, axis=1)
    x = result.x.reshape(routings.shape[0], count, -1)[np.arange(routings.shape[0]), pick]
    r, _, ok = model.gauge_batch(routings, x, jacobian=False)
    rms = model.rms_mm(np.where(ok, np.sum(r * r, axis=-1), np.inf))
    order = np.argsort(rms, kind="stable")
    order = order[np.isfinite(rms[order])]
    return Found(routings=routings[order], x=x[order], rms_mm=rms[order])

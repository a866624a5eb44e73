"""Design for the finger that gets printed: the best whole-step infill, not the rounded one.

The slicer sets infill in whole steps (``material.infill_step_pct``), and the
continuous design's infill rounded step by step costs the finger its tracking
(0.92 mm RMS on the template). The search here finds the lattice point (one
infill per joint, each a whole step inside the table) whose printed finger
tracks the target best: the fingertip error at the target's forces (a joint
trajectory's fingertip, or a fingertip target in ``points`` or ``path`` mode, as
:class:`.path.FingertipTarget` compares), with the tendon force re-optimised
jointly where the scale leaves it free (``fit-material``; Remark 1: only the
ratios of stiffness to force shape the motion) and fixed where the user fixed it.

The method, deterministic:

1. **Linearise** the residual at the current lattice point ``z`` (its force factor
   optimised): ``r(z') ~ r + J d``, ``d_j = log k_j(z'_j) - log k_j(z_j)`` taken from
   the table's own values at the lattice points (not a slope), so that a move of
   several steps is as exact as the linearisation; the free force's column is
   projected out (its optimum is then implicit).
2. **Enumerate** the integer least-squares problem ``min |y + B d|``, ``d_j`` in
   the lattice values within :data:`WINDOW_STEPS` of ``z_j``, exactly: a QR
   factorisation in V-BLAST order (the best-determined joint enumerated first),
   then Schnorr-Euchner depth-first enumeration, each branch pruned as soon as its
   partial cost exceeds the :data:`KEPT`-th best complete one (branch and bound;
   at most :data:`NODE_BUDGET` nodes, the deepest level vectorised). A fingertip
   path determines only a few combinations of the joints' stiffness (the fit's
   ``singular_values_mm``), so the lattice holds many points close to the
   continuous optimum's valley: no coordinate search that moves one joint at a
   time reaches them.
3. **Verify** the :data:`KEPT` best with the nonlinear forward statics (one batched
   evaluation, the force factor re-optimised by Gauss-Newton steps), move to the
   best if it improves, and repeat from 1 (at most :data:`ROUNDS` rounds).
4. **Polish** by the nonlinear neighbourhood: every move of one or two joints by one
   step, batched, until none improves.

Measured in ``bench/bench_quantise.py``.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from .fitmodel import FitModel
from .path import TrackingError

#: enumeration window, candidates verified per round, rounds, node budget of one enumeration.
#: The budget: every template and test target finishes its enumerations exactly within 2,000
#: nodes (the 7-joint template needs about 1,200 each); a 50-module finger hits any budget, each
#: node costs about 0.25 ms there, and 20,000 nodes (4.4 s of CPU) chose the same lattice point
#: as 2,000 (1.3 s) on the 15-, 30- and 50-module fingers of bench/bench_speed.py.
WINDOW_STEPS, KEPT, ROUNDS, NODE_BUDGET = 5, 12, 3, 2_000
#: the deepest levels of the enumeration, done as arrays (each a factor of the window's size)
VECTOR_LEVELS = 4
#: Gauss-Newton steps on the force factor per verification, neighbourhood rounds at most; moves
#: of two joints at once up to PAIR_JOINTS joints (2 n (n - 1) of them)
FORCE_STEPS, NEIGHBOURHOOD_ROUNDS, PAIR_JOINTS = 3, 12, 12
#: joints x siblings entering the array levels at once: with its siblings batched the 7-joint
#: template solved in 0.139 s against 0.208 s, a 50-joint finger in more (larger rows, a looser
#: bound), so they are batched ``BATCH_ROWS // n`` at a time (0.95 s against 1.05 s; measured)
BATCH_ROWS = 64
#: lattice points evaluated per batch (bounds the statics' arrays: points × samples × joints)
BATCH_POINTS = 256


@dataclass(frozen=True, eq=False)
class Lattice:
    """Per joint, the infill values the slicer can set and the stiffness the table gives there.

    ``stiffness_nmm_per_rad[j][i]`` is joint j's material-scale stiffness at
    ``infill_pct[j][i]``; both ascend.
    """

    infill_pct: tuple[np.ndarray, ...]
    stiffness_nmm_per_rad: tuple[np.ndarray, ...]

    @property
    def n(self) -> int:
        return len(self.infill_pct)

    def nearest(self, infill_pct) -> np.ndarray:
        """Index of the lattice point nearest to each joint's infill (plain rounding)."""
        return np.array([int(np.argmin(np.abs(values - x)))
                         for values, x in zip(self.infill_pct, np.asarray(infill_pct, dtype=float))])

    def stiffness(self, index: np.ndarray) -> np.ndarray:
        """Stiffness (..., n) at lattice indices (..., n)."""
        index = np.asarray(index)
        return np.stack([self.stiffness_nmm_per_rad[j][index[..., j]] for j in range(self.n)], axis=-1)

    def infill(self, index: np.ndarray) -> np.ndarray:
        index = np.asarray(index)
        return np.stack([self.infill_pct[j][index[..., j]] for j in range(self.n)], axis=-1)

    def size(self, j: int) -> int:
        return self.infill_pct[j].size


@dataclass(frozen=True, eq=False)
class LatticePoint:
    """One lattice point: infill index per joint, force factor and fingertip tracking."""

    index: np.ndarray  # (n,) into the lattice
    infill_pct: np.ndarray
    stiffness_nmm_per_rad: np.ndarray  # material scale
    force_factor: float  # the tendon force is this times the target's
    tracking: TrackingError


@dataclass(frozen=True, eq=False)
class QuantisedDesign:
    """Plain rounding of the continuous design, and the lattice point the search chose."""

    rounded: LatticePoint
    chosen: LatticePoint
    evaluations: int  # designs evaluated by the nonlinear statics


class _Problem:
    """The lattice, the forward model and the force rule, evaluated for batches of points."""

    def __init__(self, model: FitModel, sides, lattice: Lattice):
        self.model, self.lattice = model, lattice
        self.sides = np.asarray(sides, dtype=float)
        self.free_force = not model.absolute
        self.evaluations = 0

    def residual(self, index: np.ndarray, alpha: np.ndarray, jacobian: bool = True):
        """Residuals (D, r), Jacobians in (log k_j ..., log alpha) (D, r, n + 1), which are ok."""
        k = self.lattice.stiffness(index)
        self.evaluations += index.shape[0]
        x = 1.0 / k if not self.free_force else np.concatenate([1.0 / k, alpha[:, None]], axis=1)
        r, jac, ok = self.model.gauge_batch(self.sides, x, jacobian)
        if not jacobian:
            return r, None, ok
        w = x[:, :self.lattice.n]
        by_log_k = -jac[..., :self.lattice.n] * w[:, None, :]  # d w / d log k = -w
        by_log_alpha = (jac[..., -1] * alpha[:, None])[..., None] if self.free_force else \
            np.zeros(by_log_k.shape[:-1] + (1,))
        return r, np.concatenate([by_log_k, by_log_alpha], axis=-1), ok

    def best_force(self, index: np.ndarray, alpha: np.ndarray):
        """Each point's force factor after :data:`FORCE_STEPS` Gauss-Newton steps, and its cost
        (in batches of :data:`BATCH_POINTS`)."""
        if index.shape[0] > BATCH_POINTS:
            parts = [self.best_force(index[i:i + BATCH_POINTS], alpha[i:i + BATCH_POINTS])
                     for i in range(0, index.shape[0], BATCH_POINTS)]
            return np.concatenate([a for a, _ in parts]), np.concatenate([c for _, c in parts])
        for step in range(FORCE_STEPS + 1):
            r, jac, ok = self.residual(index, alpha, jacobian=self.free_force and step < FORCE_STEPS)
            cost = np.where(ok, np.sum(r * r, axis=1), np.inf)
            if not self.free_force or step == FORCE_STEPS:
                return alpha, cost
            ja = jac[..., -1]
            shift = -np.einsum("dr,dr->d", ja, r) / np.maximum(np.einsum("dr,dr->d", ja, ja), 1e-300)
            alpha = np.where(ok, alpha * np.exp(np.clip(shift, -0.5, 0.5)), alpha)
        raise AssertionError("unreachable")


def _vblast_order(b: np.ndarray) -> list[int]:
    """Columns from the last enumerated to the first: position n - 1 (enumerated first) takes
    the column farthest from the span of the others, and so on down (V-BLAST).

    That distance is ``1 / sqrt(G_jj)``, ``G = (B^T B)^-1`` (a ridge of 1e-12 of its trace keeps a
    rank-deficient ``B`` invertible); removing a column updates ``G`` by its Schur complement.
    """
    gram = b.T @ b
    g = np.linalg.inv(gram + np.eye(b.shape[1]) * 1e-12 * max(float(np.trace(gram)), 1e-300))
    remaining, order = list(range(b.shape[1])), []
    while remaining:
        pick = int(np.argmin(np.diag(g)))
        order.append(remaining.pop(pick))
        keep = np.arange(g.shape[0]) != pick
        g = g[np.ix_(keep, keep)] - np.outer(g[keep, pick], g[pick, keep]) / g[pick, pick]
    return order[::-1]  # position 0 is enumerated last


def enumerate_lattice(y: np.ndarray, b: np.ndarray, values: list[np.ndarray], kept: int,
                      budget: int = NODE_BUDGET) -> list[tuple[float, tuple[int, ...]]]:
    """The ``kept`` best choices of ``min |y + B d|^2`` with ``d_j`` in ``values[j]``.

    Returns (cost, index per joint into ``values``), best first: exact within the node
    budget (the search is then also the proof: every pruned branch's partial cost
    already exceeds the ``kept``-th best complete one).
    """
    n = b.shape[1]
    if b.shape[0] < n:  # fewer residuals than joints: zero rows change no cost
        y = np.concatenate([y, np.zeros(n - b.shape[0])])
        b = np.vstack([b, np.zeros((n - b.shape[0], n))])
    order = _vblast_order(b)
    q, r = np.linalg.qr(b[:, order])
    yq = q.T @ y
    base = float(y @ y - yq @ yq)
    vals = [values[j] for j in order]
    position = [order.index(j) for j in range(n)]  # where joint j sits in the enumeration order
    heap: list[tuple[float, tuple[int, ...]]] = []  # (-cost, index) of the kept best
    nodes = [0]
    chosen = np.zeros(n, dtype=int)
    delta = np.zeros(n)

    def bound() -> float:
        return -heap[0][0] if len(heap) >= kept else np.inf

    def leaves(level: int, partial: np.ndarray, delta_rows: np.ndarray, picks: np.ndarray) -> None:
        """Complete the rows of a batch whose levels above ``level`` are chosen, ``level`` and
        below vectorised: ``partial`` (B,), ``delta_rows`` (B, n), ``picks`` (B, n)."""
        c = yq[level] + delta_rows[:, level + 1:] @ r[level, level + 1:]
        total = partial[:, None] + (c[:, None] + r[level, level] * vals[level][None, :]) ** 2
        rows, cols = np.nonzero(total + base < bound())
        if level > 0:
            if rows.size:
                child = delta_rows[rows]  # indexing by an array copies
                child[:, level] = vals[level][cols]
                chosen_rows = picks[rows]
                chosen_rows[:, level] = cols
                leaves(level - 1, total[rows, cols], child, chosen_rows)
            return
        found = total[rows, cols]
        # only the batch's ``kept`` best can enter the heap: a stable argsort keeps sorted()'s order
        best = np.argsort(found, kind="stable")[:kept]
        for b_row, i, cost in zip(rows[best], cols[best], found[best]):
            item = (-float(base + cost), tuple(int(picks[b_row, position[j]]) if position[j] else int(i)
                                               for j in range(n)))
            if len(heap) < kept:
                heapq.heappush(heap, item)
            elif item > heap[0]:
                heapq.heapreplace(heap, item)
            else:
                break

    def visit(level: int, partial: float) -> None:
        if level <= VECTOR_LEVELS - 1:
            picks = chosen.copy()[None, :]
            leaves(level, np.array([partial]), delta.copy()[None, :], picks)
            return
        c = yq[level] + r[level, level + 1:] @ delta[level + 1:]
        terms = (c + r[level, level] * vals[level]) ** 2
        taken = []
        for i in np.argsort(terms, kind="stable"):
            if partial + terms[i] + base >= bound() or nodes[0] >= budget:
                break
            nodes[0] += 1
            if level > VECTOR_LEVELS or len(heap) < kept:  # no bound yet: the first descent alone
                chosen[level], delta[level] = i, vals[level][i]
                visit(level - 1, partial + terms[i])
            else:
                taken.append(i)
        step = max(1, BATCH_ROWS // n)  # the last level above the arrays: its children enter
        for start in range(0, len(taken), step):  # them in batches, each under the bound so far
            batch = [i for i in taken[start:start + step] if partial + terms[i] + base < bound()]
            if batch:
                picks, rows = np.tile(chosen, (len(batch), 1)), np.tile(delta, (len(batch), 1))
                picks[:, level], rows[:, level] = batch, vals[level][batch]
                leaves(level - 1, partial + terms[batch], rows, picks)

    visit(n - 1, 0.0)
    return sorted((-cost, key) for cost, key in heap)


def _window(problem: _Problem, index: np.ndarray):
    """Per joint, the lattice indices within the window and their log-stiffness change."""
    lattice = problem.lattice
    here = np.log(lattice.stiffness(index))
    indices, values = [], []
    for j in range(lattice.n):
        span = np.arange(max(index[j] - WINDOW_STEPS, 0), min(index[j] + WINDOW_STEPS + 1, lattice.size(j)))
        indices.append(span)
        values.append(np.log(lattice.stiffness_nmm_per_rad[j][span]) - here[j])
    return indices, values


def _linearised_round(problem: _Problem, index: np.ndarray, alpha: float):
    """Step 1-2: the best lattice points of the linear model around ``index`` (K, n)."""
    r, jac, ok = problem.residual(index[None], np.array([alpha]))
    y, b = r[0], jac[0, :, :problem.lattice.n]
    if problem.free_force:  # the force's optimum is implicit: project its column out
        a = jac[0, :, -1]
        scale = float(a @ a)
        if scale > 0:
            y = y - a * (a @ y) / scale
            b = b - np.outer(a, a @ b) / scale
    indices, values = _window(problem, index)
    best = enumerate_lattice(y, b, values, KEPT)
    return np.array([[indices[j][i] for j, i in enumerate(key)] for _, key in best])


def _neighbours(index: np.ndarray, lattice: Lattice) -> np.ndarray:
    """Every move of one joint, or of two (up to :data:`PAIR_JOINTS` joints), by one step each,
    inside the lattice."""
    n, moves = lattice.n, []
    for j in range(n):
        for s in (-1, 1):
            moves.append({j: s})
    for i in range(n if n <= PAIR_JOINTS else 0):
        for j in range(i + 1, n):
            for si in (-1, 1):
                for sj in (-1, 1):
                    moves.append({i: si, j: sj})
    out = []
    for move in moves:
        z = index.copy()
        for j, s in move.items():
            z[j] += s
        if all(0 <= z[j] < lattice.size(j) for j in move):
            out.append(z)
    return np.array(out)


def _point(problem: _Problem, index: np.ndarray, alpha: float) -> LatticePoint:
    model = problem.model
    k = problem.lattice.stiffness(index)
    force = model.target.force_n * alpha
    m = model.with_target(model.target.with_force(force)).motion(k, problem.sides, jacobian=False)
    tracking = model.target.errors(m.tip_mm, m.angle_rad, m.heading_rad)
    return LatticePoint(index=index.copy(), infill_pct=problem.lattice.infill(index),
                        stiffness_nmm_per_rad=k, force_factor=float(alpha), tracking=tracking)


def quantise(model: FitModel, sides, lattice: Lattice, infill_pct, force_factor: float) -> QuantisedDesign:
    """The lattice point whose printed finger tracks ``model``'s target best (module docstring).

    ``model`` holds the target at its own forces, with ``max_force_n`` when the force is
    fixed (its force factor is then the user's); ``infill_pct`` and ``force_factor`` are
    the continuous design's. Deterministic.
    """
    problem = _Problem(model, sides, lattice)
    rounded = lattice.nearest(infill_pct)
    alpha0 = np.exp(model.fixed_a) if model.absolute else float(force_factor)
    alphas, costs = problem.best_force(rounded[None], np.array([alpha0]))
    if not np.isfinite(costs[0]):
        alphas = np.array([alpha0])
    best, best_alpha, best_cost = rounded.copy(), float(alphas[0]), float(costs[0])
    for _ in range(ROUNDS):
        trial = _linearised_round(problem, best, best_alpha)
        if not trial.size:
            break
        alphas, costs = problem.best_force(trial, np.full(trial.shape[0], best_alpha))
        pick = int(np.argmin(costs))
        if not costs[pick] < best_cost:
            break
        best, best_alpha, best_cost = trial[pick], float(alphas[pick]), float(costs[pick])
    for _ in range(NEIGHBOURHOOD_ROUNDS):
        trial = _neighbours(best, lattice)
        alphas, costs = problem.best_force(trial, np.full(trial.shape[0], best_alpha))
        pick = int(np.argmin(costs))
        if not costs[pick] < best_cost:
            break
        best, best_alpha, best_cost = trial[pick], float(alphas[pick]), float(costs[pick])
    plain_alpha = alpha0
    return QuantisedDesign(rounded=_point(problem, rounded, plain_alpha),
                           chosen=_point(problem, best, best_alpha),
                           evaluations=problem.evaluations)

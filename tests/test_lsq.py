"""The bounded least-squares solver of the fit, on problems whose answer is known."""

import itertools

import numpy as np
import pytest

from fabgen.mechanics.lsq import solve_least_squares

UNBOUNDED = (np.full(2, -10.0), np.full(2, 10.0))


def rosenbrock(x):
    return (np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]]),
            np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]]))


def test_rosenbrock_reaches_its_minimum():
    result = solve_least_squares(rosenbrock, np.array([-1.2, 1.0]), *UNBOUNDED, 500)
    assert np.allclose(result.x, [1.0, 1.0], atol=1e-9)
    assert result.cost < 1e-20
    assert 1 < result.evaluations <= 500


def box_least_squares_by_enumeration(a, b, lower, upper):
    """Every variable free, at its lower or at its upper bound: the best feasible KKT point."""
    best, best_cost = None, np.inf
    for state in itertools.product((0, 1, 2), repeat=a.shape[1]):
        x = np.where(np.array(state) == 1, lower, np.where(np.array(state) == 2, upper, 0.0))
        free = np.array(state) == 0
        if free.any():
            rhs = b - a[:, ~free] @ x[~free]
            x[free] = np.linalg.lstsq(a[:, free], rhs, rcond=None)[0]
        if np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12):
            cost = float(np.sum((a @ x - b) ** 2))
            if cost < best_cost:
                best, best_cost = x, cost
    return best, best_cost


@pytest.mark.parametrize("seed", range(5))
def test_linear_least_squares_in_a_box_matches_enumeration(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(8, 3)), rng.normal(size=8) * 3
    lower, upper = np.full(3, -0.3), np.full(3, 0.4)
    expected, expected_cost = box_least_squares_by_enumeration(a, b, lower, upper)
    result = solve_least_squares(lambda x: (a @ x - b, a), np.zeros(3), lower, upper, 200)
    assert np.all(result.x >= lower) and np.all(result.x <= upper)
    assert result.cost == pytest.approx(expected_cost, rel=1e-9)
    assert np.allclose(result.x, expected, atol=1e-6)


def test_a_region_without_solution_is_stepped_back_from():
    def evaluate(x):  # the model has no solution beyond x = 0.5; its minimum (x = 1) lies there
        if x[0] > 0.5:
            return None, None
        return np.array([x[0] - 1.0]), np.array([[1.0]])

    seen = []
    result = solve_least_squares(lambda x: seen.append(x[0]) or evaluate(x), np.array([0.0]),
                                 np.array([-2.0]), np.array([2.0]), 100)
    assert result.x[0] <= 0.5 and result.x[0] > 0.45
    assert np.isfinite(result.cost)
    assert any(x > 0.5 for x in seen)  # it did try there, and came back
    start = solve_least_squares(evaluate, np.array([1.0]), np.array([-2.0]), np.array([2.0]), 100)
    assert start.cost == np.inf and start.evaluations == 1 and start.x[0] == 1.0


def test_the_callers_stopping_rules_end_the_solve_early():
    full = solve_least_squares(rosenbrock, np.array([-1.2, 1.0]), *UNBOUNDED, 500)
    early = solve_least_squares(rosenbrock, np.array([-1.2, 1.0]), *UNBOUNDED, 500, exact_cost=1e-2)
    assert full.cost < early.cost <= 1e-2 and early.evaluations < full.evaluations
    capped = solve_least_squares(rosenbrock, np.array([-1.2, 1.0]), *UNBOUNDED, 5)
    assert capped.evaluations <= 6 and capped.cost > full.cost

    def slow(x):  # a cost that can only fall by a factor 1 + 1e-9 per step: stalls at once
        return np.array([1.0 + 1e-9 * np.tanh(x[0])]), np.array([[1e-9 / np.cosh(x[0]) ** 2]])

    stalled = solve_least_squares(slow, np.array([0.0]), np.array([-50.0]), np.array([50.0]), 500,
                                  stall_iter=3, stall_decrease=1e-6)
    assert stalled.evaluations < 20


def test_deterministic():
    one = solve_least_squares(rosenbrock, np.array([-1.2, 1.0]), *UNBOUNDED, 40)
    two = solve_least_squares(rosenbrock, np.array([-1.2, 1.0]), *UNBOUNDED, 40)
    assert np.array_equal(one.x, two.x) and one.evaluations == two.evaluations

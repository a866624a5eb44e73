"""The fit's global routing search against an exhaustive search over every routing (issue 11).

Twenty generated fingertip targets on fingers of 4 to 8 joints, half made by a design
(exactly reachable) and half that design's path bent by a smooth bump (reachable by
none). For every target the reference fits *every* routing from several starts, in its
own parametrisation (log-stiffness and log force factor, not the fit's compliance
gauge), by the batched solver and then SciPy's trf on the best routings; the fit may
be worse than the best it finds by at most 1 % or 1e-3 mm.
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
import pytest

from fabgen.mechanics.chain import Chain
from fabgen.mechanics.fit import ROUTING_WARN_FLOOR_MM, fit_stiffness
from fabgen.mechanics.fitmodel import FitModel
from fabgen.mechanics.lsq import solve_batched, solve_least_squares
from fabgen.mechanics.path import FingertipTarget, tracking_error
from fabgen.mechanics.routing import all_routings
from fabgen.mechanics.statics import equilibrium

K_LO, K_HI = 4.693, 46.052
SAMPLES = 15
JOINTS = (4, 4, 4, 5, 5, 5, 5, 6, 6, 6, 6, 7, 7, 7, 7, 8, 8, 8, 5, 6)
#: the reference: starts per routing, batched iterations, routings polished by trf
REFERENCE_STARTS, REFERENCE_ITERATIONS, REFERENCE_POLISHED = 5, 150, 6


def chain_of(n: int) -> Chain:
    return Chain.of(13.0, 6.0, 14.0, n_joints=n, touch_angle_rad=1.625)


@cache
def targets():
    """(chain, fingertip samples, forces, generating stiffness, generating routing) per target."""
    rng = np.random.default_rng(11)
    force = np.linspace(0.0, 1.0, SAMPLES)
    out = []
    for i, n in enumerate(JOINTS):
        chain = chain_of(n)
        while True:
            k = np.exp(rng.uniform(np.log(K_LO), np.log(K_HI), n))
            k *= 9.6 * n / 7 / np.min(k) * rng.uniform(0.8, 1.3)  # a sensible amount of bending
            sides = np.where(rng.uniform(size=n) < 0.35, -1, 1)
            eq = equilibrium(chain, k, sides, force)
            if np.all(eq.ok):
                break
        tip = chain.tip_pose_mm(eq.angle_rad)[0]
        if i % 2:  # a smooth bump of 2 to 6 mm across the path: no design reaches it
            t = np.linspace(0.0, 1.0, SAMPLES)
            normal = np.gradient(tip, axis=0)[:, ::-1] * np.array([-1.0, 1.0])
            normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
            tip = tip + rng.uniform(2, 6) * rng.choice([-1, 1]) * np.sin(np.pi * t)[:, None] ** 2 * normal
        out.append((chain, tip, force, k, sides))
    return tuple(out)


def reference(chain: Chain, tip, force) -> dict[tuple[int, ...], float]:
    """RMS (mm) of the best fit of every routing: an exhaustive search, test only."""
    model = FitModel.of(chain, FingertipTarget.of(tip, force), K_LO, K_HI)
    n = chain.n_joints
    routings = np.array(list(itertools.product((1.0, -1.0), repeat=n)))
    rng = np.random.default_rng(0)
    lo, hi = float(model.log_lo[0]), float(model.log_hi[0])

    def residual(sides, x):  # x = (log k at the material scale, log force factor)
        c = sides * np.exp(x[..., -1:] - x[..., :n])
        r, jac, ok = model.by_compliance(c, sides)
        jv = -jac * c[..., None, :]
        return r, np.concatenate([jv, -jv.sum(axis=-1, keepdims=True)], axis=-1), ok

    starts = []
    for j in range(REFERENCE_STARTS):
        v = np.full(n, 0.5 * (lo + hi)) if j == 0 else rng.uniform(lo, hi, n)
        log_k = model.bending_start(v, 1.5 if j == 0 else rng.uniform(0.5, 3.0))
        starts.append(np.append(v, v[0] - log_k[0]))
    lower = np.append(np.full(n, lo), model.a_max - 30.0)
    upper = np.append(np.full(n, hi), model.a_max)
    x0 = np.clip(np.tile(np.array(starts), (len(routings), 1)), lower, upper)
    sides = np.repeat(routings, REFERENCE_STARTS, axis=0)
    found = solve_batched(lambda x, rows: residual(sides[rows], x), x0, lower, upper,
                          REFERENCE_ITERATIONS, model.exact_cost)
    cost = found.cost.reshape(len(routings), REFERENCE_STARTS)
    best = np.argmin(cost, axis=1)
    rms = {tuple(int(v) for v in s): float(model.rms_mm(cost[r, best[r]]))
           for r, s in enumerate(routings)}
    for r in np.argsort(cost[np.arange(len(routings)), best])[:REFERENCE_POLISHED]:
        x = found.x.reshape(len(routings), REFERENCE_STARTS, -1)[r, best[r]]

        def single(x, s=routings[r]):
            out = residual(s, x)
            return (out[0], out[1]) if out[2] else (None, None)

        polished = solve_least_squares(single, x, lower, upper, 1600, model.exact_cost)
        key = tuple(int(v) for v in routings[r])
        rms[key] = min(rms[key], float(model.rms_mm(polished.cost)))
    return rms


@cache
def compared(i: int):
    chain, tip, force, _, _ = targets()[i]
    return reference(chain, tip, force), fit_stiffness(chain, tip, force)


@pytest.mark.parametrize("i", range(len(JOINTS)))
def test_no_routing_fits_better_than_the_fits(i):
    rms, fit = compared(i)
    best = min(rms, key=rms.get)
    runner = fit.runner_up
    print(f"\n{i}: {len(fit.sides)} joints, reference best "
          f"{''.join('+-'[s < 0] for s in best)} {rms[best]:.4g} mm; fit "
          f"{''.join('+-'[s < 0] for s in fit.sides)} {fit.rms_error_mm:.4g} mm; runner-up "
          f"{''.join('+-'[s < 0] for s in runner.sides)} {runner.rms_error_mm:.4g} mm")
    assert fit.rms_error_mm <= max(1.01 * rms[best], rms[best] + 1e-3)
    # the runner-up is another routing, and no better than the fit
    assert runner.sides != fit.sides and runner.rms_error_mm >= fit.rms_error_mm
    chain, tip, force, _, _ = targets()[i]
    again = tracking_error(chain, runner.fitted_nmm_per_rad, runner.sides, FingertipTarget.of(tip, force))
    assert again.rms_error_mm == pytest.approx(runner.rms_error_mm, rel=1e-9, abs=1e-12)


def test_the_generated_targets_are_what_the_test_says():
    made = targets()
    assert [c.n_joints for c, *_ in made] == list(JOINTS) and len(made) >= 20
    for i, (chain, tip, force, k, sides) in enumerate(made):
        q = equilibrium(chain, k, sides, force).angle_rad
        exact = np.max(np.linalg.norm(chain.tip_pose_mm(q)[0] - tip, axis=1))
        assert (exact < 1e-12) if i % 2 == 0 else (exact > 1.0)


def test_a_runner_up_within_twice_the_error_is_warned_about():
    rms, fit = compared(0)
    runner = fit.runner_up
    close = runner.rms_error_mm <= 2 * max(fit.rms_error_mm, ROUTING_WARN_FLOOR_MM)
    assert (fit.routing_warning is not None) == close
    if close:
        assert "does not determine the routing" in fit.routing_warning
        assert f"{runner.rms_error_mm:.3g} mm RMS" in fit.routing_warning


def test_all_routings_keeps_forced_joints_and_starts_with_the_given():
    routings = all_routings(np.array([1.0, -1.0, 1.0]), np.array([True, False, True]))
    assert routings.shape == (4, 3) and np.array_equal(routings[0], [1, -1, 1])
    assert np.all(routings[:, 1] == -1)
    assert len({tuple(r) for r in routings}) == 4

"""Time the constant-stiffness fit (its global routing search) and the forward simulation behind it.

    python bench/bench_fit.py [--runs 5] [--method trf|dogbox|lm]

Reference finger (7 modules, l = 13 mm, h = 6 mm, links 14 mm), the three
fingertip targets of ``tests/data`` (41 samples, tendon force 0 -> 1 N): (a) the
first synergy's path, (b) the proximal-switched design's path, both exactly
reachable, and (c) the logarithmic spiral that constant stiffness can only
approximate (the worst case: every start, refinement and routing flip runs).
Prints per target and match mode the median wall and CPU time of ``fit_stiffness``
(the machine is shared: the CPU time moves much less with the load), the
forward-model evaluations it made (a batched evaluation of many designs counts
once), its RMS error and routing, and the runner-up (the best other routing).
Targets (issue 11): (a) points <= 0.3 s, (c) points <= 1.5 s. Then how the search
scales with the joints: the fit of an exactly reachable target on fingers of 4 to
20 joints (:func:`scaling`).

``--method`` swaps the SciPy method behind :mod:`fabgen.mechanics.lsq` for the
comparison its docstring cites (``lm`` has no bounds: it runs unbounded, the
model clipping its parameters into the box, and without the stopping rules).

Then a forward simulation of 1,000 force samples, equilibrium
(``solve_joint_angles_rad``) plus fingertip (target: under 10 ms). Each figure
is the median of ``--runs`` runs (the forward simulation: 20x as many) after one
warm-up run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import scipy.optimize

import fabgen.mechanics.fitmodel as fitmodel
import timing
from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.fit import fit_stiffness
from fabgen.mechanics.statics import solve_joint_angles_rad

DATA = Path(__file__).resolve().parent.parent / "tests" / "data"
TARGETS = {"(a) first synergy": "fingertip_first_synergy.csv",
           "(b) proximal switched": "fingertip_proximal_switched.csv",
           "(c) log spiral": "fingertip_log_spiral.csv"}
N = 7
CHAIN = Chain.of(13.0, 6.0, 14.0, n_joints=N)
FIRST_SYNERGY = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
EVALUATIONS = [0]


CPU = [0.0]  # the median CPU time of the last median_seconds


def median_seconds(work, runs: int) -> float:
    """Median wall time of ``runs`` runs after a warm-up; the median CPU time goes to CPU."""
    wall, CPU[0] = timing.median_seconds(work, runs)
    return wall


def scaling(runs: int) -> None:
    """Fit time against the joint count: an exact target from a design with one switched joint."""
    print(f"the global search against the joints (exact targets, 21 samples), median of {runs}:")
    force = np.linspace(0.0, 1.0, 21)
    for n in (4, 6, 8, 10, 12, 16, 20):
        chain = Chain.of(13.0, 6.0, 14.0, n_joints=n, touch_angle_rad=1.625)
        k = np.geomspace(8.0, 40.0, n) * 7 / n * 1.5
        sides = np.ones(n)
        sides[n // 3] = -1
        xy = chain.tip_pose_mm(solve_joint_angles_rad(chain, k, sides, force))[0]
        fit = fit_stiffness(chain, xy, force)
        seconds = median_seconds(lambda: fit_stiffness(chain, xy, force), runs)
        print(f"  {n:2d} joints: {seconds:6.3f} s wall, {CPU[0]:6.3f} s CPU, RMS {fit.rms_error_mm:.2g} mm, "
              f"{fit.routings_searched} routings refined of {2 ** n}")


def load(name: str):
    lines = [line for line in (DATA / name).read_text().splitlines() if not line.startswith("#")]
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return rows[:, 0], rows[:, 1:]


def use_method(method: str) -> None:
    """Make every ``scipy.optimize.least_squares`` call of the fit use ``method``."""
    original = scipy.optimize.least_squares

    def swapped(*args, **kwargs):
        kwargs["method"] = method
        if method == "lm":  # no bounds, no callback
            kwargs.pop("bounds")
            kwargs.pop("callback")
        return original(*args, **kwargs)

    scipy.optimize.least_squares = swapped


def count_evaluations() -> None:
    """Count the fit's forward-model evaluations (each one solves the statics once)."""
    solve = fitmodel.equilibrium

    def counted(*args, **kwargs):
        EVALUATIONS[0] += 1
        return solve(*args, **kwargs)

    fitmodel.equilibrium = counted


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--method", default="trf", choices=("trf", "dogbox", "lm"))
    args = parser.parse_args()
    if args.method != "trf":
        use_method(args.method)
    count_evaluations()

    print(f"fit_stiffness ({args.method}), {N} joints, median of {args.runs}:")
    for label, name in TARGETS.items():
        force, xy = load(name)
        for match in ("points", "path"):
            EVALUATIONS[0] = 0
            try:
                fit = fit_stiffness(CHAIN, xy, force, match=match)
            except SolveError as error:  # lm, unbounded, can leave the material's range
                print(f"  {label:<22} {match:<6} failed: {error}")
                continue
            evaluations = EVALUATIONS[0]
            seconds = median_seconds(
                lambda xy=xy, force=force, match=match: fit_stiffness(CHAIN, xy, force, match=match),
                args.runs)
            runner = fit.runner_up
            print(f"  {label:<22} {match:<6} {seconds:6.3f} s ({CPU[0]:.3f} s CPU)  {evaluations:4d} "
                  f"evaluations  RMS {fit.rms_error_mm:.3g} mm  routing "
                  f"{''.join('+-'[s < 0] for s in fit.sides)}; runner-up "
                  f"{''.join('+-'[s < 0] for s in runner.sides)} {runner.rms_error_mm:.3g} mm")

    many = np.linspace(0.0, 1.0, 1000)

    def forward():
        CHAIN.tip_pose_mm(solve_joint_angles_rad(CHAIN, FIRST_SYNERGY, np.ones(N), many))

    def equilibrium_only():
        solve_joint_angles_rad(CHAIN, FIRST_SYNERGY, np.ones(N), many)

    scaling(max(args.runs // 2, 1))
    print(f"forward simulation, {many.size} force samples (target < 10 ms), median of {20 * args.runs}:")
    for name, work in (("equilibrium + Chain.tip_pose_mm", forward),
                       ("equilibrium alone", equilibrium_only)):
        print(f"  {name:<32} {1e3 * median_seconds(work, 20 * args.runs):6.2f} ms")


if __name__ == "__main__":
    main()

"""The tolerance analysis (issue 11): its speed and what it finds on the template.

    python bench/bench_tolerance.py [--runs 5]

The target: 10,000 sampled fingers of the 7-joint template at its 21 force levels,
flexing branch, every source sampled, in <= 1 s. Printed as the median of
``--runs`` runs after a warm-up, wall and CPU time (the machine is shared), beside
the whole analysis (the all-sources run and one run per source: the sensitivity
ranking) and the build's own default (``tolerances.samples``, 200), and the
analysis's result: the spread, the ranking and the widest 95 % ellipse.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fabgen.design import load_design  # noqa: E402
from fabgen.mechanics import tolerance as mc  # noqa: E402
from fabgen.solution import solve_finger  # noqa: E402
from fabgen.tolerance import printed_finger, tolerances_of  # noqa: E402
from timing import median_seconds  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    design = load_design(ROOT / "templates" / "soft-sixthfinger.yaml")
    solution = solve_finger(design, design.fingers[0])
    finger = printed_finger(design, solution)
    tol = tolerances_of(design.tolerances, solution)
    samples = 10_000
    draws = mc._draws(finger, tol, samples, np.random.default_rng(0))

    def flexing():
        for start in range(0, samples, mc.CHUNK):
            mc._sampled_tips(finger, mc._chunk(draws, start), set(mc.SOURCES))

    print(f"template: {solution.chain.n_joints} joints, {finger.force_n.size} force levels")
    wall, cpu = median_seconds(flexing, args.runs)
    print(f"  {samples} sampled fingers, all sources, flexing: {wall:.3f} s wall, {cpu:.3f} s CPU "
          f"(target <= 1 s), median of {args.runs}")
    wall, cpu = median_seconds(lambda: mc.analyse(finger, tol, samples, 0), max(args.runs // 2, 1))
    print(f"  the whole analysis of {samples} (all sources, then each alone): {wall:.3f} s wall, "
          f"{cpu:.3f} s CPU")
    spec = design.tolerances
    wall, cpu = median_seconds(lambda: mc.analyse(finger, tol, spec.samples, spec.seed), args.runs)
    print(f"  the build's default, {spec.samples} samples: {wall:.3f} s wall, {cpu:.3f} s CPU")
    result = mc.analyse(finger, tol, samples, 0)
    print(f"  RMS spread {result.rms_spread_mm:.3g} mm around the printed finger; "
          f"{result.outside_range} of {samples} left the statics' range")
    for source in result.sources:
        print(f"    {source.name:14s} {source.rms_spread_mm:7.3g} mm alone, {100 * source.share:4.1f} %")
    widest = int(np.argmax(result.semi_axes_mm[:, 0]))
    print(f"  widest 95 % ellipse at {finger.force_n[widest]:.3g} N: "
          f"{result.semi_axes_mm[widest, 0]:.3g} x {result.semi_axes_mm[widest, 1]:.3g} mm")


if __name__ == "__main__":
    main()

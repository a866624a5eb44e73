"""Time the constant-stiffness fit and the forward simulation behind it.

    python bench/bench_fit.py [--runs 5]

Reference finger (7 modules, l = 13 mm, h = 6 mm, links 14 mm), tendon force
0 -> 1 N. Prints the median wall time of:

- ``fit_stiffness`` on 50 samples (target: under 2 s on a 2-core machine), for an
  exactly reachable path (the first synergy's) and for the logarithmic spiral
  that constant stiffness can only approximate (the worst case: every start,
  refinement and routing flip runs), in both match modes;
- a forward simulation of 1,000 force samples, equilibrium
  (``solve_joint_angles_rad``) plus fingertip (target: under 10 ms).

Each figure is the median of ``--runs`` runs (the forward simulation: 20x as
many) after one warm-up run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from fabgen.mechanics.fit import fit_stiffness
from fabgen.mechanics.ik import fingertip_pose
from fabgen.mechanics.statics import fingertip_mm, solve_joint_angles_rad

N, L_MM, H_MM, LINK_MM = 7, 13.0, 6.0, 14.0
FIRST_SYNERGY = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])


def median_seconds(work, runs: int) -> float:
    work()  # warm-up
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def spiral(force: np.ndarray, r0=140.0, b=0.2) -> np.ndarray:
    t, t0 = np.pi * force, -np.arctan(b)
    pole = np.array([N * (L_MM + LINK_MM), 0.0]) - r0 * np.array([np.cos(t0), np.sin(t0)])
    r = r0 * np.exp(-b * t)
    return pole + r[:, None] * np.stack([np.cos(t0 + t), np.sin(t0 + t)], axis=1)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs

    force = np.linspace(0.0, 1.0, 50)
    flexures = np.full(N, L_MM)
    synergy = fingertip_mm(solve_joint_angles_rad(FIRST_SYNERGY, np.ones(N), force, L_MM, H_MM),
                           L_MM, LINK_MM)
    targets = {"first-synergy path": synergy, "log spiral": spiral(force)}
    print(f"fit_stiffness, {N} joints, {force.size} samples (target < 2 s), median of {runs}:")
    for name, xy in targets.items():
        for match in ("points", "path"):
            fit = fit_stiffness(xy, force, flexures, H_MM, LINK_MM, match=match)
            seconds = median_seconds(
                lambda xy=xy, match=match: fit_stiffness(xy, force, flexures, H_MM, LINK_MM,
                                                         match=match), runs)
            print(f"  {name:<19} {match:<6} {seconds:6.3f} s   (RMS {fit.rms_error_mm:.3g} mm)")

    many = np.linspace(0.0, 1.0, 1000)

    def forward_statics():
        fingertip_mm(solve_joint_angles_rad(FIRST_SYNERGY, np.ones(N), many, L_MM, H_MM), L_MM, LINK_MM)

    def forward_vectorised():
        fingertip_pose(solve_joint_angles_rad(FIRST_SYNERGY, np.ones(N), many, L_MM, H_MM),
                       L_MM, LINK_MM)

    def equilibrium_only():
        solve_joint_angles_rad(FIRST_SYNERGY, np.ones(N), many, L_MM, H_MM)

    print(f"forward simulation, {many.size} force samples (target < 10 ms), median of {20 * runs}:")
    for name, work in (("equilibrium + statics.fingertip_mm", forward_statics),
                       ("equilibrium + ik.fingertip_pose", forward_vectorised),
                       ("equilibrium alone", equilibrium_only)):
        print(f"  {name:<36} {1e3 * median_seconds(work, 20 * runs):6.2f} ms")


if __name__ == "__main__":
    main()

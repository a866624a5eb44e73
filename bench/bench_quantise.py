"""The quantisation-aware infill search (issue 11): its errors and its cost.

    python bench/bench_quantise.py [--runs 5]

Prints, for every template and for a design from each fingertip test target
(``tests/data/fingertip_*.csv`` on the template's finger, ``fit-material``), the
RMS and worst fingertip error (mm) of the continuous design, of plain rounding
and of the lattice point the search chose; then the two targets of the issue:

- the template's post-quantisation RMS at least 5x below plain rounding's 0.92 mm;
- a path made by a printable design (every infill a whole percent inside Table I)
  printed within 0.05 mm RMS, with the force free and fixed;

and the search's own time on the 7-joint template (target <= 0.3 s): the median of
``--runs`` runs after a warm-up, wall and CPU (the machine is shared: the CPU time
moves much less with the load), beside ``import numpy`` as the floor.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fabgen.design import load_design, parse_design  # noqa: E402
from fabgen.materials.mapping import stiffness_at  # noqa: E402
from fabgen.mechanics.statics import solve_joint_angles_rad  # noqa: E402
from fabgen.solution import _quantised, _checked_target, solve_finger  # noqa: E402
from timing import median_seconds  # noqa: E402

TEMPLATES = ROOT / "templates"
PRINTABLE_INFILL = np.array([37.0, 45.0, 52.0, 41.0, 60.0, 66.0, 83.0])
PRINTABLE_SIDES = np.array([1, 1, 1, -1, 1, 1, 1])


def designs(folder: Path) -> list[Path]:
    """Every template, and a fingertip design per test target (written into ``folder``)."""
    for item in TEMPLATES.iterdir():
        if item.is_file():
            shutil.copy(item, folder / item.name)
    out = sorted(folder.glob("*.yaml"))
    text = (TEMPLATES / "fingertip-first-synergy.yaml").read_text()
    for csv in sorted((ROOT / "tests" / "data").glob("fingertip_*.csv")):
        shutil.copy(csv, folder / csv.name)
        path = folder / f"target-{csv.stem}.yaml"
        path.write_text(text.replace("first-synergy-fingertip.csv", csv.name)
                        .replace("name: fingertip-first-synergy", f"name: {csv.stem.replace('_', '-')}"))
        out.append(path)
    return out


def errors(path: Path) -> str:
    design = load_design(path)
    s = solve_finger(design, design.fingers[0])
    return " | ".join(f"{name} {p.rms_error_mm:8.3g} {p.max_error_mm:8.3g}" for name, p in (
        ("continuous", s.designed), ("rounded", s.rounded), ("lattice", s.quantised)))


def printable(scale: str) -> float:
    design = load_design(TEMPLATES / "soft-sixthfinger.yaml")
    s = solve_finger(design, design.fingers[0])
    k = stiffness_at(design.material.table, PRINTABLE_INFILL, design.material.mapping)
    force = np.linspace(0.0, 1.0, 31)
    tip = s.chain.tip_pose_mm(solve_joint_angles_rad(s.chain, k, PRINTABLE_SIDES, force))[0]
    rows = ", ".join(f"[{f:.6f}, {x:.9f}, {y:.9f}]" for f, (x, y) in zip(force, tip))
    text = (TEMPLATES / "fingertip-first-synergy.yaml").read_text().replace(
        "first-synergy-fingertip.csv   # rows f_n, x_mm, y_mm (optionally phi_rad)", f"[{rows}]")
    text = text.replace("actuation: {scale: fit-material}", f"actuation: {scale}")
    made = parse_design(text, TEMPLATES / "printable.yaml")
    return solve_finger(made, made.fingers[0]).quantised.rms_error_mm


def search_seconds(runs: int) -> tuple[float, float]:
    """Median wall and CPU time of the lattice search alone on the template."""
    design = load_design(TEMPLATES / "soft-sixthfinger.yaml")
    finger = design.fingers[0]
    s = solve_finger(design, finger)
    checked = _checked_target(finger, s.chain)
    ranges = np.array([[4.693, 46.052]] * 7)
    plain = s.infill

    return median_seconds(lambda: _quantised(finger, s.chain, checked, s.tables, ranges, design,
                                             s.stiffness.sides, plain, s.scaling), runs)


def floor_seconds(runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import numpy"], check=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    print("fingertip error RMS and max (mm): continuous design | plain rounding | lattice point")
    with tempfile.TemporaryDirectory() as folder:
        for path in designs(Path(folder)):
            print(f"  {path.stem:36s} {errors(path)}")
    design = load_design(TEMPLATES / "soft-sixthfinger.yaml")
    s = solve_finger(design, design.fingers[0])
    print(f"template: plain rounding {s.rounded.rms_error_mm:.3g} mm -> lattice "
          f"{s.quantised.rms_error_mm:.3g} mm RMS, {s.rounded.rms_error_mm / s.quantised.rms_error_mm:.0f}x "
          "(target >= 5x below 0.92 mm)")
    for scale in ("{scale: fit-material}", "{scale: fixed-force, max_force_n: 1.0}"):
        print(f"printable design's path, {scale}: {printable(scale):.3g} mm RMS (target <= 0.05 mm)")
    wall, cpu = search_seconds(args.runs)
    print(f"search on the 7-joint template, median of {args.runs}: {wall:.3f} s wall, {cpu:.3f} s CPU "
          f"(target <= 0.3 s); floor `python -c 'import numpy'` {floor_seconds(args.runs):.3f} s")


if __name__ == "__main__":
    main()

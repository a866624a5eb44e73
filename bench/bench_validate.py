"""Time `fabgen validate` on the template's output: whole process and in process.

    python bench/bench_validate.py [--runs 5]

Target: under 2 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEMPLATE = ROOT / "templates" / "soft-sixthfinger.yaml"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    from fabgen.pipeline import build, validate

    with tempfile.TemporaryDirectory() as out:
        folder = build(TEMPLATE, out).out_dir
        command = [sys.executable, "-m", "fabgen", "validate", str(folder), "-q"]
        whole = []
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
            whole.append(time.perf_counter() - start)
        inside = []
        for _ in range(runs):
            start = time.perf_counter()
            report = validate(folder)
            inside.append(time.perf_counter() - start)
    print(f"fabgen validate {folder.name}: {len(report.results)} checks, median of {runs} runs")
    print(f"  whole process   {statistics.median(whole):.3f} s   (target < 2 s)")
    print(f"  in process      {statistics.median(inside):.3f} s")


if __name__ == "__main__":
    main()

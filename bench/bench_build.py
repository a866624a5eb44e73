"""Time `fabgen build` of the template as a whole process, and the share spent importing.

    python bench/bench_build.py [--runs 7]

Prints the median wall time of the whole command, of a process that only
imports what the command imports, and of the build inside the process. The
target is under 1 s whole process for the 7-module template on a 2-core machine.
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
IMPORTS = ("import fabgen.cli, fabgen.pipeline, fabgen.design, fabgen.geometry, "
           "fabgen.export.stl, fabgen.export.jsondoc, fabgen.validation, yaml, rich.progress")


def wall(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=7)
    runs = parser.parse_args().runs
    with tempfile.TemporaryDirectory() as out:
        build = [sys.executable, "-m", "fabgen", "build", str(TEMPLATE), "-o", out, "-q"]
        imports = [sys.executable, "-c", IMPORTS]
        empty = [sys.executable, "-c", "pass"]
        wall(build)  # warm the file cache
        whole = statistics.median(wall(build) for _ in range(runs))
        only_imports = statistics.median(wall(imports) for _ in range(runs))
        interpreter = statistics.median(wall(empty) for _ in range(runs))
        from fabgen.pipeline import build as build_fn
        in_process = []
        for _ in range(runs):
            start = time.perf_counter()
            build_fn(TEMPLATE, out)
            in_process.append(time.perf_counter() - start)
    print(f"fabgen build {TEMPLATE.name}: median of {runs} runs")
    print(f"  whole process        {whole:.3f} s   (target < 1 s)")
    print(f"  interpreter start    {interpreter:.3f} s   ({100 * interpreter / whole:.0f} %)")
    print(f"  imports (incl. start) {only_imports:.3f} s   ({100 * only_imports / whole:.0f} %)")
    print(f"  build in process     {statistics.median(in_process):.3f} s   "
          f"({100 * statistics.median(in_process) / whole:.0f} %)")


if __name__ == "__main__":
    main()

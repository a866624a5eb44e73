"""Time each hostile design input of tests/hostile.py: a whole `fabgen build` process per case.

    python bench/bench_hostile.py [--runs 3]

Each case runs under the same 300 MB address-space cap as tests/test_hostile.py and must
be refused (exit 2) in under 2 s. The bare `python -c "import numpy, manifold3d"` is printed
as the floor: a refusal costs the start-up plus a little.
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
sys.path.insert(0, str(ROOT / "tests"))

from hostile import CASES, run  # noqa: E402

TARGET_S = 2.0


def _seconds(action) -> float:
    start = time.perf_counter()
    action()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=3)
    runs = parser.parse_args().runs
    floor = statistics.median(_seconds(lambda: subprocess.run(
        [sys.executable, "-c", "import numpy, manifold3d"], check=True)) for _ in range(runs))
    print(f"hostile design inputs, median of {runs} whole processes (target < {TARGET_S:g} s)")
    print(f"  {'floor: import numpy, manifold3d':<44} {floor:6.3f} s")
    slow = []
    for case, (make, _) in CASES.items():
        times, codes = [], set()
        for _ in range(runs):
            with tempfile.TemporaryDirectory() as folder:
                design = make(Path(folder))
                start = time.perf_counter()
                codes.add(run(design, Path(folder)).returncode)
                times.append(time.perf_counter() - start)
        median = statistics.median(times)
        flag = "" if median < TARGET_S and codes == {2} else "  <-- over target or not exit 2"
        if flag:
            slow.append(case)
        print(f"  {case:<44} {median:6.3f} s   exit {','.join(map(str, sorted(codes)))}{flag}")
    print(f"{len(CASES) - len(slow)} of {len(CASES)} cases refused under {TARGET_S:g} s")


if __name__ == "__main__":
    main()

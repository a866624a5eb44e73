"""Time each hostile input of tests/hostile.py: a whole `fabgen build` or `fabgen validate` process.

    python bench/bench_hostile.py [--runs 3]

Each design case runs under the same 300 MB address-space cap as tests/test_hostile.py and
must be refused (exit 2); each tampered build folder is validated under its cap (200 MB for
the zip bombs) and must answer with its exit code; every answer in under 2 s. The bare
`python -c "import numpy, manifold3d"` is printed as the floor, and a `fabgen validate` of
the untouched build as the cost of validating a whole finger (172 checks).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from hostile import (AT_CAPS, CASES, ENV, VALIDATE_CASES, _limited, good_build, run,  # noqa: E402
                     run_validate)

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
        slow += _row(case, times, codes, 2)
    with tempfile.TemporaryDirectory() as built:
        good = good_build(Path(built))
        print(f"tampered build folders, `fabgen validate`, median of {runs}, and the peak memory")
        times = [_seconds(lambda: run_validate(good)) for _ in range(runs)]
        print(f"  {'the untouched build (172 checks)':<44} {statistics.median(times):6.3f} s")
        for case, (make, arguments, code, _, memory) in VALIDATE_CASES.items():
            times, codes, peaks = [], set(), []
            for _ in range(runs):
                with tempfile.TemporaryDirectory() as folder:
                    target = make(Path(folder), good)
                    start = time.perf_counter()
                    status, peak_mb = _peak(target, arguments, memory)
                    times.append(time.perf_counter() - start)
                    codes.add(status)
                    peaks.append(peak_mb)
            slow += _row(case, times, codes, code, f"   {max(peaks):4.0f} MB (cap {memory >> 20} MB)")
        print("at validate's caps (checked, not refused: no time target), peak memory of the process")
        for case, (make, arguments, code, _, memory) in AT_CAPS.items():
            with tempfile.TemporaryDirectory() as folder:
                target = make(Path(folder), good)
                start = time.perf_counter()
                status, peak_mb = _peak(target, arguments, memory)
                print(f"  {case:<44} {time.perf_counter() - start:6.3f} s   exit {status}   "
                      f"{peak_mb:5.0f} MB (cap {memory >> 20} MB)")
                if status != code:
                    slow.append(case)
    total = len(CASES) + len(VALIDATE_CASES)
    print(f"{total - len(slow)} of {total} cases answered as they must under {TARGET_S:g} s")


def _peak(folder: Path, arguments, memory: int) -> tuple[int, float]:
    """Exit code and peak resident memory (MB) of one ``fabgen validate`` process."""
    child = subprocess.Popen([sys.executable, "-m", "fabgen", "validate", str(folder), *arguments],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
                             preexec_fn=_limited(memory))
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    return child.returncode, usage.ru_maxrss / 1024


def _row(case: str, times: list[float], codes: set[int], code: int, memory: str = "") -> list[str]:
    median = statistics.median(times)
    flag = "" if median < TARGET_S and codes == {code} else f"  <-- over target or not exit {code}"
    print(f"  {case:<44} {median:6.3f} s   exit {','.join(map(str, sorted(codes)))}{memory}{flag}")
    return [case] if flag else []


if __name__ == "__main__":
    main()

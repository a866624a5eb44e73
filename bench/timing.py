"""The benchmarks' one timing rule: the median of several runs after a warm-up, wall and CPU time.

The machine is shared: the CPU time of the process moves much less with the load than the wall
time, so both are printed.
"""

from __future__ import annotations

import statistics
import time


def median_seconds(work, runs: int) -> tuple[float, float]:
    """Median wall and CPU time (s) of ``runs`` calls of ``work`` after one warm-up call."""
    work()
    wall, cpu = [], []
    for _ in range(runs):
        start, clock = time.perf_counter(), time.process_time()
        work()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - clock)
    return statistics.median(wall), statistics.median(cpu)

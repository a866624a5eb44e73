"""Throughput of ``fabgen sweep`` on its engines, and what an engine costs per design.

    python bench/bench_sweep.py [--designs 100]

A grid of ``--designs`` (a multiple of 10) variants of the first-synergy template (flexure length
by tendon offset, every one of them builds) runs

- in a plain loop in this process (``fabgen.sweep.task.evaluate`` one design
  after another: no engine, no table), the floor;
- through ``run_sweep`` on the process pool with 1 and with 2 workers;
- through ``run_sweep`` on a Dask LocalCluster of 2 single-threaded workers.

Printed: wall time, designs per second, and the overhead per design against
the plain loop (warmed, run before and after the engines, the mean):
``(wall × workers - loop) / designs``, the time a worker spends per design
beyond the build itself, the engine's start included. Wall time on a shared
machine moves with the other work, so the CPU time of the whole process tree
(this process and every process under it, sampled by psutil every 0.1 s) is
printed too, and the overhead in CPU: ``(CPU - loop's CPU) / designs``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fabgen.sweep import load_sweep, run_sweep  # noqa: E402
from fabgen.sweep.task import Task, evaluate  # noqa: E402


def grid(folder: Path, designs: int) -> Path:
    """A sweep file of 10 flexure lengths by ``designs / 10`` tendon offsets, beside the template."""
    for path in list((ROOT / "templates").glob("*.csv")) + [ROOT / "templates" / "soft-sixthfinger.yaml"]:
        shutil.copy(path, folder / path.name)
    lengths = [11 + 0.25 * i for i in range(10)]
    # 5 to 6 mm: every wall at least checks.min_wall_mm (the anchor's is the first to go, above 6)
    offsets = [5 + 1.0 * i / max(1, designs // 10 - 1) for i in range(max(1, designs // 10))]
    path = folder / "bench.yaml"
    path.write_text("fabgen_sweep: 1\nname: bench\nbase: soft-sixthfinger.yaml\ngrid:\n"
                    f"  module.tendon.offset_mm: {[round(h, 4) for h in offsets]}\n"
                    f"  module.flexure.length_mm: {lengths}\n")
    return path


class TreeCPU:
    """CPU seconds (user + system) of this process and all its descendants while it runs."""

    def __enter__(self):
        import psutil

        self.me, self.seen, self.done = psutil.Process(), {}, threading.Event()
        self.start = self._own()
        self.thread = threading.Thread(target=self._poll, daemon=True)
        self.thread.start()
        return self

    def _own(self) -> float:
        t = self.me.cpu_times()
        return t.user + t.system

    def _poll(self) -> None:
        import psutil

        while not self.done.wait(0.1):
            for child in self.me.children(recursive=True):
                try:
                    t = child.cpu_times()
                    self.seen[child.pid] = t.user + t.system
                except psutil.Error:
                    continue

    def __exit__(self, *exc) -> None:
        self.done.set()
        self.thread.join()
        self.cpu_s = self._own() - self.start + sum(self.seen.values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=100)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep_file = grid(folder, args.designs)
        sweep = load_sweep(sweep_file)
        n = len(sweep.designs)
        print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
        tasks = [Task(str(sweep.base), d.key, d.overrides) for d in sweep.designs]
        evaluate(tasks[0])  # warm: the lazy imports (scipy, manifold3d) are the loop's, once
        start = time.perf_counter()
        with TreeCPU() as cpu:
            rows = [evaluate(task) for task in tasks]
        loop, loop_cpu = time.perf_counter() - start, cpu.cpu_s
        outcomes = {r.outcome for r in rows}
        print(f"{n} designs ({', '.join(sorted(outcomes))}); median build in the loop "
              f"{sorted(r.build_s for r in rows)[n // 2]:.3f} s\n")
        engines = []
        for label, workers, dask in (("process pool", 1, None), ("process pool", 2, None),
                                     ("Dask LocalCluster", 2, "local")):
            out = folder / f"out-{label.split()[0]}-{workers}"
            start = time.perf_counter()
            with TreeCPU() as cpu:
                result = run_sweep(sweep_file, out, workers=workers, dask=dask)
            wall = time.perf_counter() - start
            assert result.ran == n and sum(result.outcomes.values()) == n
            engines.append((label, workers, wall, cpu.cpu_s))
        start = time.perf_counter()
        with TreeCPU() as cpu:
            for task in tasks:
                evaluate(task)
        loop = (loop + time.perf_counter() - start) / 2  # the plain loop before and after
        loop_cpu = (loop_cpu + cpu.cpu_s) / 2
        print("| engine | workers | wall (s) | designs/s | overhead per design, wall (ms) | CPU (s) "
              "| overhead per design, CPU (ms) |")
        print("|---|---|---|---|---|---|---|")
        print(f"| plain loop | 1 | {loop:.1f} | {n / loop:.2f} | — | {loop_cpu:.1f} | — |")
        for label, workers, wall, cpu_s in engines:
            overhead = (wall * workers - loop) / n
            print(f"| {label} | {workers} | {wall:.1f} | {n / wall:.2f} | {1000 * overhead:.0f} | "
                  f"{cpu_s:.1f} | {1000 * (cpu_s - loop_cpu) / n:.0f} |")
        print(f"\n(the plain loop: the mean of its runs before and after the engines) "
              f"load average at the end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

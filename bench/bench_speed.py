"""Whole-process speed and memory of fabgen, against the targets of the code-health issue.

    python bench/bench_speed.py [--runs 5]

Each figure is the median of ``--runs`` whole processes on this machine,
printed beside the floor measured in the same run: a process that only imports
numpy and manifold3d. Later work re-runs this and keeps the template build
within 0.15 s of the figure recorded in the closing note of the code-health
issue, or says why.

| what | target |
|---|---|
| template build, everything included | <= 0.45 s |
| fabgen validate on its output | <= 0.35 s |
| a 5-finger x 7-module hand | <= 1.2 s |
| a 50-module finger | <= 1.0 s |
| peak RSS of the template build | <= 150 MB |

It also prints the build time against the module count (7, 15, 30, 50), so the
cost per module can be read off.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TEMPLATE = ROOT / "templates" / "soft-sixthfinger.yaml"
TARGETS = {"build": 0.45, "validate": 0.35, "hand": 1.2, "long": 1.0, "rss": 150.0}


CPU = {}  # command -> median CPU time (user + system), printed beside the wall time


def run(command: list[str]) -> tuple[float, float, int, float]:
    """Wall time (s), peak RSS (MB), exit code and CPU time (s) of one whole process."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    elapsed = time.perf_counter() - start
    process.stderr.close()
    return (elapsed, usage.ru_maxrss / 1024.0, os.waitstatus_to_exitcode(status),
            usage.ru_utime + usage.ru_stime)


def median_run(command: list[str], runs: int) -> tuple[float, float]:
    """Median wall time and peak RSS of ``runs`` processes (after one warm-up); fails loudly.

    The median CPU time goes to :data:`CPU`: on a loaded machine it moves much less than
    the wall time, so it shows what a change did while other work runs.
    """
    code = run(command)[2]
    if code != 0:
        detail = subprocess.run(command, capture_output=True, text=True).stderr.strip().splitlines()
        raise SystemExit(f"{' '.join(command[2:])}: exit {code}: {detail[-1] if detail else ''}")
    samples = [run(command) for _ in range(runs)]
    CPU[tuple(command)] = statistics.median(s[3] for s in samples)
    return statistics.median(s[0] for s in samples), statistics.median(s[1] for s in samples)


def fabgen(*args: str) -> list[str]:
    return [sys.executable, "-m", "fabgen", *args]


def joint_trajectory(n: int, samples: int = 21) -> str:
    """A joint trajectory that a constant, graded stiffness makes (linear tendon model, eq. 12)."""
    k = np.geomspace(1.0, 4.0, n)  # inside Table I's 9.8x span
    force = np.linspace(0.0, 1.0, samples)
    h = 6.0
    total = 1.2  # rad of total curl at full force
    q = force[:, None] * h / k[None, :]
    q *= total / q[-1].sum()
    return "\n".join(",".join(f"{v:.9g}" for v in (f, *row)) for f, row in zip(force, q)) + "\n"


def design(folder: Path, fingers: int, modules: int) -> Path:
    (folder / f"q{modules}.csv").write_text(joint_trajectory(modules))
    rows = "\n".join(
        f"  - {{name: f{i}, modules: {modules}, tendon_model: linear,\n"
        f"     target: {{joint_trajectory: q{modules}.csv}}}}" for i in range(fingers))
    path = folder / f"hand-{fingers}x{modules}.yaml"
    path.write_text(f"fabgen: 1\nname: hand-{fingers}x{modules}\nfingers:\n{rows}\n")
    return path


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    work = Path(tempfile.mkdtemp(prefix="fabgen-bench-"))
    try:
        floor_command = [sys.executable, "-c", "import numpy, manifold3d"]
        floor, _ = median_run(floor_command, runs)
        out = work / "out"
        commands = {"build": fabgen("build", str(TEMPLATE), "-o", str(out), "-q"),
                    "validate": fabgen("validate", str(out / "soft-sixthfinger"), "-q"),
                    "hand": fabgen("build", str(design(work, 5, 7)), "-o", str(out), "-q")}
        build, rss = median_run(commands["build"], runs)
        validate, _ = median_run(commands["validate"], runs)
        hand, _ = median_run(commands["hand"], runs)
        per_module = {}
        for modules in (7, 15, 30, 50):
            commands[modules] = fabgen("build", str(design(work, 1, modules)), "-o", str(out), "-q")
            try:
                per_module[modules] = median_run(commands[modules], runs)[0]
            except SystemExit as error:
                per_module[modules] = str(error)
        commands["long"], commands["floor"] = commands[50], floor_command
    finally:
        shutil.rmtree(work, ignore_errors=True)

    cpu = {key: CPU[tuple(command)] for key, command in commands.items() if tuple(command) in CPU}

    def row(what: str, value: float | str, key: str, unit: str = "s") -> None:
        if isinstance(value, str):
            print(f"  {what:<38} {value}")
            return
        verdict = "ok" if value <= TARGETS[key] else "over"
        print(f"  {what:<38} {value:7.3f} {unit}   target <= {TARGETS[key]:g} {unit}  {verdict}"
              + (f"   (CPU {cpu[key]:.3f} s)" if key in cpu else ""))

    print(f"fabgen speed: median of {runs} whole processes (wall time; CPU time beside it)")
    print(f"  {'floor: import numpy, manifold3d':<38} {floor:7.3f} s"
          f"{'':32}(CPU {cpu['floor']:.3f} s)")
    row("template build, everything included", build, "build")
    row("fabgen validate on its output", validate, "validate")
    row("5-finger x 7-module hand", hand, "hand")
    row("50-module finger", per_module[50], "long")
    row("peak RSS of the template build", rss, "rss", "MB")
    print("  build time by module count (one finger, linear tendon, joint target):")
    for modules, value in per_module.items():
        print(f"    {modules:>3} modules  " + (f"{value:.3f} s   (CPU {cpu[modules]:.3f} s)"
                                           if not isinstance(value, str) else value))


if __name__ == "__main__":
    main()

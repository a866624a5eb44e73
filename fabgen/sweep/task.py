"""One design of a sweep, run in a worker: load it with its overrides, build it, make its row.

:func:`evaluate` is what every engine runs (a process of the pool, a Dask
worker): a plain function of a picklable :class:`Task`, that never raises for
a design that goes wrong, so one failure never stops the sweep. The worker
reads the base design and its files by path: a Dask cluster needs them on a
file system its workers share (as SLURM and Kubernetes clusters usually mount).
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ChecksFailed, FieldError
from .rows import Row


@dataclass(frozen=True)
class Task:
    base: str  # the base design's path
    key: str
    overrides: tuple[tuple[str, Any], ...]
    parts_dir: str | None = None  # write the design's files under parts_dir/<key>/ (--write-parts)


def _metrics(solutions, manifests) -> dict:
    """The row's results; for a hand the worst finger's (the largest error, force and spread)."""
    infill = [float(p) for s in solutions for p in s.infill.infill_pct]
    spread = [m.tolerance for m in manifests if m.tolerance is not None]
    worst = max(spread, key=lambda t: t.rms_spread_mm, default=None)
    return {"rms_error_mm": max(s.quantised.rms_error_mm for s in solutions),
            "max_error_mm": max(s.quantised.max_error_mm for s in solutions),
            "required_force_n": max(float(s.scaling.max_force_n) for s in solutions),
            "infill_min_pct": min(infill), "infill_max_pct": max(infill),
            "tolerance_rms_mm": worst.rms_spread_mm if worst else None,
            "tolerance_dominant": worst.sources[0].name if worst and worst.sources else ""}


def evaluate(task: Task) -> Row:
    """The design's row: built, refused, failed checks, or error; never raises for the design."""
    start = time.perf_counter()
    row = dict(key=task.key, overrides=task.overrides)
    with warnings.catch_warnings():
        if not sys.warnoptions:  # as the CLI: no numpy RuntimeWarning reaches the user
            warnings.simplefilter("ignore", RuntimeWarning)
        _run(task, row)
    return Row(build_s=time.perf_counter() - start, **row)


def _run(task: Task, row: dict) -> None:
    from ..design.overrides import overridden_design
    from ..pipeline import build_design, design_files

    try:
        design = overridden_design(task.base, task.overrides)
        if task.parts_dir is None:
            _, solutions, manifests = design_files(design, report=False)
        else:
            built = build_design(design, Path(task.parts_dir) / task.key, report=False)
            solutions, manifests = built.solutions, built.manifests
        row.update(outcome="built", **_metrics(solutions, manifests))
    except ChecksFailed as error:
        row.update(outcome="failed checks", message=str(error))
    except FieldError as error:
        row.update(outcome="refused", message=str(error))
    except Exception as error:  # noqa: BLE001 - a design's failure is its row, never the sweep's end
        row.update(outcome="error", message=f"{type(error).__name__}: {error}")

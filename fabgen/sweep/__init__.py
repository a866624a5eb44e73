"""``fabgen sweep``: build every design of a grid or list of overrides, one row each in ``sweep.csv``.

:func:`run_sweep` reads the sweep file (:mod:`.spec`), skips the designs whose
rows ``sweep.csv`` already holds, runs the rest on an engine (:mod:`.engines`:
the process pool, or Dask) and appends each row the moment it arrives
(:mod:`.rows`, through :func:`fabgen.pipeline.append_line`: one ``write``
per row). A sweep killed at any point and started again loses no row and
repeats none. When every design has its row, the table is rewritten in the
sweep's order (atomically), so the same sweep gives the same table, timing
aside, whichever engine ran it.
"""

from __future__ import annotations

import csv
import os
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..errors import DesignError
from .rows import Row, header, read_table, row_line
from .spec import Sweep, load_sweep
from .task import Task

SweepProgress = Callable[[int, int, Row | None], None]  # (done, total, the row that just arrived)


def no_progress(done: int, total: int, row: Row | None) -> None:
    return None


@dataclass(frozen=True)
class SweepResult:
    table: Path  # sweep.csv
    sweep: Sweep
    ran: int  # designs built by this call
    skipped: int  # rows that were already in the table
    outcomes: dict[str, int]  # of every row in the table


def _start_table(path: Path, sweep: Sweep) -> dict[str, str]:
    """The rows already written (by key); writes the header of a new table."""
    from ..pipeline import write_file

    columns = header(sweep.paths)
    if not path.exists():
        write_file(path, ",".join(columns).encode() + b"\n")  # header cells are plain names
        return {}
    try:
        table = read_table(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as error:
        raise DesignError("", f"{path}: cannot read the sweep's table to resume it: {error}") from None
    if table.header != columns:
        raise DesignError("", f"{path} has other columns than this sweep's: move it away to start "
                              "again, or give --out another folder")
    keys = {d.key for d in sweep.designs}
    foreign = [k for k in table.lines if k not in keys]
    if foreign:
        raise DesignError("", f"{path} holds {len(foreign)} row(s) of another sweep (the base design "
                              "or the overrides changed): move it away to start again")
    if table.torn:
        write_file(path, (",".join(columns) + "\n" + "".join(table.lines.values())).encode())
    return table.lines


def run_sweep(sweep_path: str | Path, out_dir: str | Path = "out", workers: int | None = None,
              dask: str | None = None, write_parts: bool = False,
              progress: SweepProgress = no_progress) -> SweepResult:
    """Every design of the sweep, one row each in ``out_dir/<sweep name>/sweep.csv``.

    ``workers``: processes (default: the CPUs); ``dask``: a scheduler's address,
    or ``"local"`` for a LocalCluster of ``workers`` processes; ``write_parts``:
    also write each built design's files under ``designs/<key>/``.
    """
    from ..pipeline import append_line, write_file
    from . import engines

    sweep = load_sweep(sweep_path)
    table = Path(out_dir) / sweep.name / "sweep.csv"
    workers = max(1, workers or os.cpu_count() or 1)
    done = _start_table(table, sweep)
    parts = str(table.parent / "designs") if write_parts else None
    todo = [Task(str(sweep.base), d.key, d.overrides, parts) for d in sweep.designs if d.key not in done]
    total = len(sweep.designs)
    progress(len(done), total, None)
    if todo:
        window = engines.WINDOW_PER_WORKER * workers
        if dask is None:
            rows = engines.run(engines.process_pool(workers), todo, window,
                               new_pool=lambda: engines.process_pool(workers))
            _collect(rows, table, sweep, done, progress, append_line)
        else:
            with engines.dask_executor(dask, workers) as executor:
                _collect(engines.run(executor, todo, window), table, sweep, done, progress, append_line)
    ordered = [done[d.key] for d in sweep.designs]
    write_file(table, (",".join(header(sweep.paths)) + "\n" + "".join(ordered)).encode("utf-8"))
    column = 1 + len(sweep.paths)
    outcomes: dict[str, int] = {}
    for cells in csv.reader(ordered):
        outcomes[cells[column]] = outcomes.get(cells[column], 0) + 1
    return SweepResult(table=table, sweep=sweep, ran=len(todo), skipped=total - len(todo),
                       outcomes=outcomes)


def _collect(rows, table: Path, sweep: Sweep, done: dict, progress, append_line) -> None:
    """Append each row as it arrives; the engine is shut down however this ends."""
    total = len(sweep.designs)
    with closing(rows):
        for row in rows:
            line = row_line(row, sweep.paths)
            append_line(table, line)
            done[row.key] = line
            progress(len(done), total, row)


__all__ = ["Row", "Sweep", "SweepResult", "load_sweep", "run_sweep"]

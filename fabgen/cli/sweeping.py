"""``fabgen sweep``: every design of a sweep file, one row each (see :mod:`fabgen.sweep`)."""

from __future__ import annotations

from pathlib import Path

import typer

from . import _command, _console, _line, app


@app.command("sweep")
def sweep_cli(
    sweep: Path = typer.Argument(..., help="sweep.yaml: a base design and a grid or list of overrides"),
    out_dir: Path = typer.Option(Path("out"), "--out", "-o", help="output root"),
    workers: int = typer.Option(None, "--workers", "-w", min=1,
                                help="worker processes (default: the CPUs)"),
    dask: str = typer.Option(None, "--dask", metavar="ADDRESS|local",
                             help="run on a Dask scheduler, or on a LocalCluster (local)"),
    write_parts: bool = typer.Option(False, "--write-parts",
                                     help="also write each design's files under designs/<key>/"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display"),
) -> None:
    """Build every design of a sweep; one row per design in sweep.csv (resumes where it stopped)."""
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeRemainingColumn)

    from ..sweep import run_sweep

    out = _console()
    with _command() as err:
        columns = (TextColumn("{task.description:<28}"), BarColumn(), MofNCompleteColumn(),
                   TimeRemainingColumn())
        counts: dict[str, int] = {}
        with Progress(*columns, console=err, transient=True,
                      disable=quiet or not err.is_terminal) as bar:
            task = bar.add_task("starting", total=None)

            def progress(done: int, total: int, row) -> None:
                if row is not None:
                    counts[row.outcome] = counts.get(row.outcome, 0) + 1
                text = ", ".join(f"{n} {outcome}" for outcome, n in counts.items()) or "sweeping"
                bar.update(task, description=text, completed=done, total=total)

            result = run_sweep(sweep, out_dir, workers, dask, write_parts, progress)
        summary = ", ".join(f"{n} {outcome}" for outcome, n in result.outcomes.items())
        _line(out, f"{len(result.sweep.designs)} designs: {summary} ({result.ran} run now, "
                   f"{result.skipped} already in the table)")
        _line(out, f"wrote {result.table}")

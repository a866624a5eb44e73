"""The ``fabgen`` command: a thin typer layer over :mod:`fabgen.pipeline`.

Only this module prints or exits. Errors fabgen raises on purpose become one
line on stderr and their exit code (2 for a bad design); anything else is a bug
and keeps its traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from .errors import FabgenError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_show_locals=False,
                  help="Design tendon-driven soft fingers and export print-ready parts.")
err = Console(stderr=True, highlight=False)
out = Console(highlight=False)


def _version(value: bool) -> None:
    if value:
        from . import __version__

        out.print(f"fabgen {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="print the version and exit"),
) -> None:
    """Design tendon-driven soft fingers and export print-ready parts."""


def _warn(solution) -> None:
    for warning in solution.warnings:
        err.print(f"[bold yellow]warning:[/] {escape(solution.finger.name)}: {escape(warning)}",
                  soft_wrap=True)


def _fail(error: Exception, code: int) -> None:
    err.print(f"[bold red]error:[/] {escape(str(error))}", soft_wrap=True)
    raise typer.Exit(code)


@app.command("build")
def build_cli(
    design: Path = typer.Argument(..., help="design.yaml"),
    out_dir: Path = typer.Option(Path("out"), "--out", "-o", help="output root"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display"),
    report: bool = typer.Option(None, "--report/--no-report",
                                help="draw the report (default: for fingertip targets)"),
) -> None:
    """Solve the design; write STL parts, 3MF plates, slicer profiles and a manifest per finger."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from .pipeline import build

    columns = (TextColumn("{task.description:<32}"), BarColumn(), MofNCompleteColumn())
    try:
        with Progress(*columns, console=err, transient=True, disable=quiet) as bar:
            task = bar.add_task("loading design", total=1)

            def progress(what: str, done: int, total: int) -> None:
                bar.update(task, description=what, completed=done, total=total)

            result = build(design, out_dir, progress, report=report)
    except FabgenError as error:
        _fail(error, error.exit_code)
    except OSError as error:
        _fail(error, 1)
    for solution in result.solutions:
        name = solution.finger.name
        out.print(f"{name}: {solution.finger.n_joints} joints, tendon force "
                  f"{solution.scaling.max_force_n:.3g} N, fingertip RMS error "
                  f"{solution.quantised.rms_error_mm:.3g} mm after quantisation")
        _warn(solution)
    out.print(f"wrote {len(result.files)} files to {result.out_dir}")


@app.command("solve")
def solve_cli(design: Path = typer.Argument(..., help="design.yaml")) -> None:
    """Print the joint table (stiffness, routing, infill) without building meshes."""
    from rich import box
    from rich.table import Table

    from .pipeline import solve

    try:
        with err.status("solving"):
            loaded, solutions = solve(design)
    except FabgenError as error:
        _fail(error, error.exit_code)
    for s in solutions:
        table = Table(title=f"{loaded.name} / {s.finger.name}: {s.finger.tendon_model} tendon, "
                            f"{loaded.material.table.name}, {s.infill.mapping} (k in N·mm/rad)",
                      box=box.SIMPLE_HEAD, show_edge=False, collapse_padding=True)
        for header in ("joint", "routing", "k", "eq.9", "Δ%", "infill%", "k@infill", "CV",
                       "skipped"):
            table.add_column(header, justify="right", no_wrap=True)
        for i in range(s.finger.n_joints):
            spread = s.stiffness.spread[i]
            k, k9 = s.stiffness_nmm_per_rad[i], s.eq9_nmm_per_rad[i]
            table.add_row(str(i + 1), s.stiffness.routing[i], f"{k:.3f}", f"{k9:.3f}",
                          f"{100 * (k9 - k) / k:+.2f}", f"{s.infill.infill_pct[i]:g}",
                          f"{s.infill.stiffness_quantised_nmm_per_rad[i]:.3f}",
                          f"{spread.cv:.1e}", str(spread.samples_left_out))
        out.print(table)
        out.print(f"{s.method}: tendon force {s.scaling.max_force_n:.4g} N; fingertip RMS error "
                  f"{s.designed.rms_error_mm:.3g} mm designed, "
                  f"{s.quantised.rms_error_mm:.3g} mm after quantisation "
                  f"(max {s.quantised.max_error_mm:.3g} mm)")
        if s.fit is not None:
            out.print("fit sensitivity of the fingertip to each joint's log-stiffness (mm): "
                      + ", ".join(f"{v:.3g}" for v in s.fit.sensitivity_mm))
            if s.fit.poorly_determined:
                out.print("poorly determined by the path (their infill matters little): joints "
                          + ", ".join(str(i + 1) for i in s.fit.poorly_determined))
        _warn(s)


@app.command("report")
def report_cli(
    folder: Path = typer.Argument(..., help="a build's output folder: out/<design> or one finger's"),
) -> None:
    """Re-draw every finger's report from its manifest, without rebuilding meshes."""
    from .pipeline import report

    try:
        written = report(folder)
    except FabgenError as error:
        _fail(error, error.exit_code)
    except OSError as error:
        _fail(error, 1)
    out.print(f"wrote {len(written)} report files under {folder}")


@app.command("validate")
def validate_cli(
    folder: Path = typer.Argument(..., help="a build's output folder: out/<design> or one finger's"),
    json_path: Path = typer.Option(None, "--json", help="write every measured figure as JSON"),
    junit_path: Path = typer.Option(None, "--junit", help="write JUnit XML (one test case per check)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="print only failures and the summary"),
) -> None:
    """Check meshes, dimensions, walls, tendon path, fit and motion. Exit 1 when any check fails."""
    from rich import box
    from rich.table import Table

    from .pipeline import validate

    try:
        report = validate(folder, json_path, junit_path)
    except FabgenError as error:
        _fail(error, error.exit_code)
    except OSError as error:
        _fail(error, 2)
    table = Table(box=box.SIMPLE_HEAD, show_edge=False, collapse_padding=True)
    for header in ("", "finger", "item", "check", "measured", "required"):
        table.add_column(header, overflow="fold")
    for r in report.ordered():
        if quiet and r.passed:
            continue
        mark = "[green]ok[/]" if r.passed else "[bold red]FAIL[/]"
        table.add_row(mark, r.finger, r.item, r.check, r.measured, "" if r.passed else r.required)
    if table.row_count:
        out.print(table)
    out.print(f"{len(report.results)} checks, {len(report.failures)} failed")
    if not report.passed:
        raise typer.Exit(1)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

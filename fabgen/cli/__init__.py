"""The ``fabgen`` command: a thin typer layer over :mod:`fabgen.pipeline`.

Only this package prints or exits (`calibrate` and `sweeping` add their commands).

**Exit codes**, one rule for every command:

- 0: done (``validate``: every check passed);
- 1: the work ran and failed: a check failed (a ``validate`` FAIL, a build whose
  own checks fail), a part could not be made or exported, or an ``OSError``
  while writing or running (a full disk, an output folder one may not write to);
- 2: the input cannot be used: a bad design (``DesignError``, ``SolveError``),
  or a build folder or manifest that cannot be read (``ValidationInputError``).
  Input that cannot be read is turned into one of these where it is read, so an
  ``OSError`` that reaches this module is always exit 1.

An error is one line on stderr, ``error: <message>``, with nothing before it.
Anything else is a bug and keeps its traceback.

**Output.** In a terminal: tables, and a progress display on stderr. In a pipe or
a file: plain lines that never wrap (a grep for a part's name finds it) and no
progress display. There ``validate`` prints one line per failed check,
``FAIL <finger>/<item> <check>: <measured> (required <required>)``, and the
passing checks as a count unless ``--verbose`` lists them too (``ok ...``).

**Warnings.** No numpy ``RuntimeWarning`` (overflow, invalid value) reaches the
user: the inputs that cause them are refused where they are read, and the
commands run with ``RuntimeWarning`` ignored unless Python's own ``-W`` option
says otherwise (``python -W error::RuntimeWarning -m fabgen ...`` makes each one
an error, to find its source).
"""

from __future__ import annotations

import sys
import warnings
from contextlib import contextmanager
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import FabgenError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_show_locals=False,
                  help="Design tendon-driven soft fingers and export print-ready parts.")
#: width a console lays tables out to when it writes to a pipe or file: never wrap
PIPE_WIDTH = 10_000


def _is_terminal(stream) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


def _console(stderr: bool = False) -> Console:
    """A console on the current stdout or stderr (CliRunner swaps them per invocation)."""
    stream = sys.stderr if stderr else sys.stdout
    terminal = _is_terminal(stream)
    return Console(file=stream, force_terminal=terminal, no_color=not terminal, highlight=False,
                   emoji=False, soft_wrap=True, width=None if terminal else PIPE_WIDTH)


def _one_line(text: object) -> str:
    return " ".join(str(text).splitlines())


def _line(console: Console, text: str) -> None:
    """One plain line (no markup), whatever characters it holds."""
    console.print(_one_line(text), markup=False)


@contextmanager
def _command():
    """Run a command: fabgen's errors and OSError become one line and their exit code."""
    err = _console(stderr=True)
    with warnings.catch_warnings():
        if not sys.warnoptions:
            warnings.simplefilter("ignore", RuntimeWarning)
        try:
            yield err
        except FabgenError as error:
            _fail(err, error, error.exit_code)
        except OSError as error:
            _fail(err, error, 1)


def _fail(err: Console, error: Exception, code: int) -> None:
    err.print(f"[bold red]error:[/] {escape(_one_line(error))}")
    raise typer.Exit(code)


def _warn(err: Console, solution) -> None:
    for warning in solution.warnings:
        err.print(f"[bold yellow]warning:[/] {escape(solution.finger.name)}: {escape(_one_line(warning))}")


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        _console().print(f"fabgen {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="print the version and exit"),
) -> None:
    """Design tendon-driven soft fingers and export print-ready parts."""


@app.command("build")
def build_cli(
    design: Path = typer.Argument(..., help="design.yaml"),
    out_dir: Path = typer.Option(Path("out"), "--out", "-o", help="output root"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display"),
    report: bool = typer.Option(None, "--report/--no-report",
                                help="draw the report (default: for fingertip targets)"),
    jobs: int = typer.Option(0, "--jobs", "-j", min=0,
                             help="processes to build the fingers in (0: one per CPU)"),
) -> None:
    """Solve the design; write STL parts, 3MF plates, slicer profiles and a manifest per finger."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ..pipeline import build

    out = _console()
    with _command() as err:
        columns = (TextColumn("{task.description:<32}"), BarColumn(), MofNCompleteColumn())
        with Progress(*columns, console=err, transient=True,
                      disable=quiet or not err.is_terminal) as bar:
            task = bar.add_task("loading design", total=1)

            def progress(what: str, done: int, total: int) -> None:
                bar.update(task, description=what, completed=done, total=total)

            result = build(design, out_dir, progress, report=report, jobs=jobs)
        for solution in result.solutions:
            _line(out, f"{solution.finger.name}: {solution.finger.n_joints} joints, tendon force "
                       f"{solution.printed.max_force_n:.3g} N, fingertip RMS error "
                       f"{solution.quantised.rms_error_mm:.3g} mm after quantisation")
            _line(out, f"{solution.finger.name}: {_errors_text(solution)}")
            _line(out, f"{solution.finger.name}: {_loads_text(solution)}")
            _warn(err, solution)
        _line(out, f"wrote {len(result.files)} files to {result.out_dir}")


@app.command("solve")
def solve_cli(design: Path = typer.Argument(..., help="design.yaml")) -> None:
    """Print the joint table (stiffness, routing, infill) without building meshes."""
    from ..pipeline import joint_play, solve

    out = _console()
    with _command() as err:
        if err.is_terminal:
            with err.status("solving"):
                loaded, solutions = solve(design)
        else:
            loaded, solutions = solve(design)
        for s in solutions:
            _print_solution(out, loaded, s)
            play = joint_play(loaded, s)
            _line(out, "play from the fit per joint (rad): " + ", ".join(f"{p:.4f}" for p in play.per_joint_rad)
                  + f"; it can move the fingertip {play.tip_at_rest_mm:.3g} mm at rest, "
                    f"{play.tip_at_full_force_mm:.3g} mm at full force")
            if play.pin_limit_per_joint_rad is not None:
                _line(out, "however loose the slots print, the pins hold each joint within "
                           f"{max(play.pin_limit_per_joint_rad):.4f} rad (the fingertip within "
                           f"{play.pin_limit_tip_at_rest_mm:.3g} mm at rest, "
                           f"{play.pin_limit_tip_at_full_force_mm:.3g} mm at full force)")
            _warn(err, s)


def _errors_text(s) -> str:
    """The fingertip errors of the continuous design, plain rounding and the printed lattice
    point (and, with friction, the printed finger letting the tendon out): RMS / max."""
    parts = [("continuous", s.designed), ("plain rounding", s.rounded), ("printed", s.quantised)]
    if s.chain.friction_mu > 0 and s.extending is not None:
        parts.append(("extending", s.extending))
    return "fingertip error RMS/max " + ", ".join(
        f"{name} {p.rms_error_mm:.3g}/{p.max_error_mm:.3g} mm" for name, p in parts if p is not None)


def _loads_text(s) -> str:
    """The parts' weight, the grasp at full tendon force and the actuator it needs."""
    parts = []
    if s.weights is not None:
        parts.append(f"weighs {s.weights.masses.total_g:.3g} g ({s.weights.masses.moving_g:.3g} g moving)")
    if s.loads is not None:
        for g in s.loads.grasps:
            if g.tendon_force_n.size:
                parts.append(f"grasp at sample {g.sample} {g.magnitude_n[-1]:.3g} N at "
                             f"{g.tendon_force_n[-1]:.3g} N")
        a = s.loads.actuator
        parts.append(f"spool {a.spool_radius_mm:g} mm {a.torque_nmm:.3g} N·mm, {a.rotation_deg:.0f}°, "
                     f"{a.peak_power_w:.2g} W closing in {a.closing_time_s:g} s")
    return "; ".join(parts)


def _print_solution(out: Console, design, s) -> None:
    """One finger's joint table and its summary lines."""
    from rich import box
    from rich.table import Table

    _line(out, f"{design.name} / {s.finger.name}: {s.finger.tendon_model} tendon, "
               f"{design.material.table.name}, {s.infill.mapping} (k in N·mm/rad)")
    table = Table(box=box.SIMPLE_HEAD, show_edge=False, collapse_padding=True)
    for header in ("joint", "routing", "k", "eq.9", "Δ%", "infill%", "rounded%", "k@infill", "CV",
                   "skipped"):
        table.add_column(header, justify="right", no_wrap=True)
    for i in range(s.finger.n_joints):
        spread = s.stiffness.spread[i]
        k, k9 = s.stiffness_nmm_per_rad[i], s.eq9_nmm_per_rad[i]
        table.add_row(str(i + 1), str(s.stiffness.routing[i]), f"{k:.3f}", f"{k9:.3f}",
                      f"{100 * (k9 - k) / k:+.2f}", f"{s.infill.infill_pct[i]:g}",
                      f"{s.infill.infill_rounded_pct[i]:g}",
                      f"{s.infill.stiffness_quantised_nmm_per_rad[i]:.3f}",
                      f"{spread.cv:.1e}", str(spread.samples_left_out))
    out.print(table)
    _line(out, f"{s.method}: tendon force {s.printed.max_force_n:.4g} N; fingertip RMS error "
              f"{s.designed.rms_error_mm:.3g} mm designed, "
              f"{s.quantised.rms_error_mm:.3g} mm after quantisation "
              f"(max {s.quantised.max_error_mm:.3g} mm)")
    _line(out, _errors_text(s))
    _line(out, _loads_text(s))
    if s.fit is not None:
        _line(out, "fit sensitivity of the fingertip to each joint's log-stiffness (mm): "
                  + ", ".join(f"{v:.3g}" for v in s.fit.sensitivity_mm))
        if s.fit.poorly_determined:
            _line(out, "poorly determined by the path (their infill matters little): joints "
                      + ", ".join(str(i + 1) for i in s.fit.poorly_determined))
        if s.fit.runner_up is not None:
            _line(out, "runner-up routing " + "".join("+" if v > 0 else "-" for v in s.fit.runner_up.sides)
                      + f" (+ straight, - switched): {s.fit.runner_up.rms_error_mm:.3g} mm RMS")


@app.command("tolerance")
def tolerance_cli(
    design: Path = typer.Argument(..., help="design.yaml"),
    samples: int = typer.Option(None, "--samples", "-n",
                                help="sampled fingers (default: the design's tolerances.samples)"),
    seed: int = typer.Option(None, "--seed", help="random seed (default: tolerances.seed)"),
) -> None:
    """Sample the fabrication errors (infill, thickness, play, friction, table scatter) of each
    printed finger: its fingertip spread, 95 % ellipses and which tolerance dominates."""
    from ..pipeline import tolerance

    out = _console()
    with _command() as err:
        if err.is_terminal:
            with err.status("sampling"):
                fingers = tolerance(design, samples, seed)
        else:
            fingers = tolerance(design, samples, seed)
        for finger in fingers:
            _print_tolerance(out, finger)


def _print_tolerance(out: Console, finger) -> None:
    """One finger's tolerance summary: the spread, the ranking and the largest ellipse, in lines."""
    record, name = finger.record, finger.solution.finger.name
    _line(out, f"{name}: {record.samples} sampled fingers (seed {record.seed}), fingertip RMS spread "
               f"{record.rms_spread_mm:.3g} mm around the printed finger"
               + (f"; {record.outside_range} left the statics' range and are left out"
                  if record.outside_range else ""))
    for rank, source in enumerate(record.sources, start=1):
        _line(out, f"{name}: {rank}. {source.name}: {source.rms_spread_mm:.3g} mm RMS alone "
                   f"({100 * source.share:.0f} % of the variance): {source.spread}")
    widest = max(range(len(record.ellipses)), key=lambda k: record.ellipses[k].semi_axes_mm[0])
    e = record.ellipses[widest]
    _line(out, f"{name}: widest 95 % ellipse at {finger.solution.force_n[widest]:.3g} N: semi-axes "
               f"{e.semi_axes_mm[0]:.3g} x {e.semi_axes_mm[1]:.3g} mm about ({e.centre_mm[0]:.4g}, "
               f"{e.centre_mm[1]:.4g}) mm")


@app.command("report")
def report_cli(
    folder: Path = typer.Argument(..., help="a build's output folder: out/<design> or one finger's"),
) -> None:
    """Re-draw every finger's report from its manifest, without rebuilding meshes."""
    from ..pipeline import report

    out = _console()
    with _command():
        written = report(folder)
        _line(out, f"wrote {len(written)} report files under {folder}")


@app.command("validate")
def validate_cli(
    folder: Path = typer.Argument(..., help="a build's output folder: out/<design> or one finger's"),
    json_path: Path = typer.Option(None, "--json", help="write every measured figure as JSON"),
    junit_path: Path = typer.Option(None, "--junit", help="write JUnit XML (one test case per check)"),
    quiet: bool = typer.Option(False, "--quiet", "-q",
                               help="in a terminal, list only the failed checks"),
    verbose: bool = typer.Option(False, "--verbose", "-v",
                                 help="in a pipe or file, list the passed checks too"),
    strict: bool = typer.Option(False, "--strict",
                                help="fail on files in a finger's folder that its manifest does not list"),
) -> None:
    """Check meshes, dimensions, walls, tendon path, fit and motion. Exit 1 when any check fails."""
    from ..pipeline import validate

    out = _console()
    with _command() as err:
        report = validate(folder, json_path, junit_path, strict=strict)
        for warning in report.warnings:
            err.print(f"[bold yellow]warning:[/] {escape(_one_line(warning))}")
        shown = [r for r in report.ordered() if not r.passed or (verbose if not out.is_terminal
                                                                  else not quiet)]
        if not (out.is_terminal and _check_table(out, shown)):
            for r in shown:
                required = "" if r.passed else f" (required {r.required})"
                where = f"{r.finger}/{r.item}" if r.finger else r.item
                _line(out, f"{'ok' if r.passed else 'FAIL'} {where} {r.check}: "
                           f"{r.measured}{required}")
        _line(out, f"{len(report.results)} checks, {len(report.failures)} failed")
    if not report.passed:
        raise typer.Exit(1)


def _check_table(out: Console, results) -> bool:
    """The checks as a table whose names never fold; False when the terminal is too narrow."""
    from rich import box
    from rich.table import Table

    names = ("finger", "item", "check")
    widths = [max(len(n), *(len(getattr(r, n)) for r in results)) for n in names] if results else []
    if not results or sum(widths) + 4 * 3 + 30 > out.width:
        return False
    table = Table(box=box.SIMPLE_HEAD, show_edge=False, collapse_padding=True)
    table.add_column("", no_wrap=True)
    for header, width in zip(names, widths):
        table.add_column(header, no_wrap=True, min_width=width)
    table.add_column("measured", ratio=2, overflow="fold")
    table.add_column("required", ratio=1, overflow="fold")
    for r in results:
        mark = "[green]ok[/]" if r.passed else "[bold red]FAIL[/]"
        table.add_row(mark, *(escape(getattr(r, n)) for n in names), escape(r.measured),
                      "" if r.passed else escape(r.required))
    out.print(table)
    return True


def _progress_bar(err: Console, quiet: bool):
    """A progress display on stderr in a terminal (none in a pipe), and its update function."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    bar = Progress(TextColumn("{task.description:<32}"), BarColumn(), MofNCompleteColumn(), console=err,
                   transient=True, disable=quiet or not err.is_terminal)
    task = bar.add_task("loading design", total=1)
    return bar, lambda what, done, total: bar.update(task, description=what, completed=done, total=total)


from . import calibrate as _calibrate, sweeping as _sweeping  # noqa: E402, F401 (they add commands)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

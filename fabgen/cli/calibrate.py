"""``fabgen calibrate``: coupons, fit, friction, photo (see :mod:`fabgen.pipeline.calibrating`)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from . import _command, _console, _line, _one_line, _progress_bar, app

calibrate_app = typer.Typer(no_args_is_help=True, help=(
    "Measure your printer's own stiffness table: print coupons, hang weights, photograph, fit."))
app.add_typer(calibrate_app, name="calibrate")


def _levels(text: str) -> tuple[float, ...]:
    from ..errors import FieldError

    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise FieldError("--infill", f"must be percentages separated by commas, got {text[:40]!r}") from None


def _warn_lines(err: Console, warnings) -> None:
    for warning in warnings:
        err.print(f"[bold yellow]warning:[/] {escape(_one_line(warning))}")


@calibrate_app.command("coupons")
def coupons_cli(
    design: Path = typer.Argument(..., help="design.yaml"),
    infill: str = typer.Option("20,35,50,65,80,100", "--infill", help="infill levels, % (comma separated)"),
    repeats: int = typer.Option(2, "--repeats", help="coupons per level"),
    out_dir: Path = typer.Option(None, "--out", "-o", help="folder to write (default out/<design>-coupons)"),
    printer: str = typer.Option("not stated", "--printer", help="your printer, recorded in the table"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display"),
) -> None:
    """Write printable stiffness and friction coupons, their plates, manifest and instruction sheet."""
    from ..pipeline import calibrate_coupons

    out = _console()
    with _command() as err:
        bar, progress = _progress_bar(err, quiet)
        with bar:
            written = calibrate_coupons(design, out_dir, _levels(infill), repeats, printer, progress)
        for c in written.result.manifest.stiffness:
            loads = sorted({s.mass_g for s in c.steps if s.mass_g > 0})
            _line(out, f"{c.id}: {c.infill_pct:g} % infill, hole {c.arm_mm:g} mm, masses "
                       f"{loads[0]:g}-{loads[-1]:g} g, expected k {c.expected_stiffness_nmm_per_rad:.3g} N·mm/rad")
        _warn_lines(err, written.warnings)
        _line(out, f"wrote {len(written.files)} files to {written.files[0].parent if written.files else out_dir}; "
                   "start with instructions.html")


@calibrate_app.command("fit")
def fit_cli(
    measurements: Path = typer.Argument(..., help="measurements.csv (one row per reading)"),
    coupons: Path = typer.Option(..., "--coupons", help="the folder fabgen calibrate coupons wrote"),
    out: Path = typer.Option(Path("my-tpu.csv"), "--out", "-o", help="the material table to write"),
    filament: str = typer.Option(..., "--filament", help="the filament, recorded in the table"),
    date: str = typer.Option(None, "--date", help="YYYY-MM-DD for the table (default SOURCE_DATE_EPOCH, else today)"),
) -> None:
    """Fit k per coupon (large-angle model) and per infill level; write the table, fits and report."""
    from ..pipeline import calibrate_fit

    out_console = _console()
    with _command() as err:
        written = calibrate_fit(measurements, coupons, out, filament, date)
        for lv in written.result.levels:
            _line(out_console, f"{lv.infill_pct:g} %: k = {lv.stiffness_nmm_per_rad:.4g} ± {lv.k_sd_nmm_per_rad:.2g} "
                               f"N·mm/rad (n {lv.n}, R² {lv.r2:.4f}, hysteresis {lv.hysteresis_deg:.2f} deg), "
                               f"{lv.ratio_to_table1:.2f}x Table I")
        _warn_lines(err, written.warnings)
        _line(out_console, f"wrote {', '.join(str(p) for p in written.files)}")


@calibrate_app.command("friction")
def friction_cli(
    readings: Path = typer.Argument(..., help="friction.csv: channel, wrap_deg, mass_g, pull_g"),
    coupons: Path = typer.Option(..., "--coupons", help="the folder fabgen calibrate coupons wrote"),
    out: Path = typer.Option(Path("friction-mu.csv"), "--out", "-o", help="the coefficients to write"),
) -> None:
    """Fit the tendon's friction coefficient per channel type (capstan: mu = ln(T2/T1) / wrap)."""
    from ..pipeline import calibrate_friction

    out_console = _console()
    with _command() as err:
        written = calibrate_friction(readings, coupons, out)
        for r in written.result:
            _line(out_console, f"{r.channel}: mu = {r.mu:.4f} ± {r.mu_se:.2g} (n {r.n}, R² {r.r2:.3f})")
        _warn_lines(err, written.warnings)
        _line(out_console, f"wrote {out}")


@calibrate_app.command("photo")
def photo_cli(
    images: list[Path] = typer.Argument(..., help="photos of coupons, both marker pads in view"),
    coupons: Path = typer.Option(None, "--coupons", help="the coupon folder (names the coupons)"),
    out: Path = typer.Option(Path("angles.csv"), "--out", "-o", help="the angles to write"),
    annotated: Path = typer.Option(None, "--annotated", help="folder of annotated photos (default <out>-annotated)"),
) -> None:
    """Read each lever's angle from its two ArUco markers (needs the optional photo extra, OpenCV)."""
    from ..pipeline import calibrate_photo

    out_console = _console()
    with _command():
        written = calibrate_photo(images, out, coupons, annotated)
        for image, coupon, clamp, _, angle in written.result:
            _line(out_console, f"{image}: {coupon or f'markers {clamp}/{clamp + 1}'}: {angle:.2f} deg")
        _line(out_console, f"wrote {out} and {len(written.files) - 1} annotated photos")

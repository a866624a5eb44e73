"""``fabgen calibrate``: coupons, fits, friction and photos, written through :mod:`.writing`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


from ..design import load_design
from ..fabrication import Progress, no_progress


from .writing import _write_file, _write_tree


COUPON_MANIFEST_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class Written:
    """What a calibration command wrote, and what it found."""

    files: tuple[Path, ...]
    result: object  # the stage's record: CouponFiles, Calibration, friction or photo results
    warnings: tuple[str, ...] = ()


def calibrate_coupons(design_path: str | Path, out_dir: str | Path | None = None,
                      infill_pct=None, repeats: int | None = None, printer: str = "not stated",
                      progress: Progress = no_progress) -> Written:
    """``fabgen calibrate coupons``: the coupon folder (default ``out/<design>-coupons``)."""
    from ..calibration.coupons import coupon_files
    from ..calibration.plan import DEFAULT_INFILL_PCT, DEFAULT_REPEATS, CouponRequest

    design = load_design(design_path)
    request = CouponRequest(tuple(infill_pct) if infill_pct is not None else DEFAULT_INFILL_PCT,
                            repeats if repeats is not None else DEFAULT_REPEATS, printer)
    made = coupon_files(design, request, progress)
    target = Path(out_dir) if out_dir is not None else Path("out") / f"{design.name}-coupons"
    _write_tree(target, made.files)
    return Written(tuple(target / r for r in sorted(made.files)), made, made.manifest.warnings)


def _coupons(folder: str | Path):
    """The coupon manifest of a ``calibrate coupons`` folder, and its bytes."""
    from ..calibration.coupons import MANIFEST_NAME
    from ..design.reading import read_text
    from ..manifest.coupons import read_coupon_manifest

    path = Path(folder) / MANIFEST_NAME
    data = read_text(path, "--coupons", COUPON_MANIFEST_BYTES).encode("utf-8")
    return read_coupon_manifest(data, str(path)), data


def calibrate_fit(measurements: str | Path, coupons_dir: str | Path, out: str | Path, filament: str,
                  date: str | None = None) -> Written:
    """``fabgen calibrate fit``: the material table, ``<stem>-fits.csv`` and ``<stem>-report.png/.svg``."""
    from ..calibration.fit import calibrate
    from ..calibration.measurements import read_measurements
    from ..calibration.table import (checked_text, fits_bytes, report_plot, sha256, table_bytes,
                                    table_date)

    filament, day = checked_text(filament, "--filament"), table_date(date)
    manifest, manifest_bytes = _coupons(coupons_dir)
    readings = read_measurements(Path(measurements), manifest)
    calibration = calibrate(readings, manifest)
    out = Path(out)
    files = {out: table_bytes(calibration, manifest, filament, day, readings.sha256, sha256(manifest_bytes)),
             out.with_name(f"{out.stem}-fits.csv"): fits_bytes(calibration)}
    for fmt, data in report_plot(calibration, readings).items():
        files[out.with_name(f"{out.stem}-report.{fmt}")] = data
    for path, data in files.items():
        _write_file(path, data)
    return Written(tuple(files), calibration, calibration.warnings)


def calibrate_friction(readings: str | Path, coupons_dir: str | Path, out: str | Path) -> Written:
    """``fabgen calibrate friction``: mu per channel type, as CSV."""
    from ..calibration.friction import fit_friction, friction_bytes, friction_warnings
    from ..calibration.measurements import read_friction

    manifest, _ = _coupons(coupons_dir)
    read = read_friction(Path(readings), manifest)
    results = fit_friction(read, manifest)
    _write_file(Path(out), friction_bytes(results, manifest, read.sha256))
    return Written((Path(out),), results, friction_warnings(results))


def calibrate_photo(images, out: str | Path, coupons_dir: str | Path | None = None,
                    annotated_dir: str | Path | None = None) -> Written:
    """``fabgen calibrate photo``: ``angle_deg`` per coupon seen in each photo, and annotated copies."""
    from ..calibration.photo import photo_files

    manifest = _coupons(coupons_dir)[0] if coupons_dir is not None else None
    out = Path(out)
    table, annotated, rows = photo_files([Path(p) for p in images], manifest)
    target = Path(annotated_dir) if annotated_dir is not None else out.with_name(f"{out.stem}-annotated")
    _write_tree(target, annotated)
    _write_file(out, table)
    return Written((out, *(target / name for name in sorted(annotated))), rows)

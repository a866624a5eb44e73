"""The files ``fabgen calibrate fit`` writes: the material table, the per-coupon fits, the report.

The table is in the form ``material.flexure`` reads
(:func:`fabgen.materials.parse_table`): ``infill_pct, stiffness_nmm_per_rad,
k_sd, n, method``, no modulus, lateral or torsional column (bending coupons
cannot measure them), and a header that records what it holds for: the
coupons' flexure (``# geometry:``), their printer, nozzle, layer height,
pattern and walls (from the coupon manifest), the filament (given on the
command line), the date, and the SHA-256 of the measurements and of the
coupon manifest. ``# print_settings:`` says all of it on one line; a build
with the table copies that line into its manifest.

**The date** is the one input that is not in a file: ``--date`` gives it;
without it, ``SOURCE_DATE_EPOCH`` (the reproducible-builds convention) when
set, else today. The same measurements, coupons, filament and date give the
same bytes.
"""

from __future__ import annotations

import datetime
import hashlib
import math
import os

import numpy as np

from ..errors import FieldError
from ..export.calibration_plot import CalibrationPlot, export_calibration_plot
from ..export.calibration_table import export_csv
from ..manifest.coupons import CouponManifest
from ..materials import builtin_table, scale_to_geometry, stiffness_at
from .fit import METHOD, Calibration

TABLE_COLUMNS = ("infill_pct", "stiffness_nmm_per_rad", "k_sd", "n", "method")
FIT_COLUMNS = ("coupon_id", "infill_pct", "readings", "stiffness_nmm_per_rad", "stiffness_se_nmm_per_rad",
               "loading_nmm_per_rad", "unloading_nmm_per_rad", "hysteresis_deg", "offset_deg", "r2",
               "max_residual_deg")


def checked_text(text: str, option: str) -> str:
    """A one-line value for the header (``--filament``, a printer name)."""
    if not text or not text.isprintable() or len(text) > 80:
        raise FieldError(option, f"must be one line of 1 to 80 printable characters, got {text[:40]!r}")
    return text


def table_date(given: str | None, environ=os.environ) -> str:
    """``--date`` (YYYY-MM-DD), else ``SOURCE_DATE_EPOCH``, else today (UTC)."""
    if given is not None:
        try:
            return datetime.date.fromisoformat(given).isoformat()
        except ValueError:
            raise FieldError("--date", f"must be a date YYYY-MM-DD, got {given[:40]!r}") from None
    epoch = environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None:
        try:
            return datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc).date().isoformat()
        except (ValueError, OverflowError, OSError):
            raise FieldError("SOURCE_DATE_EPOCH", f"must be seconds since 1970, got {epoch[:40]!r}") from None
    return datetime.datetime.now(datetime.timezone.utc).date().isoformat()


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def print_settings_line(m: CouponManifest, filament: str, date: str) -> str:
    p = m.printing
    return (f"printer {p.printer}; nozzle {p.nozzle_mm:g} mm; layer height {p.layer_height_mm:g} mm; "
            f"{p.pattern} infill; {p.walls} wall(s); filament {filament}; measured {date} with fabgen "
            f"calibrate ({METHOD})")


def table_bytes(c: Calibration, m: CouponManifest, filament: str, date: str,
                measurements_sha256: str, coupons_sha256: str) -> bytes:
    """The material table (see the module docstring)."""
    g, p = c.geometry, m.printing
    comments = (
        "fabgen calibration table: joint stiffness of the coupons' flexures against infill",
        f"geometry: length_mm={g.length_mm:g} thickness_mm={g.thickness_mm:g} width_mm={g.width_mm:g}",
        f"print_settings: {print_settings_line(m, filament, date)}",
        f"printer: {p.printer}", f"nozzle_mm: {p.nozzle_mm:g}", f"layer_height_mm: {p.layer_height_mm:g}",
        f"pattern: {p.pattern}", f"walls: {p.walls}", f"filament: {filament}", f"date: {date}",
        f"measurements_sha256: {measurements_sha256}", f"coupons_sha256: {coupons_sha256}",
        f"method {METHOD}: k of each coupon from the large-angle model (clamped flexure, rigid lever, its own",
        "weight), mean over the n coupons of a level; k_sd their sample standard deviation (with one",
        "coupon: the fit's standard error). No modulus, lateral or torsional column: bending cannot",
        "measure them, and a build with this table says so.",
    )
    rows = [(lv.infill_pct, lv.stiffness_nmm_per_rad, lv.k_sd_nmm_per_rad, lv.n, lv.method) for lv in c.levels]
    return export_csv(TABLE_COLUMNS, rows, comments)


def _finite(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def fits_bytes(c: Calibration) -> bytes:
    """One row per coupon: its k, the fit's standard error, loading / unloading, hysteresis, R²."""
    rows = []
    for r in c.coupons:
        residual = np.degrees(np.abs(r.fit.residual_rad))
        rows.append((r.coupon.id, r.coupon.infill_pct, len(r.rows), r.fit.stiffness_nmm_per_rad,
                     _finite(r.fit.stiffness_se_nmm_per_rad), _finite(r.loading_nmm_per_rad),
                     _finite(r.unloading_nmm_per_rad), _finite(r.hysteresis_deg),
                     math.degrees(r.fit.offset_rad), _finite(r.fit.r2), float(residual.max())))
    return export_csv(FIT_COLUMNS, rows, ("per coupon: the fits behind the table (angles in degrees)",))


def report_plot(c: Calibration, readings) -> dict[str, bytes]:
    """The report figure (PNG and SVG): k against infill beside Table I (eq. 13), and the angles."""
    table1 = scale_to_geometry(builtin_table("tpu-table1"), c.geometry)
    dense = np.linspace(table1.infill_pct[0], table1.infill_pct[-1], 91)
    chosen = [readings.of(r.coupon.id) for r in c.coupons]
    measured = tuple(readings.angle_deg[i] for i in chosen)
    model = tuple(a + np.degrees(np.asarray(r.fit.residual_rad)) for a, r in zip(measured, c.coupons))
    g = c.geometry
    data = CalibrationPlot(
        title=f"k against infill: {len(c.coupons)} coupons, flexure {g.length_mm:g} x {g.thickness_mm:g} "
              f"x {g.width_mm:g} mm",
        infill_pct=np.array([lv.infill_pct for lv in c.levels]),
        stiffness_nmm_per_rad=np.array([lv.stiffness_nmm_per_rad for lv in c.levels]),
        k_sd_nmm_per_rad=np.array([lv.k_sd_nmm_per_rad for lv in c.levels]),
        coupon_infill_pct=np.array([r.coupon.infill_pct for r in c.coupons]),
        coupon_stiffness_nmm_per_rad=np.array([r.fit.stiffness_nmm_per_rad for r in c.coupons]),
        reference_label="Table I, rescaled by eq. (13)", reference_infill_pct=dense,
        reference_nmm_per_rad=stiffness_at(table1, dense, "pchip"),
        model_angle_deg=model, measured_angle_deg=measured,
        coupon_labels=tuple(r.coupon.id for r in c.coupons), notes=c.warnings)
    return export_calibration_plot(data)

"""Reading the measurement CSVs: bounded, checked on load, every problem one line naming row and column.

Rows are counted as a spreadsheet counts them: the file's lines, the header
line included (row 1 when it comes first). Every cell is checked as it is
read, against the coupon manifest too; the first problem raises a
:class:`~fabgen.errors.FieldError` (exit 2) such as
``measurements.csv row 7, column angle_deg: must be 0 or more, got '-3'``.
Files are read through :func:`fabgen.design.reading.read_text`: regular files
of at most :data:`MAX_FILE_BYTES`, UTF-8; at most :data:`MAX_ROWS` rows.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design.reading import path_text, read_text
from ..errors import FieldError
from ..manifest.coupons import CouponManifest
from .sheet import FRICTION_COLUMNS, MEASUREMENT_COLUMNS

MAX_FILE_BYTES = 1024 * 1024
MAX_ROWS = 10_000
IGNORED_COLUMNS = ("image", "note")
"""Columns a measurement file may carry for the user (``calibrate photo`` writes ``image``)."""
LEVER_MASS_COLUMN = "lever_mass_g"
"""Optional: the lever as weighed, which replaces the manifest's (same value on every row of a coupon)."""
MAX_ANGLE_DEG = 89.0
"""Readings at or above this are outside the coupon model (the lever would point down)."""
MAX_WRAP_DEG = 1080.0
QUOTED_CHARS = 40


def _quoted(text: str) -> str:
    return repr(text[:QUOTED_CHARS]) + ("…" if len(text) > QUOTED_CHARS else "")


@dataclass(frozen=True)
class Table:
    """The checked cells of a CSV, by column, with each row's number."""

    source: str
    rows: tuple[int, ...]
    cells: dict[str, tuple[str, ...]]
    sha256: str  # of the file's text


class _Where:
    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, row: int, column: str, reason: str) -> FieldError:
        return FieldError(f"{self.source} row {row}, column {column}", reason)


def read_rows(path: Path, columns: tuple[str, ...], ignored: tuple[str, ...] = (),
              field: str = "measurements") -> Table:
    """The rows of a CSV with a header naming ``columns`` (any order; ``ignored`` ones allowed).

    ``field`` names the input in messages about the file as a whole (not found, too large).
    """
    source = path_text(Path(path).name)
    text = read_text(Path(path), field, MAX_FILE_BYTES)
    where = _Where(source)
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    rows: list[int] = []
    cells: list[list[str]] = []
    try:
        for record in reader:
            row = reader.line_num
            stripped = [c.strip() for c in record]
            if not any(stripped) or stripped[0].startswith("#"):
                continue
            if header is None:
                header = _header(stripped, columns, ignored, where, row)
                continue
            if len(stripped) != len(header):
                raise where.error(row, header[min(len(stripped), len(header) - 1)],
                                  f"expected {len(header)} cells ({', '.join(header)}), got {len(stripped)}")
            if len(rows) == MAX_ROWS:
                raise FieldError(source, f"more than {MAX_ROWS} rows")
            rows.append(row)
            cells.append(stripped)
    except csv.Error as error:
        raise FieldError(f"{source} row {reader.line_num}", f"not a CSV row ({error})") from None
    if header is None or not rows:
        raise FieldError(source, f"no readings: expected a header {','.join(columns)} and one row per reading")
    by_column = {name: tuple(c[i] for c in cells) for i, name in enumerate(header)}
    return Table(source, tuple(rows), {c: by_column[c] for c in header if c not in IGNORED_COLUMNS},
                 hashlib.sha256(text.encode("utf-8")).hexdigest())


def _header(cells: list[str], columns, ignored, where: _Where, row: int) -> list[str]:
    accepted = ", ".join(columns)
    unknown = [c for c in cells if c not in columns and c not in ignored]
    missing = [c for c in columns if c not in cells]
    if unknown or missing or len(set(cells)) != len(cells):
        problem = (f"unknown column {_quoted(unknown[0])}" if unknown else
                   f"lacks column {missing[0]}" if missing else "a column appears twice")
        optional = f", and optionally {', '.join(ignored)}" if ignored else ""
        raise FieldError(f"{where.source} row {row}",
                         f"header: {problem}; the columns are {accepted} (in any order{optional})")
    return cells


def number(text: str, where: _Where, row: int, column: str, low: float = 0.0, high: float = math.inf,
           low_open: bool = False, unit: str = "") -> float:
    """A finite number in ``[low, high]`` (``(low, high]`` when ``low_open``)."""
    if not text:
        raise where.error(row, column, "missing")
    try:
        value = float(text)
    except ValueError:
        raise where.error(row, column, f"{_quoted(text)} is not a number") from None
    if not math.isfinite(value):
        raise where.error(row, column, f"must be a finite number, got {_quoted(text)}")
    if value < low or (low_open and value == low):
        bound = f"more than {low:g}" if low_open else f"{low:g} or more"
        raise where.error(row, column, f"must be {bound}{unit}, got {_quoted(text)}")
    if value > high:
        raise where.error(row, column, f"must be at most {high:g}{unit}, got {_quoted(text)}")
    return value


@dataclass(frozen=True, eq=False)
class Readings:
    """Checked stiffness readings, one entry per row."""

    source: str
    rows: np.ndarray
    coupon_id: tuple[str, ...]
    arm_mm: np.ndarray
    mass_g: np.ndarray
    angle_deg: np.ndarray
    loading: np.ndarray  # bool: direction load (False: unload)
    hold_s: np.ndarray
    lever_mass_g: np.ndarray  # NaN where not given
    sha256: str = ""

    def of(self, coupon_id: str) -> np.ndarray:
        return np.flatnonzero(np.array([c == coupon_id for c in self.coupon_id]))


def _stiffness_row(t: Table, i: int, m: CouponManifest, where: _Where) -> tuple:
    row = t.rows[i]
    cid = t.cells["coupon_id"][i]
    coupon = m.coupon(cid)
    if coupon is None:
        known = ", ".join(c.id for c in m.stiffness[:8]) + (", ..." if len(m.stiffness) > 8 else "")
        raise where.error(row, "coupon_id", f"{_quoted(cid)} is not a coupon of the coupon manifest ({known})")
    infill = number(t.cells["infill_pct"][i], where, row, "infill_pct", 0, 100, low_open=True, unit=" %")
    if abs(infill - coupon.infill_pct) > 1e-6:
        raise where.error(row, "infill_pct", f"{infill:g} is not coupon {cid}'s infill ({coupon.infill_pct:g} %)")
    mass = number(t.cells["mass_g"][i], where, row, "mass_g", 0, 10_000, unit=" g")
    arm_text = t.cells["arm_mm"][i]
    reach = max(coupon.hole_distances_mm) + 10.0
    arm = 0.0 if (mass == 0 and not arm_text) else number(arm_text, where, row, "arm_mm", 0, reach, unit=" mm")
    if mass > 0 and arm == 0:
        raise where.error(row, "arm_mm", "must be more than 0 for a reading with a mass (the hole's distance "
                                         "from the lever's face)")
    angle = number(t.cells["angle_deg"][i], where, row, "angle_deg", 0, MAX_ANGLE_DEG, unit=" degrees")
    if mass > 0 and angle == 0:
        raise where.error(row, "angle_deg", "a loaded reading at angle 0: a mass bends the flexure (was the "
                                            "angle left out?)")
    direction = t.cells["direction"][i]
    if direction not in ("load", "unload"):
        raise where.error(row, "direction", f"must be load or unload, got {_quoted(direction)}")
    hold = number(t.cells["hold_s"][i], where, row, "hold_s", 0, 86_400, unit=" s")
    lever_text = t.cells.get(LEVER_MASS_COLUMN, ("",) * len(t.rows))[i]
    lever = number(lever_text, where, row, LEVER_MASS_COLUMN, 0, 10_000, low_open=True, unit=" g") \
        if lever_text else math.nan
    return cid, arm, mass, angle, direction == "load", hold, lever


def read_measurements(path: Path, manifest: CouponManifest) -> Readings:
    """The stiffness readings of ``path``, checked against ``manifest``.

    Besides each cell: every coupon read needs two readings or more at two
    masses or more (a zero-mass baseline and a load at least).
    """
    t = read_rows(path, MEASUREMENT_COLUMNS, IGNORED_COLUMNS + (LEVER_MASS_COLUMN,))
    where = _Where(t.source)
    parsed = [_stiffness_row(t, i, manifest, where) for i in range(len(t.rows))]
    readings = Readings(
        source=t.source, rows=np.array(t.rows), coupon_id=tuple(p[0] for p in parsed),
        arm_mm=np.array([p[1] for p in parsed]), mass_g=np.array([p[2] for p in parsed]),
        angle_deg=np.array([p[3] for p in parsed]), loading=np.array([p[4] for p in parsed]),
        hold_s=np.array([p[5] for p in parsed]), lever_mass_g=np.array([p[6] for p in parsed]),
        sha256=t.sha256)
    for cid in dict.fromkeys(readings.coupon_id):
        rows = readings.of(cid)
        if rows.size < 2:
            raise where.error(int(readings.rows[rows[0]]), "coupon_id",
                              f"coupon {cid} has a single reading; a fit needs two or more (the zero-mass "
                              "baseline and at least one mass)")
        levers = readings.lever_mass_g[rows]
        given = levers[np.isfinite(levers)]
        if given.size and np.any(given != given[0]):
            bad = rows[np.isfinite(levers) & (levers != given[0])][0]
            raise where.error(int(readings.rows[bad]), LEVER_MASS_COLUMN,
                              f"coupon {cid}'s lever weighs {given[0]:g} g on an earlier row: one value per coupon")
        if np.unique(readings.mass_g[rows]).size < 2:
            raise where.error(int(readings.rows[rows[-1]]), "mass_g",
                              f"every reading of coupon {cid} hangs {readings.mass_g[rows[0]]:g} g: a fit "
                              "needs two masses or more")
    return readings


@dataclass(frozen=True, eq=False)
class FrictionReadings:
    source: str
    rows: np.ndarray
    channel: tuple[str, ...]
    wrap_deg: np.ndarray  # set up outside the element
    mass_g: np.ndarray
    pull_g: np.ndarray
    sha256: str = ""


def read_friction(path: Path, manifest: CouponManifest) -> FrictionReadings:
    """The capstan readings of ``path``: channel, wrap, hanging mass and pull (grams-force)."""
    t = read_rows(path, FRICTION_COLUMNS, field="readings")
    where = _Where(t.source)
    kinds = tuple(e.channel for e in manifest.friction.elements)
    out = []
    for i, row in enumerate(t.rows):
        channel = t.cells["channel"][i]
        if channel not in kinds:
            raise where.error(row, "channel", f"must be one of {', '.join(kinds)}, got {_quoted(channel)}")
        wrap = number(t.cells["wrap_deg"][i], where, row, "wrap_deg", 0, MAX_WRAP_DEG, unit=" degrees")
        mass = number(t.cells["mass_g"][i], where, row, "mass_g", 0, 100_000, low_open=True, unit=" g")
        pull = number(t.cells["pull_g"][i], where, row, "pull_g", 0, 1_000_000, low_open=True, unit=" g")
        out.append((channel, wrap, mass, pull))
    return FrictionReadings(source=t.source, rows=np.array(t.rows), channel=tuple(o[0] for o in out),
                            wrap_deg=np.array([o[1] for o in out]), mass_g=np.array([o[2] for o in out]),
                            pull_g=np.array([o[3] for o in out]), sha256=t.sha256)

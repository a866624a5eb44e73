"""Flexure calibration tables: infill % against modulus and joint stiffness.

The built-in ``tpu-table1`` is Table I of the paper (FEM of a 13 × 2.5 × 21 mm
flexure). What its rows say about themselves:

- ``k / E`` is 4.386 mm³ in every row: the FEM is linear in ``E``, so the
  ``k`` column carries no information beyond ``E``. It is 2.09 × the beam value
  ``w t³ / (12 l)`` = 2.103 mm³ of eq. (13) (the FEM's boundary conditions,
  not the Euler beam); fabgen uses the table's ``k``, and eq. (13) only for
  *ratios* when the geometry differs.
- ``k_l / k`` is 70.6 in the rows 10-90 %, which is ``(w / t)² = 70.56`` as
  beam theory says, but 82.7 in the 100 % row; ``k_t / k`` is 5.31 in rows
  10-90 % and 6.20 at 100 %. The 100 % values of ``k_l`` and ``k_t`` are
  therefore about 17 % higher than the other rows imply (3250.7 and 244.3 would
  be consistent). fabgen keeps the table as printed, so interpolated lateral and
  torsional stiffness above 90 % carry that inconsistency; they are reported for
  information and do not enter the design.

A table is valid only for the print settings it was measured with (for Table I
the paper does not state them), so the manifest records them.

Only ``infill_pct`` and ``stiffness_nmm_per_rad`` are required. A table that
``fabgen calibrate fit`` measured on bending coupons has no modulus, lateral or
torsional column (:data:`PROPERTIES`: bending cannot measure them); a build
with it says which of its outputs stay unknown (:func:`unknown_outputs`). Such
a table adds :data:`CALIBRATION`: ``k_sd`` (standard deviation over the
coupons), ``n`` (how many) and ``method`` (a word, how ``k`` was measured).
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from importlib import resources

import numpy as np

from ..errors import DesignError

BUILTIN_TABLES = ("tpu-table1",)
COLUMNS = (
    "infill_pct",
    "young_modulus_mpa",
    "stiffness_nmm_per_rad",
    "lateral_stiffness_nmm_per_rad",
    "torsional_stiffness_nmm_per_rad",
)
"""Table I's columns, the ones an infill plan interpolates."""
REQUIRED = ("infill_pct", "stiffness_nmm_per_rad")
PROPERTIES = ("young_modulus_mpa", "lateral_stiffness_nmm_per_rad", "torsional_stiffness_nmm_per_rad")
"""Optional: a table measured on bending coupons has none of them."""
CALIBRATION = ("k_sd", "n", "method")
"""Optional: what a measured table says about its own ``k``."""
ACCEPTED = REQUIRED + PROPERTIES + CALIBRATION


@dataclass(frozen=True)
class FlexureGeometry:
    """Flexure dimensions a table was computed for (mm)."""

    length_mm: float
    thickness_mm: float
    width_mm: float


@dataclass(frozen=True)
class MaterialTable:
    """Rows of a calibration table, ascending in infill, for one flexure geometry."""

    name: str
    geometry: FlexureGeometry
    print_settings: str
    infill_pct: tuple[float, ...]
    young_modulus_mpa: tuple[float, ...] | None
    stiffness_nmm_per_rad: tuple[float, ...]
    lateral_stiffness_nmm_per_rad: tuple[float, ...] | None
    torsional_stiffness_nmm_per_rad: tuple[float, ...] | None
    k_sd: tuple[float, ...] | None = None
    n: tuple[int, ...] | None = None
    method: tuple[str, ...] | None = None
    sha256: str = ""  # of the table's text, so that a manifest pins the exact table

    def column(self, name: str) -> np.ndarray:
        """A numeric column (NaN throughout for an optional column the table lacks)."""
        values = getattr(self, name)
        return np.full(len(self.infill_pct), np.nan) if values is None else np.asarray(values, dtype=float)

    def has(self, name: str) -> bool:
        return getattr(self, name) is not None

    @property
    def unknown_columns(self) -> tuple[str, ...]:
        """The :data:`PROPERTIES` this table does not give."""
        return tuple(c for c in PROPERTIES if not self.has(c))


GEOMETRY_KEYS = ("length_mm", "thickness_mm", "width_mm")


def _quoted(text: str) -> str:
    return repr(text[:60]) + ("…" if len(text) > 60 else "")


def _positive(text: str, what: str) -> float:
    """A finite number > 0 read from ``text`` (ValueError with the reason otherwise)."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what}: {_quoted(text)} is not a number") from None
    if not 0 < value < float("inf"):  # NaN is never inside
        raise ValueError(f"{what} must be a finite number > 0, got {_quoted(text)}")
    return value


def _geometry(body: str) -> dict[str, float]:
    """``length_mm=13 thickness_mm=2.5 width_mm=21`` (the ``# geometry:`` line)."""
    geometry: dict[str, float] = {}
    for token in body.split():
        key, equals, value = token.partition("=")
        if key not in GEOMETRY_KEYS or not equals:
            raise ValueError(f"geometry: unknown entry {_quoted(token)}; expected "
                             f"{' '.join(k + '=<mm>' for k in GEOMETRY_KEYS)}")
        if key in geometry:
            raise ValueError(f"geometry: {key} given twice")
        geometry[key] = _positive(value, f"geometry {key}")
    return geometry


def _header(cells: list[str]) -> list[str]:
    unknown = [c for c in cells if c not in ACCEPTED]
    missing = [c for c in REQUIRED if c not in cells]
    if unknown or missing or len(set(cells)) != len(cells):
        problem = (f"lacks columns {', '.join(missing)}" if missing else
                   f"unknown column {_quoted(unknown[0])}" if unknown else "a column appears twice")
        raise ValueError(f"header: {problem}; the columns are {' and '.join(REQUIRED)}, and optionally "
                         f"{', '.join(PROPERTIES + CALIBRATION)} (in any order)")
    return cells


def _cell(text: str, column: str) -> float | int | str:
    """One value: ``method`` a word, ``n`` a count >= 1, ``k_sd`` >= 0, the others > 0."""
    if column == "method":
        if not text or not text.isprintable() or len(text) > 40:
            raise ValueError(f"method must be a word of 1 to 40 printable characters, got {_quoted(text)}")
        return text
    if column == "n":
        if not text.isdigit() or int(text) < 1 or len(text) > 6:
            raise ValueError(f"n must be a whole number >= 1, got {_quoted(text)}")
        return int(text)
    if column == "k_sd":
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"k_sd: {_quoted(text)} is not a number") from None
        if not 0 <= value < float("inf"):
            raise ValueError(f"k_sd must be a finite number >= 0, got {_quoted(text)}")
        return value
    return _positive(text, column)


def _row(cells: list[str], header: list[str]) -> dict:
    if len(cells) != len(header):
        raise ValueError(f"expected {len(header)} values ({', '.join(header)}), got {len(cells)}")
    return {column: _cell(cell, column) for cell, column in zip(cells, header)}


def parse_table(text: str, name: str, field: str = "material.flexure",
                max_rows: int = 1000) -> MaterialTable:
    """Parse a table in fabgen's CSV form (see ``data/tpu-table1.csv``).

    Comment lines ``# geometry: length_mm=.. thickness_mm=.. width_mm=..`` and
    ``# print_settings: ...`` are required / optional metadata; then a header with
    :data:`COLUMNS` and at most ``max_rows`` rows of finite values > 0, ascending in
    infill. Every problem is a :class:`DesignError` naming the table, the line and
    the reason.
    """
    geometry: dict[str, float] = {}
    print_settings = "not stated"
    rows: list[dict] = []
    header: list[str] | None = None
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        try:
            if line.startswith("#"):
                body = line[1:].strip()
                if body.startswith("geometry:"):
                    geometry.update(_geometry(body[len("geometry:"):]))
                elif body.startswith("print_settings:"):
                    print_settings = body.split(":", 1)[1].strip()
            elif line and header is None:
                header = _header([c.strip() for c in line.split(",")])
            elif line:
                if len(rows) == max_rows:
                    raise ValueError(f"more than {max_rows} rows")
                rows.append(_row([c.strip() for c in line.split(",")], header))
        except ValueError as problem:
            raise DesignError(field, f"table {name!r} line {number}: {problem}") from None
    table = _table(name, geometry, print_settings, header or [], rows, field)
    return dataclasses.replace(table, sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())


def _table(name: str, geometry: dict[str, float], print_settings: str, header: list[str],
           rows: list[dict], field: str) -> MaterialTable:
    """The checks on the whole table."""
    missing = [k for k in GEOMETRY_KEYS if k not in geometry]
    if missing:
        raise DesignError(field, f"table {name!r} lacks '# geometry:' values {', '.join(missing)}")
    if len(rows) < 2:
        raise DesignError(field, f"table {name!r} needs at least two rows")
    columns = {c: tuple(row[c] for row in rows) if c in header else None for c in ACCEPTED}
    for column in ("infill_pct", "young_modulus_mpa", "stiffness_nmm_per_rad"):
        if columns[column] is not None and np.any(np.diff(columns[column]) <= 0):
            raise DesignError(field, f"table {name!r}: {column} must increase strictly with infill")
    if columns["infill_pct"][-1] > 100:
        raise DesignError(field, f"table {name!r}: infill above 100 %")
    return MaterialTable(name=name, geometry=FlexureGeometry(**geometry), print_settings=print_settings,
                         **columns)


def unknown_outputs(table: MaterialTable) -> str | None:
    """What a build with ``table`` cannot say (its missing :data:`PROPERTIES`), or None."""
    missing = table.unknown_columns
    if not missing:
        return None
    return (f"the material table {table.name!r} has no {', '.join(missing)} column: "
            f"joints[].{', joints[].'.join(missing)} are unknown (null) in the manifest")


def builtin_table(name: str) -> MaterialTable:
    """One of :data:`BUILTIN_TABLES`, read from package data."""
    text = resources.files(__package__).joinpath("data", f"{name}.csv").read_text("utf-8")
    return parse_table(text, name)


def scale_to_geometry(table: MaterialTable, geometry: FlexureGeometry) -> MaterialTable:
    """The table for another flexure geometry by beam theory, eq. (13).

    Bending ``k = E w t³ / (12 l)``, so ``k ∝ w t³ / l``; lateral bending
    ``k_l ∝ t w³ / l``; torsion of a thin plate ``k_t ∝ G w t³ / l`` (``G ∝ E``).
    ``E`` does not change.
    """
    g0 = table.geometry
    w, t, l = (geometry.width_mm / g0.width_mm, geometry.thickness_mm / g0.thickness_mm,
               geometry.length_mm / g0.length_mm)
    bending = w * t**3 / l
    lateral = t * w**3 / l

    def scaled(values, factor):
        return None if values is None else tuple(v * factor for v in values)

    return dataclasses.replace(
        table, geometry=geometry,
        stiffness_nmm_per_rad=scaled(table.stiffness_nmm_per_rad, bending),
        lateral_stiffness_nmm_per_rad=scaled(table.lateral_stiffness_nmm_per_rad, lateral),
        torsional_stiffness_nmm_per_rad=scaled(table.torsional_stiffness_nmm_per_rad, bending),
        k_sd=scaled(table.k_sd, bending))

"""The sweep's table, ``sweep.csv``: one row per design, written as it arrives, read back to resume.

Columns: ``key``, one column per override path (the value as YAML would
write it, blank where a design of a list leaves it), then

- ``outcome``: ``built``; ``refused`` (the design or its solution is invalid:
  the message names the field); ``failed checks`` (it built, and a check of
  its parts failed); ``error`` (anything else, with the exception's type);
- ``message``: empty when built;
- ``rms_error_mm``, ``max_error_mm``: the fingertip's error after
  quantisation (the worst finger's, for a hand);
- ``required_force_n``: the tendon force the finger needs at its fullest
  target sample (the largest of the fingers');
- ``infill_min_pct``, ``infill_max_pct``: the span of the flexures' infill;
- ``tolerance_rms_mm``: the printed fingertip's RMS spread under the design's
  fabrication errors (the build's own tolerance analysis, ``manifest.tolerance``;
  the largest of the fingers'), and ``tolerance_dominant``: that finger's largest
  source (infill, thickness, play, friction, table scatter);
- ``build_s``: wall time of the design in its worker (the only timing column).

Numbers are written with ``repr`` (the shortest text that reads back to the
same float), so equal results are equal text.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from typing import Any

OUTCOMES = ("built", "refused", "failed checks", "error")
RESULT_COLUMNS = ("outcome", "message", "rms_error_mm", "max_error_mm", "required_force_n",
                  "infill_min_pct", "infill_max_pct", "tolerance_rms_mm", "tolerance_dominant")
TIMING_COLUMNS = ("build_s",)


@dataclass(frozen=True)
class Row:
    key: str
    overrides: tuple[tuple[str, Any], ...]
    outcome: str
    message: str = ""
    rms_error_mm: float | None = None
    max_error_mm: float | None = None
    required_force_n: float | None = None
    infill_min_pct: float | None = None
    infill_max_pct: float | None = None
    tolerance_rms_mm: float | None = None
    tolerance_dominant: str = ""
    build_s: float | None = None


def header(paths: tuple[str, ...]) -> tuple[str, ...]:
    return ("key",) + paths + RESULT_COLUMNS + TIMING_COLUMNS


def value_text(value: Any) -> str:
    """An override's value in a cell: text as it is, anything else as JSON (numbers as YAML has them)."""
    if isinstance(value, str) and not any(c in value for c in "\r\n"):
        return value
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"))


def _number(value: float | None, digits: str = "r") -> str:
    if value is None:
        return ""
    return repr(float(value)) if digits == "r" else format(float(value), digits)


def csv_line(cells) -> str:
    """One CSV record, ending in a newline (quoted where a cell needs it)."""
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(cells)
    return out.getvalue()


def row_line(row: Row, paths: tuple[str, ...]) -> str:
    given = dict(row.overrides)
    cells = [row.key] + [value_text(given[p]) if p in given else "" for p in paths]
    cells += [row.outcome, " ".join(row.message.splitlines()), _number(row.rms_error_mm),
              _number(row.max_error_mm), _number(row.required_force_n), _number(row.infill_min_pct),
              _number(row.infill_max_pct), _number(row.tolerance_rms_mm), row.tolerance_dominant,
              _number(row.build_s, ".3f")]
    return csv_line(cells)


@dataclass(frozen=True)
class Table:
    """A ``sweep.csv`` as read: its header and its complete rows' lines by key."""

    header: tuple[str, ...]
    lines: dict[str, str]  # key -> the row's line, as written
    torn: bool  # the last line had no newline (a crash mid-write): it was left out


def read_table(text: str) -> Table:
    """The complete records of a table; a last line without its newline is dropped."""
    torn = bool(text) and not text.endswith("\n")
    if torn:
        text = text[: text.rfind("\n") + 1]
    records = text.splitlines(keepends=True)
    if not records:
        return Table(header=(), lines={}, torn=torn)
    head = tuple(next(csv.reader([records[0]])))
    lines = {}
    for record in records[1:]:
        cells = next(csv.reader([record]), [])
        if len(cells) == len(head):
            lines[cells[0]] = record
    return Table(header=head, lines=lines, torn=torn)

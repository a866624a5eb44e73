"""Calibration CSV files as deterministic bytes: the material table, the fits, the measurement templates.

One writer, :func:`export_csv`: ``#`` comment lines, a header, then rows;
floats in ``%.6g`` (a calibrated stiffness is good to a few per cent, and six
digits keep the file stable across platforms), integers as they are, text as
it is, ``None`` as an empty cell. Cells are never quoted: fabgen's table
reader (:func:`fabgen.materials.parse_table`) splits on commas, so a comma or
a line break in a cell is refused here rather than written.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from fabgen.errors import ExportError

Cell = float | int | str | None


def format_cell(value: Cell) -> str:
    """A cell's text (see the module docstring)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        raise ExportError(f"cannot write {value!r} to a CSV cell")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ExportError(f"cannot write the non-finite number {value!r} to a CSV cell")
        text = f"{value:.6g}"
        return "0" if text == "-0" else text
    text = str(value)
    if any(c in text for c in ",\r\n") or not text.isprintable():
        raise ExportError(f"CSV cell {text[:40]!r} holds a comma, a line break or a control character")
    return text


def export_csv(columns: Sequence[str], rows: Sequence[Sequence[Cell]],
               comments: Sequence[str] = ()) -> bytes:
    """``# comment`` lines, the header and the rows, as UTF-8 bytes ending in a newline."""
    lines = []
    for comment in comments:
        if "\n" in comment or "\r" in comment:
            raise ExportError(f"comment {comment[:40]!r} holds a line break")
        lines.append(f"# {comment}" if comment else "#")
    lines.append(",".join(format_cell(c) for c in columns))
    for row in rows:
        if len(row) != len(columns):
            raise ExportError(f"a CSV row has {len(row)} cells for {len(columns)} columns")
        lines.append(",".join(format_cell(c) for c in row))
    return ("\n".join(lines) + "\n").encode("utf-8")

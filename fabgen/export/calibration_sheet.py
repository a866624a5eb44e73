"""The calibration instruction sheet: one self-contained HTML page, markers as inline SVG.

The calibration stage decides what the sheet says (:class:`Sheet`: sections of
paragraphs, numbered steps, tables and marker pairs); this module lays it out.
No script, no network, no external file: it prints from any browser. Markers
are drawn in millimetres (:func:`~fabgen.export.aruco.marker_svg`) and a
50 mm scale bar lets the user check that the page printed at 100 %.
"""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

from fabgen.export.aruco import marker_svg


@dataclass(frozen=True)
class SheetTable:
    caption: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class MarkerPair:
    """The two markers of one coupon: clamp pad and lever pad."""

    caption: str
    clamp_id: int
    lever_id: int


@dataclass(frozen=True)
class SheetSection:
    title: str
    paragraphs: tuple[str, ...] = ()
    steps: tuple[str, ...] = ()  # an ordered list
    tables: tuple[SheetTable, ...] = ()
    markers: tuple[MarkerPair, ...] = ()


@dataclass(frozen=True)
class Sheet:
    title: str
    subtitle: str
    marker_mm: float
    sections: tuple[SheetSection, ...]


_STYLE = """
body { font: 11pt/1.4 sans-serif; max-width: 190mm; margin: 10mm auto; color: #111; }
h1 { font-size: 17pt; margin-bottom: 0; } h2 { font-size: 13pt; margin-top: 8mm; border-bottom: 1px solid #999; }
table { border-collapse: collapse; margin: 2mm 0 4mm; font-size: 9.5pt; }
th, td { border: 1px solid #bbb; padding: 1mm 2mm; text-align: right; } th { background: #eee; }
td:first-child, th:first-child { text-align: left; }
.markers { display: flex; flex-wrap: wrap; gap: 4mm; }
.pair { border: 1px dashed #999; padding: 2mm; break-inside: avoid; text-align: center; font-size: 8pt; }
.pair div { display: inline-block; margin: 0 1mm; }
.scale { width: 50mm; height: 3mm; background: #000; margin: 1mm 0; }
@media print { h2 { break-after: avoid; } .pair { page-break-inside: avoid; } }
"""


def _table(table: SheetTable) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in table.header)
    body = "".join("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in row) + "</tr>" for row in table.rows)
    return f"<table><caption>{escape(table.caption)}</caption><tr>{head}</tr>{body}</table>"


def _pair(pair: MarkerPair, marker_mm: float) -> str:
    return (f'<div class="pair">{escape(pair.caption)}<br>'
            f"<div>{marker_svg(pair.clamp_id, marker_mm)}<br>clamp #{pair.clamp_id}</div>"
            f"<div>{marker_svg(pair.lever_id, marker_mm)}<br>lever #{pair.lever_id}</div></div>")


def _section(section: SheetSection, marker_mm: float) -> str:
    parts = [f"<h2>{escape(section.title)}</h2>"]
    parts += [f"<p>{escape(p)}</p>" for p in section.paragraphs]
    if section.steps:
        parts.append("<ol>" + "".join(f"<li>{escape(s)}</li>" for s in section.steps) + "</ol>")
    parts += [_table(t) for t in section.tables]
    if section.markers:
        parts.append('<p>Scale check: this bar is 50 mm long when printed at 100 %.</p><div class="scale"></div>')
        parts.append('<div class="markers">' + "".join(_pair(p, marker_mm) for p in section.markers)
                     + "</div>")
    return "\n".join(parts)


def export_sheet(sheet: Sheet) -> bytes:
    """The sheet as UTF-8 HTML bytes (identical for identical input)."""
    body = "\n".join(_section(s, sheet.marker_mm) for s in sheet.sections)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{escape(sheet.title)}</title><style>{_STYLE}</style></head><body>\n"
            f"<h1>{escape(sheet.title)}</h1><p>{escape(sheet.subtitle)}</p>\n{body}\n</body></html>\n"
            ).encode("utf-8")

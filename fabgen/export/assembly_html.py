"""The assembly sheet of one finger as one self-contained HTML page (inline SVG, no network).

:func:`export_assembly_html` turns a :class:`Sheet` of plain records (a bill
of materials, numbered steps, and per step a :class:`Drawing` of polygons
in mm) into deterministic bytes: every number is written with a fixed
precision, nothing depends on the time or the machine. The page needs no
script, font or image from anywhere: its drawings are SVG in the page, its
style a ``<style>`` block. A drawing marked ``full_size`` is sized in mm, so
printed at 100 % it is 1:1 (the ruler check lays the finger on it).
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field

import numpy as np

STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 24px auto; max-width: 1100px; color: #1d232a; }
h1 { font-size: 24px; margin: 0 0 4px; } h2 { font-size: 19px; margin: 28px 0 8px; }
.summary { color: #46525e; margin: 0 0 12px; }
table.bom { border-collapse: collapse; width: 100%; font-size: 13px; }
table.bom th, table.bom td { border: 1px solid #c9d1d9; padding: 3px 6px; text-align: left; vertical-align: top; }
table.bom th { background: #eef2f6; } table.bom td.n { text-align: right; white-space: nowrap; }
section.step { border-top: 2px solid #d0d7de; margin-top: 18px; padding-top: 8px; page-break-inside: avoid; }
section.step h3 { font-size: 17px; margin: 0 0 4px; } section.step h3 span { color: #0b5cad; }
figure { margin: 8px 0 0; } figcaption { font-size: 12px; color: #46525e; }
svg { background: #ffffff; border: 1px solid #e1e6eb; max-width: 100%; height: auto; }
svg .abs { fill: #dfe5ec; stroke: #34404c; stroke-width: 0.25; }
svg .crossing { fill: #ffd9a8; stroke: #8a4b00; stroke-width: 0.3; }
svg .tpu { fill: #ffb36b; stroke: #8a4b00; stroke-width: 0.25; }
svg .cut { fill: #aeb9c4; stroke: #34404c; stroke-width: 0.2; }
svg .tendon { fill: none; stroke: #c81e1e; stroke-width: 0.6; stroke-linejoin: round; }
svg .pin { fill: #1f6feb; stroke: #0b3a8a; stroke-width: 0.2; }
svg .hardware { fill: #8c959f; stroke: #24292f; stroke-width: 0.25; }
svg .arrow { fill: #0b5cad; stroke: none; } svg .guide { fill: none; stroke: #0b5cad; stroke-width: 0.35; }
svg .target { fill: rgba(27, 127, 55, 0.15); stroke: #1b7f37; stroke-width: 0.3; }
svg .pose { fill: none; stroke: #6e7781; stroke-width: 0.3; }
svg .axis { fill: none; stroke: #24292f; stroke-width: 0.2; }
svg text { font: 3.2px system-ui, sans-serif; fill: #1d232a; } svg text.big { font-size: 4.2px; font-weight: 600; }
svg text.small { font-size: 2.4px; } svg text.red { fill: #c81e1e; } svg text.blue { fill: #0b5cad; }
@media print { body { margin: 0; max-width: none; } }
"""


@dataclass(frozen=True, eq=False)
class Shape2D:
    """Polygons (mm, u right, v up), filled even-odd when ``closed``, else polylines; ``css`` its class."""

    polygons: tuple[np.ndarray, ...]
    css: str
    closed: bool = True


@dataclass(frozen=True)
class Note:
    x_mm: float
    y_mm: float
    text: str
    css: str = ""
    anchor: str = "middle"


@dataclass(frozen=True, eq=False)
class Drawing:
    """One step's drawing: shapes and notes in mm; ``full_size``: sized in mm (1:1 when printed)."""

    name: str
    caption: str
    shapes: tuple[Shape2D, ...]
    notes: tuple[Note, ...] = ()
    full_size: bool = False
    margin_mm: float = 6.0


@dataclass(frozen=True)
class Step:
    number: int
    title: str
    text: str
    drawing: str  # the name of its Drawing


@dataclass(frozen=True, eq=False)
class Sheet:
    title: str
    summary: tuple[str, ...]
    bom_header: tuple[str, ...]
    bom_rows: tuple[tuple[str, ...], ...]
    bom_numeric: tuple[int, ...]  # columns aligned right
    steps: tuple[Step, ...]
    drawings: dict[str, Drawing] = field(default_factory=dict)
    footer: tuple[str, ...] = ()


#: a drawing is shown at up to this many pixels per mm, and at most this wide
PX_PER_MM, MAX_WIDTH_PX = 8.0, 1000.0


def _number(value: float) -> str:
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _path(polygons, closed: bool) -> str:
    parts = []
    for polygon in polygons:
        points = np.asarray(polygon, dtype=float)
        if len(points) < 2:
            continue
        coords = " L".join(f"{_number(x)} {_number(-y)}" for x, y in points[:, :2])
        parts.append(f"M{coords}{' Z' if closed else ''}")
    return " ".join(parts)


#: a note's text, in mm per character and per line, for the drawing's bounds (font sizes in STYLE)
TEXT_MM = {"": (1.8, 3.2), "big": (2.4, 4.2), "small": (1.35, 2.4)}


def _note_box(note: Note) -> np.ndarray:
    per_char, height = TEXT_MM.get(note.css.split()[-1] if note.css else "", TEXT_MM[""])
    width = per_char * len(note.text)
    left = {"start": 0.0, "middle": -width / 2, "end": -width}[note.anchor]
    return np.array([[note.x_mm + left, note.y_mm - 0.3 * height], [note.x_mm + left + width, note.y_mm + height]])


def _bounds(drawing: Drawing) -> tuple[np.ndarray, np.ndarray]:
    points = [np.asarray(p, dtype=float)[:, :2] for s in drawing.shapes for p in s.polygons if len(p)]
    points += [_note_box(n) for n in drawing.notes]
    allpoints = np.vstack(points) if points else np.zeros((1, 2))
    return allpoints.min(axis=0) - drawing.margin_mm, allpoints.max(axis=0) + drawing.margin_mm


def svg(drawing: Drawing) -> str:
    """One drawing as an inline ``<svg>`` (y up in mm; the viewBox flips it)."""
    low, high = _bounds(drawing)
    width, height = high - low
    box = f"{_number(low[0])} {_number(-high[1])} {_number(width)} {_number(height)}"
    scale = min(PX_PER_MM, MAX_WIDTH_PX / width)
    size = (f' width="{_number(width)}mm" height="{_number(height)}mm"' if drawing.full_size
            else f' width="{_number(width * scale)}" height="{_number(height * scale)}"')
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{box}"{size} data-drawing="{drawing.name}" '
           f'role="img" aria-label="{html.escape(drawing.caption)}">']
    for shape in drawing.shapes:
        d = _path(shape.polygons, shape.closed)
        if d:
            rule = ' fill-rule="evenodd"' if shape.closed else ""
            out.append(f'<path class="{shape.css}"{rule} d="{d}"/>')
    for note in drawing.notes:
        css = f' class="{note.css}"' if note.css else ""
        out.append(f'<text x="{_number(note.x_mm)}" y="{_number(-note.y_mm)}" text-anchor="{note.anchor}"{css}>'
                   f"{html.escape(note.text)}</text>")
    out.append("</svg>")
    return "\n".join(out)


def export_assembly_html(sheet: Sheet) -> bytes:
    """The sheet as one HTML page (UTF-8 bytes)."""
    e = html.escape
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{e(sheet.title)}</title>", f"<style>{STYLE}</style>", "</head>", "<body>",
           f"<h1>{e(sheet.title)}</h1>"]
    out += [f'<p class="summary">{e(line)}</p>' for line in sheet.summary]
    out += ["<h2>What you need</h2>", '<table class="bom" id="bom">',
            "<tr>" + "".join(f"<th>{e(h)}</th>" for h in sheet.bom_header) + "</tr>"]
    for row in sheet.bom_rows:
        cells = "".join(f'<td class="n">{e(c)}</td>' if i in sheet.bom_numeric else f"<td>{e(c)}</td>"
                        for i, c in enumerate(row))
        out.append(f'<tr class="bom-row">{cells}</tr>')
    out += ["</table>", "<h2>Steps</h2>"]
    for step in sheet.steps:
        drawing = sheet.drawings[step.drawing]
        out += [f'<section class="step" id="step-{step.number}" data-drawing="{step.drawing}">',
                f"<h3><span>{step.number}.</span> {e(step.title)}</h3>", f"<p>{e(step.text)}</p>",
                "<figure>", svg(drawing), f"<figcaption>{e(drawing.caption)}</figcaption>", "</figure>",
                "</section>"]
    out += [f'<p class="summary">{e(line)}</p>' for line in sheet.footer]
    out += ["</body>", "</html>", ""]
    return "\n".join(out).encode("utf-8")

"""Label text from the shipped font outlines: layout (pure numpy) and the 2-D section to deboss.

The outlines are DejaVu Sans Bold, written once to ``data/glyphs.json`` by
``scripts/make_font_outlines.py`` (from matplotlib's ``TextPath``), so a build
never imports matplotlib and never depends on the fonts a machine has. Units
there are em; here a label is laid out at an em size in mm.

**Legible at a 0.4 mm nozzle.** A debossed stroke narrower than about two
extrusion widths (0.8 mm) fills in. DejaVu Sans Bold's thinnest strokes are
0.08-0.13 em (the file records each glyph's ``stroke_em``), so at the 4.4 mm em
that fits a 4 mm flexure tab they are about 0.5 mm. Each glyph is therefore
thickened ("emboldened") by an outward offset of half what it lacks, glyph by
glyph: :func:`bolden_mm`. The counters (the islands a deboss leaves, e.g. inside
an 8) shrink by the same amount; :func:`label_layout` reports the narrowest.

:func:`label_section` builds the manifold3d section (cached: the template
build debosses 15 labels from a handful of distinct texts).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

#: thinnest debossed stroke a 0.4 mm nozzle prints as a groove (two extrusion widths)
MIN_STROKE_MM = 0.8
#: the arrow's shaft, as a share of the label's em
ARROW_SHAFT_EM = 0.22
#: the gap between a label's text and its arrow, as a share of the em
ARROW_GAP_EM = 0.3


@dataclass(frozen=True)
class Glyph:
    advance_em: float
    stroke_em: float
    counter_em: float | None
    contours: tuple[np.ndarray, ...]  # closed polygons, em units, even-odd filled


@lru_cache(maxsize=1)
def font() -> dict[str, Glyph]:
    """The shipped glyphs by character (read once)."""
    data = json.loads(resources.files("fabgen.geometry").joinpath("data/glyphs.json").read_text())
    glyphs = {}
    for character, g in data["glyphs"].items():
        contours = tuple(np.array(c, dtype=float) for c in g["contours"])
        for c in contours:
            c.setflags(write=False)
        glyphs[character] = Glyph(g["advance_em"], g["stroke_em"], g["counter_em"], contours)
    return glyphs


def unknown_characters(text: str) -> str:
    """The characters of ``text`` the shipped font does not hold ('' when it holds them all)."""
    return "".join(sorted(set(text) - set(font())))


def bolden_mm(character: str, em_mm: float, min_stroke_mm: float = MIN_STROKE_MM) -> float:
    """Outward offset that brings a glyph's thinnest stroke at ``em_mm`` up to ``min_stroke_mm``."""
    return max(0.0, (min_stroke_mm - font()[character].stroke_em * em_mm) / 2)


def _ink_box_em(character: str) -> tuple[np.ndarray, np.ndarray]:
    points = np.vstack(font()[character].contours)
    return points.min(axis=0), points.max(axis=0)


@dataclass(frozen=True)
class LabelLayout:
    """Where each glyph of a text sits (mm, ink box centred on the origin) and how thick it is."""

    text: str
    em_mm: float
    origins_mm: tuple[tuple[float, float], ...]  # per glyph, its em origin
    bolden_mm: tuple[float, ...]  # per glyph
    width_mm: float  # of the ink, emboldening included
    height_mm: float
    min_stroke_mm: float  # thinnest stroke after emboldening
    min_counter_mm: float | None  # narrowest counter left (None: no glyph has one)


@lru_cache(maxsize=4096)  # a few hundred bytes each; 256 thrashed on a 50-module finger's 1,755 layouts
def label_layout(text: str, em_mm: float, min_stroke_mm: float = MIN_STROKE_MM) -> LabelLayout:
    """Glyphs side by side on their advances, the whole ink box centred on (0, 0)."""
    if not text or unknown_characters(text):
        raise ValueError(f"label {text!r}: the shipped font has no {unknown_characters(text) or 'text'!r}")
    glyphs = font()
    x, lows, highs, pens, grow = 0.0, [], [], [], []
    for i, character in enumerate(text):
        low, high = _ink_box_em(character)
        delta = bolden_mm(character, em_mm, min_stroke_mm)
        if i:  # tracking: what this glyph and the last grow by, so their outlines keep the font's gap
            x += delta + grow[-1]
        pens.append(x)
        lows.append(np.array([x, 0.0]) + low * em_mm - delta)
        highs.append(np.array([x, 0.0]) + high * em_mm + delta)
        grow.append(delta)
        x += glyphs[character].advance_em * em_mm
    low, high = np.min(lows, axis=0), np.max(highs, axis=0)
    centre = (low + high) / 2
    strokes = [glyphs[c].stroke_em * em_mm + 2 * d for c, d in zip(text, grow)]
    counters = [glyphs[c].counter_em * em_mm - 2 * d for c, d in zip(text, grow)
                if glyphs[c].counter_em is not None]
    return LabelLayout(
        text=text, em_mm=float(em_mm),
        origins_mm=tuple((float(p - centre[0]), float(-centre[1])) for p in pens),
        bolden_mm=tuple(float(d) for d in grow), width_mm=float(high[0] - low[0]),
        height_mm=float(high[1] - low[1]), min_stroke_mm=float(min(strokes)),
        min_counter_mm=float(min(counters)) if counters else None)


@lru_cache(maxsize=1024)  # a finger asks each label's size about three times (135 of 453, 50 modules)
def fit_em_mm(text: str, width_mm: float, height_mm: float, arrow_mm: float = 0.0,
              min_stroke_mm: float = MIN_STROKE_MM) -> float:
    """The largest em (mm, to 0.01 mm) at which the emboldened label fits ``width_mm × height_mm``.

    With ``arrow_mm`` > 0 the arrow under the text counts too. 0 when even a
    tiny em does not fit (the emboldening alone is wider).
    """
    def fits(em: float) -> bool:
        width, height = label_box_mm(text, em, arrow_mm, min_stroke_mm)
        return width <= width_mm and height <= height_mm

    # a bisection on the 0.01 mm grid itself: 13 layouts for a 20 mm face, where bisecting the
    # reals to round-off and flooring took 40 (a tenth of the template's build went here)
    low, high = 0, int(np.ceil(max(width_mm, height_mm) * 200)) + 1  # fits(low / 100); not high
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (middle, high) if fits(middle / 100) else (low, middle)
    return low / 100


def _arrow_size_mm(length_mm: float, em_mm: float) -> tuple[float, float, float]:
    """(shaft width, head length, head width) of an arrow."""
    shaft = max(ARROW_SHAFT_EM * em_mm, MIN_STROKE_MM)
    return shaft, min(2.2 * shaft, length_mm / 2), 2.6 * shaft


def label_box_mm(text: str, em_mm: float, arrow_mm: float = 0.0,
                 min_stroke_mm: float = MIN_STROKE_MM) -> tuple[float, float]:
    """(width, height) of a label's ink with its arrow (what :func:`label_section` centres)."""
    layout = label_layout(text, em_mm, min_stroke_mm)
    if arrow_mm <= 0:
        return layout.width_mm, layout.height_mm
    head_w = _arrow_size_mm(arrow_mm, em_mm)[2]
    return max(layout.width_mm, arrow_mm), layout.height_mm + ARROW_GAP_EM * em_mm + head_w


def arrow_polygon_mm(length_mm: float, em_mm: float) -> np.ndarray:
    """An arrow pointing +x, centred on (0, 0): a shaft of ARROW_SHAFT_EM em (at least MIN_STROKE_MM)."""
    shaft, head_l, head_w = _arrow_size_mm(length_mm, em_mm)
    half = length_mm / 2
    return np.array([(-half, -shaft / 2), (half - head_l, -shaft / 2), (half - head_l, -head_w / 2),
                     (half, 0.0), (half - head_l, head_w / 2), (half - head_l, shaft / 2),
                     (-half, shaft / 2)])


#: how far a label's outline may move when its tiny segments are dropped, mm
LABEL_SIMPLIFY_MM = 0.005


@lru_cache(maxsize=256)
def label_section(text: str, em_mm: float, arrow_mm: float = 0.0, min_stroke_mm: float = MIN_STROKE_MM):
    """The label as a manifold3d CrossSection (mm), its ink centred on (0, 0); cached.

    ``arrow_mm`` > 0 adds an arrow of that length below the text (pointing in
    the reading direction), ARROW_GAP_EM em apart; the whole is then re-centred.
    """
    from manifold3d import CrossSection, FillRule, JoinType

    layout = label_layout(text, em_mm, min_stroke_mm)
    pieces = []
    for character, origin, delta in zip(text, layout.origins_mm, layout.bolden_mm):
        contours = [c * em_mm + np.array(origin) for c in font()[character].contours]
        section = CrossSection(contours, FillRule.EvenOdd)
        pieces.append(section.offset(delta, JoinType.Round, circular_segments=16) if delta > 0 else section)
    if arrow_mm > 0:
        arrow = arrow_polygon_mm(arrow_mm, em_mm)
        shift = layout.height_mm / 2 + ARROW_GAP_EM * em_mm + (arrow[:, 1].max() - arrow[:, 1].min()) / 2
        pieces.append(CrossSection([arrow - np.array([0.0, shift])], FillRule.EvenOdd))
    # manifold3d's advice after an offset: drop the spurious tiny segments it leaves (points
    # microns apart that fan into needle faces on the debossed floor; 5 µm is nothing at a nozzle)
    section = CrossSection.batch_boolean(pieces, _add()).simplify(LABEL_SIMPLIFY_MM)
    low, high = np.array(section.bounds()[:2]), np.array(section.bounds()[2:])
    return section.translate(tuple(-(low + high) / 2))


def _add():
    from manifold3d import OpType

    return OpType.Add

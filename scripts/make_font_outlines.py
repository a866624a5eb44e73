"""Write fabgen/geometry/data/glyphs.json: the label font's outlines (run from the repo root, once).

    python scripts/make_font_outlines.py

The labels on the parts (a flexure's joint number and infill, a link's index)
are debossed from real font outlines. They come from DejaVu Sans Bold as
matplotlib bundles it (``mpl-data/fonts/ttf/DejaVuSans-Bold.ttf``, whichever
fonts the machine has installed): matplotlib's ``TextPath`` flattens each
glyph's quadratic curves to closed polygons, FreeType gives its unhinted
advance width. Everything is in em units (the font size is 1), rounded to
1e-4 em, so a 4 mm label is exact to 0.4 µm.

Per glyph the file also holds two measures the build uses to stay legible
at a 0.4 mm nozzle (:mod:`fabgen.geometry.text`): ``stroke_em``, the thinnest
stroke (the largest inward offset, times two, that keeps every piece of the
glyph), and ``counter_em``, the narrowest enclosed counter (the largest
outward offset, times two, that keeps every hole), or null for a glyph
without one. The build never imports matplotlib and never reads a system font.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "fabgen" / "geometry" / "data" / "glyphs.json"
CHARACTERS = "0123456789J%.-"
DIGITS = 4  # decimals of an em


def _outlines(character: str, prop) -> list[list[list[float]]]:
    from matplotlib.textpath import TextPath

    path = TextPath((0.0, 0.0), character, size=1.0, prop=prop)
    contours = []
    for polygon in path.to_polygons(closed_only=True):
        points = np.round(np.asarray(polygon[:-1], dtype=float), DIGITS)  # the last repeats the first
        keep = np.concatenate([[True], np.any(np.diff(points, axis=0) != 0, axis=1)])
        points = points[keep]
        if len(points) >= 3:
            contours.append(points.tolist())
    return contours


def _section(contours):
    from manifold3d import CrossSection, FillRule

    return CrossSection([np.asarray(c) for c in contours], FillRule.EvenOdd)


def _holes(section) -> int:
    count = 0
    for polygon in section.to_polygons():
        p = np.asarray(polygon)
        count += 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) < 0
    return int(count)


def _largest_offset(section, keeps, sign: float) -> float:
    """The largest offset (em) of ``section`` by ``sign`` at which ``keeps(offset section)`` holds."""
    from manifold3d import JoinType

    low, high = 0.0, 0.5
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if keeps(section.offset(sign * middle, JoinType.Round)) else (low, middle)
    return low


def measure(contours) -> tuple[float, float | None]:
    """(thinnest stroke, narrowest counter) of one glyph, in em (counter None when it has no hole)."""
    section = _section(contours)
    pieces, holes = len(section.decompose()), _holes(section)
    stroke = 2 * _largest_offset(section, lambda s: s.area() > 0 and len(s.decompose()) == pieces, -1.0)
    counter = 2 * _largest_offset(section, lambda s: _holes(s) == holes, 1.0) if holes else None
    return round(stroke, DIGITS), None if counter is None else round(counter, DIGITS)


def glyphs() -> dict:
    import matplotlib
    from matplotlib.font_manager import FontProperties, findfont
    from matplotlib.ft2font import FT2Font, LoadFlags

    prop = FontProperties(fname=str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans-Bold.ttf"))
    font = FT2Font(findfont(prop))
    font.set_size(100, 72)  # 100 pt at 72 dpi: advances in 1/64 px of 1/100 em
    table = {}
    for character in CHARACTERS:
        advance = font.load_char(ord(character), flags=LoadFlags.NO_HINTING).horiAdvance / 64 / 100
        contours = _outlines(character, prop)
        stroke, counter = measure(contours)
        table[character] = {"advance_em": round(advance, DIGITS), "stroke_em": stroke,
                            "counter_em": counter, "contours": contours}
    return {"font": f"{font.family_name} {font.style_name} (matplotlib {matplotlib.__version__})",
            "units": "em", "glyphs": table}


def main() -> None:
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(glyphs(), separators=(",", ":"), sort_keys=True) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)} ({OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()

"""Labels from the shipped font outlines: reproducible, independent of matplotlib and of the machine's
fonts at build time, and legible at a 0.4 mm nozzle."""

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest
from manifold3d import JoinType

from fabgen.pipeline import build
from fabgen.geometry.text import (MIN_STROKE_MM, arrow_polygon_mm, fit_em_mm, font, label_box_mm, label_layout,
                                  label_section, unknown_characters)

from conftest import ROOT, SECOND, SIXTH

DATA = ROOT / "fabgen" / "geometry" / "data" / "glyphs.json"


def test_shipped_outlines_are_what_the_script_makes_from_matplotlib():
    spec = importlib.util.spec_from_file_location("outlines", ROOT / "scripts" / "make_font_outlines.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    made = json.dumps(module.glyphs(), separators=(",", ":"), sort_keys=True) + "\n"
    assert made == DATA.read_text(), "run scripts/make_font_outlines.py"
    assert json.loads(made)["font"].startswith("DejaVu Sans Bold")


def test_a_build_imports_no_matplotlib_and_reads_no_font(tmp_path):
    script = ("import sys\nfrom fabgen.pipeline import build\n"
              f"build({str(SIXTH)!r}, {str(tmp_path)!r}, report=False)\n"
              "print(sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'PIL')))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def _stroke_mm(section) -> float:
    """The thinnest stroke: twice the largest inward offset that keeps every piece (bisection)."""
    pieces = len(section.decompose())
    low, high = 0.0, 2.0
    for _ in range(30):
        middle = (low + high) / 2
        eroded = section.offset(-middle, JoinType.Round)
        low, high = (middle, high) if eroded.area() > 0 and len(eroded.decompose()) == pieces else (low, middle)
    return 2 * low


def _labels(folder):
    manifest = json.loads((folder / "manifest.json").read_text())
    for part in manifest["parts"]:
        shape = part["shape"]
        for label in shape.get("labels", []) + ([shape["label"]] if shape.get("label") else []):
            yield part["file"], label


@pytest.fixture(scope="module")
def labels(tmp_path_factory):
    out = tmp_path_factory.mktemp("labels")
    found = []
    for template in (SIXTH, SECOND):
        result = build(template, out / template.stem, report=False)
        finger = next(p for p in result.out_dir.iterdir() if p.is_dir())
        found += list(_labels(finger))
    return found


def _glyph(character: str, em: float, origin=(0.0, 0.0)):
    from manifold3d import CrossSection, FillRule

    return CrossSection([c * em + np.array(origin) for c in font()[character].contours], FillRule.EvenOdd)


def _emboldened_stroke_mm(text: str, em: float) -> float:
    """The thinnest stroke a label's glyphs print with, checking that the label holds them.

    An outward offset by δ (a Minkowski sum with a disk) puts a disk of radius
    ρ + δ wherever the glyph had one of ρ: every stroke grows by 2 δ. So each
    glyph's stroke, measured on its raw outline, plus twice its δ is what the
    label prints, provided the label's section contains the glyph offset by δ.
    (Measured on the emboldened label itself, the necks where a small % closes
    up would read as strokes.)
    """
    from manifold3d import CrossSection, OpType

    layout = label_layout(text, em)
    grown, thinnest = [], np.inf
    for character, origin, delta in zip(text, layout.origins_mm, layout.bolden_mm):
        raw = _glyph(character, em, origin)
        thinnest = min(thinnest, _stroke_mm(raw) + 2 * delta)
        # less the sagitta of the 16 segments a label rounds its corners with
        grown.append(raw.offset(max(delta * np.cos(np.pi / 16) - 0.002, 0.0), JoinType.Round, circular_segments=64))
    union = CrossSection.batch_boolean(grown, OpType.Add)
    low, high = np.array(union.bounds()[:2]), np.array(union.bounds()[2:])
    inner = union.translate(tuple(-(low + high) / 2)).offset(-0.01, JoinType.Round)  # 0.01 mm of centring
    assert (inner - label_section(text, em)).area() < 1e-6, text
    return thinnest


def test_every_label_strokes_at_least_0_8_mm_and_is_cut_0_6_mm_deep(labels):
    assert len(labels) >= 2 * (15 + 7)  # every link and both tabs of every flexure, two templates
    thinnest = min(_emboldened_stroke_mm(l["text"], l["em_mm"]) for _, l in labels)
    shafts = [arrow_polygon_mm(l["arrow_mm"], l["em_mm"]) for _, l in labels if l["arrow_mm"]]
    assert shafts and min(np.ptp(a[a[:, 0] < 0][:, 1]) for a in shafts) >= MIN_STROKE_MM  # the arrows' shafts
    print(f"\nthinnest debossed stroke over {len(labels)} labels: {thinnest:.3f} mm")
    assert thinnest >= MIN_STROKE_MM - 0.01
    assert {l["depth_mm"] for _, l in labels} == {0.6}


def test_emboldening_brings_only_thin_glyphs_up_to_the_stroke():
    """Half what a glyph lacks, outward; a glyph thick enough already is left as drawn."""
    for character, glyph in font().items():
        em = 4.0
        layout = label_layout(character, em)
        measured = _stroke_mm(_glyph(character, em))
        assert measured == pytest.approx(glyph.stroke_em * em, abs=1e-3), character  # the file's figure
        assert measured + 2 * layout.bolden_mm[0] == pytest.approx(max(MIN_STROKE_MM, measured), abs=2e-3)
        if measured >= MIN_STROKE_MM:
            assert layout.bolden_mm == (0.0,)
            assert label_section(character, em).area() == pytest.approx(_glyph(character, em).area(), rel=1e-9)


def test_neighbouring_glyphs_stay_apart_once_emboldened():
    """Glyphs are spaced by what their emboldening adds, so no two grooves run into each other."""
    for text in ("35%", "100%", "12", "88", "7%", "44%"):
        em = fit_em_mm(text, 12.6, 3.4)
        assert len(label_section(text, em).decompose()) == sum(
            len(label_section(c, em).decompose()) for c in text), text


def test_a_label_fits_the_box_it_is_given():
    for text, arrow in (("35%", 0.0), ("100%", 0.0), ("7", 8.4), ("12", 8.0)):
        em = fit_em_mm(text, 12.6, 3.4, arrow)
        width, height = label_box_mm(text, em, arrow)
        assert width <= 12.6 + 1e-9 and height <= 3.4 + 1e-9
        wider = label_box_mm(text, em + 0.02, arrow)
        assert wider[0] > 12.6 or wider[1] > 3.4  # the largest that fits, to 0.01 mm
        bounds = np.array(label_section(text, em, arrow).bounds())
        assert np.allclose(bounds[2:] - bounds[:2], (width, height), atol=0.05)


def test_characters_the_font_lacks_are_named():
    assert unknown_characters("J3 50%") == " "
    with pytest.raises(ValueError, match="has no 'Q'"):
        label_layout("Q", 4.0)

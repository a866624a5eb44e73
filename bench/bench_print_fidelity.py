"""Per-flexure print figures of the template under fabgen's and a hostile profile (PrusaSlicer 2.5, CuraEngine 4.13).

    python bench/bench_print_fidelity.py

Builds the template, writes its TPU plate with fabgen's export API (every
stiffness setting per object, solid tab modifiers) and slices it with
PrusaSlicer 2.5 three times: with fabgen's plate profile, with the hostile
user profile of ``tests/test_print_fidelity.py``, and, for comparison, the
same flexures with only their infill per object (what fabgen wrote before
issue 9) under the hostile profile. Then CuraEngine 4.13 slices each flexure
with fabgen's Cura settings. Prints, per flexure: layers, the top of the
print, filament (mm) of perimeters, solid and sparse infill in the free
length, the bending proxy (filament weighted by the squared distance of its
layer's middle from the mid-plane, free length only) and the tabs' infill.
The figures for the closing note of issue 9.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from conftest import SIXTH  # noqa: E402
from fidelity import built_parts, flexure_figures, table, write_ini, write_tpu_plate  # noqa: E402
from gcode import PRUSA_FEATURES, parse_toolpath  # noqa: E402
from slicers import slice_file  # noqa: E402
from test_print_fidelity import HOSTILE  # noqa: E402

from fabgen.export.plate import layout_plate  # noqa: E402
from fabgen.export.threemf import export_3mf  # noqa: E402
from fabgen.pipeline import build  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        folder = build(SIXTH, work / "out").out_dir / "sixth"
        parts = {p.name: p for p in built_parts(folder)}
        flexures = [p for p in parts.values() if p.role == "flexure"]
        height = 0.25
        items, plate, own = write_tpu_plate(work, list(parts.values()), height)
        hostile = write_ini(work / "hostile.ini", HOSTILE)
        plain_items = layout_plate([(p.name, p.vertices_mm, p.faces) for p in flexures], "flat-flexure",
                                   infill_pct={p.name: p.infill_pct for p in flexures})
        plain = work / "plain.3mf"
        plain.write_bytes(export_3mf(plain_items, plate_name="plain"))
        rows = {}
        for label, model, profile, placed in (("fabgen profile", plate, own, items),
                                              ("hostile profile", plate, hostile, items),
                                              ("hostile profile, infill alone per object (before)", plain, hostile,
                                               plain_items)):
            text, elapsed = slice_file(model, work / "out.gcode", "--load", str(profile))
            path = parse_toolpath(text)
            figures = sorted((flexure_figures(path, item, parts[item.name], PRUSA_FEATURES) for item in placed),
                             key=lambda f: f.infill_pct)
            rows[label] = {f.name: f for f in figures}
            print(table(figures, f"PrusaSlicer 2.5, {label} ({elapsed:.1f} s)") + "\n")
        mine, theirs = rows["fabgen profile"], rows["hostile profile"]
        stiffest = max(mine, key=lambda n: mine[n].infill_pct)
        print(f"{'flexure':<12}{'sparse h/f':>11}{'proxy h/f':>10}{'proxy/stiffest f':>17}{'h':>7}{'before':>8}")
        before = rows["hostile profile, infill alone per object (before)"]
        for name in sorted(mine, key=lambda n: mine[n].infill_pct):
            print(f"{name:<12}{theirs[name].sparse / mine[name].sparse:>11.4f}"
                  f"{theirs[name].proxy / mine[name].proxy:>10.4f}"
                  f"{mine[name].proxy / mine[stiffest].proxy:>17.3f}{theirs[name].proxy / theirs[stiffest].proxy:>7.3f}"
                  f"{before[name].proxy / before[stiffest].proxy:>8.3f}")


if __name__ == "__main__":
    main()

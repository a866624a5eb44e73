"""Parts that do not fit one bed go on numbered plates; every plate keeps its parts apart and on the bed."""

import numpy as np
import pytest

from fabgen.errors import ExportError
from fabgen.export.plate import layout_plate, layout_plates


def plate_square(name, size=21.0, thickness=2.5):
    corners = np.array([[x, y, z] for x in (0, size) for y in (-thickness / 2, thickness / 2)
                        for z in (-size / 2, size / 2)], dtype=float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return name, corners, faces


def boxes(items):
    out = []
    for item in items:
        lo, hi = item.placed_bounds_mm()
        out.append((item.name, lo, hi))
    return out


@pytest.mark.parametrize("count, plates", [(1, 1), (49, 1), (50, 2), (98, 2), (99, 3)])
def test_parts_are_split_over_as_few_plates_as_rows_allow(count, plates):
    parts = [plate_square(f"flexure-{i:02d}") for i in range(count)]
    laid = layout_plates(parts, "flat-flexure", bed_mm=(200.0, 200.0), gap_mm=5.0)
    assert len(laid) == plates
    assert [item.name for plate in laid for item in plate] == [p[0] for p in parts]  # order kept
    gap = 5.0
    for plate in laid:
        placed = boxes(plate)
        for name, lo, hi in placed:
            assert np.all(lo[:2] >= gap - 1e-9) and np.all(hi[:2] <= 200.0 - gap + 1e-9), name
            assert abs(lo[2]) < 1e-12
        for i, (a, alo, ahi) in enumerate(placed):
            for b, blo, bhi in placed[i + 1:]:
                apart = np.any(alo[:2] >= bhi[:2] + gap - 1e-9) or np.any(blo[:2] >= ahi[:2] + gap - 1e-9)
                assert apart, f"{a} and {b} closer than {gap} mm"


def test_a_part_larger_than_the_bed_is_refused_by_name():
    with pytest.raises(ExportError, match="flexure-big larger than the 60 x 60 mm bed"):
        layout_plates([plate_square("flexure-big", size=55.0)], "flat-flexure", bed_mm=(60.0, 60.0))


def test_single_plate_layout_refuses_what_needs_two():
    parts = [plate_square(f"flexure-{i:02d}") for i in range(50)]
    with pytest.raises(ExportError, match="need 2 plates"):
        layout_plate(parts, "flat-flexure")


def test_the_model_size_estimate_bounds_what_the_3mf_writer_writes(tmp_path):
    """readable_plates' estimate is at least the real 3D/3dmodel.model of a built plate (labels, pins, tabs)."""
    import zipfile

    from fabgen.export.print_plates import PlatePart, model_bytes, tpu_plates
    from fabgen.pipeline import build

    from conftest import SIXTH

    folder = build(SIXTH, tmp_path, report=False).out_dir / "sixth"
    from fabgen.export.stl import read_stl
    from fabgen.manifest import read_manifest

    manifest = read_manifest((folder / "manifest.json").read_bytes(), "manifest.json")
    for layout in ("", "-orca"):
        written = len(zipfile.ZipFile(folder / f"sixth-tpu{layout}.3mf").read("3D/3dmodel.model"))
        parts = []
        for record in manifest.flexure_parts:
            v, f = read_stl((folder / record.file).read_bytes())
            parts.append(PlatePart(record.stem, v, f, "TPU", record.infill_pct, {
                "length_mm": record.shape.length_mm, "tab_mm": record.shape.tab_mm,
                "thickness_mm": record.shape.thickness_mm, "width_mm": record.shape.width_mm}))
        (plate,) = tpu_plates(parts, layer_height_mm=0.25)
        estimate = sum(model_bytes(item) for item in plate)
        print(f"\nTPU model{layout}: {written} bytes written, {estimate} estimated")
        assert written <= estimate <= 2 * written


def test_a_plate_whose_model_would_pass_validates_cap_is_split_in_order():
    from fabgen.export.plate import PlateItem
    from fabgen.export.print_plates import model_bytes, readable_plates

    v, f = np.zeros((1000, 3)), np.zeros((2000, 3), dtype=np.int64)
    items = tuple(PlateItem(f"p{i}", v, f, np.eye(4)) for i in range(10))
    each = model_bytes(items[0])
    assert each == 80 * 1000 + 60 * 2000 + 8192
    split = readable_plates([items[:4], items[4:]], entry_bytes=int(3 * each / 0.75) + 1)  # 3 fit a plate
    assert [[i.name for i in plate] for plate in split] == [
        ["p0", "p1", "p2"], ["p3"], ["p4", "p5", "p6"], ["p7", "p8", "p9"]]
    assert readable_plates([items], entry_bytes=1) == tuple((item,) for item in items)  # one part each, at least

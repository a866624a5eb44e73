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

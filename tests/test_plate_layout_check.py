"""validate's plate.layout check: two objects placed on top of each other are named, one line each."""

import numpy as np

from conftest import SIXTH

from fabgen.export.plate import PlateItem
from fabgen.export.threemf import export_3mf, read_3mf
from fabgen.pipeline import build, read_tree
from fabgen.validation import validate_files


def test_overlapping_objects_on_a_plate_fail_by_name(tmp_path):
    files = {f"sixth/{k}": v for k, v in read_tree(build(SIXTH, tmp_path).out_dir / "sixth").items()}
    objects = read_3mf(files["sixth/sixth-tpu.3mf"])
    items = []
    for obj in objects:
        transform = np.array(obj.transform)
        if obj.name == "flexure-02":  # onto flexure-01, 3 mm off
            transform[:3, 3] = np.array(objects[0].transform)[:3, 3] + (3.0, 0.0, 0.0)
        items.append(PlateItem(obj.name, obj.vertices_mm, obj.faces, transform,
                               float(obj.infill["cura"])))
    files["sixth/sixth-tpu.3mf"] = export_3mf(items, plate_name="sixth-tpu")
    report = validate_files(files)
    failed = [r for r in report.failures if r.check == "plate.layout"]
    assert len(failed) == 1 and failed[0].item == "sixth-tpu.3mf"
    assert failed[0].measured == "flexure-01 overlaps flexure-02"
    assert all(r.passed for r in report.results if r.check != "plate.layout")

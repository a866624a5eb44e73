"""validate's plate.layout check: two objects placed on top of each other are named, one line each."""

import io
import zipfile

import numpy as np

from conftest import SIXTH

from fabgen.export.threemf import MODEL_PATH, format_transform
from fabgen.export.threemf_read import read_3mf
from fabgen.pipeline import build, read_tree
from fabgen.validation import validate_files


def test_overlapping_objects_on_a_plate_fail_by_name(tmp_path):
    files = {f"sixth/{k}": v for k, v in read_tree(build(SIXTH, tmp_path).out_dir / "sixth").items()}
    objects = {obj.name: obj for obj in read_3mf(files["sixth/sixth-tpu.3mf"])}
    moved = np.array(objects["flexure-02"].transform)  # onto flexure-01, 3 mm off; every setting kept
    moved[:3, 3] = np.array(objects["flexure-01"].transform)[:3, 3] + (3.0, 0.0, 0.0)
    item = objects["flexure-02"]
    old = f'objectid="{item.object_id}" transform="{format_transform(item.transform)}"'
    new = f'objectid="{item.object_id}" transform="{format_transform(moved)}"'
    source = zipfile.ZipFile(io.BytesIO(files["sixth/sixth-tpu.3mf"]))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == MODEL_PATH:
                assert old in data.decode()
                data = data.decode().replace(old, new).encode()
            target.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    files["sixth/sixth-tpu.3mf"] = buffer.getvalue()
    report = validate_files(files)
    failed = [r for r in report.failures if r.check == "plate.layout"]
    assert len(failed) == 1 and failed[0].item == "sixth-tpu.3mf"
    assert failed[0].measured == "flexure-01 overlaps flexure-02"
    assert all(r.passed for r in report.results if r.check != "plate.layout")

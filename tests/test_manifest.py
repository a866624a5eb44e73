"""Issue 8 §1: the manifest as typed records, one JSON conversion, one error type naming the field."""

from __future__ import annotations

import copy
import dataclasses
import json
import re
import types

import pytest

from fabgen.design import load_design
from fabgen.enums import ChannelKind, DesignMethod, PartRole, Side, Slicer, TendonModel
from fabgen.errors import ManifestError
from fabgen.export.jsondoc import export_json
from fabgen.fabrication import finger_files
from fabgen.geometry.shapes import FlexureShape, LinkShape
from fabgen.manifest import (MANIFEST_VERSION, FingerManifest, manifest_json, read_manifest,
                             record_fields)
from fabgen.solution import solve_finger

from conftest import ROOT, SECOND, SIXTH, TEMPLATES

NAME = "sixth/manifest.json"


def made(path):
    design = load_design(path)
    return finger_files(design, solve_finger(design, design.fingers[0]))


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """The manifest of every design method, and switched joints with crossing links."""
    folder = tmp_path_factory.mktemp("designs")
    first = TEMPLATES / "fingertip-first-synergy.yaml"
    for csv in TEMPLATES.glob("*.csv"):
        (folder / csv.name).write_bytes(csv.read_bytes())
    paper = folder / "paper.yaml"
    paper.write_text(first.read_text().replace("design_method: fit", "design_method: paper"))
    return {name: made(path) for name, path in
            (("sixth", SIXTH), ("second", SECOND), ("fit", first), ("paper", paper))}


def document(builds, name="sixth") -> dict:
    return json.loads(builds[name].files["manifest.json"])


def test_record_to_json_to_record_is_equal(builds):
    for name, result in builds.items():
        record = result.manifest
        data = export_json(manifest_json(record))
        assert data == result.files["manifest.json"], name  # the bytes fabrication wrote
        again = read_manifest(data, NAME)
        assert again == record and export_json(manifest_json(again)) == data, name
        assert json.loads(data)["fabgen_manifest"] == MANIFEST_VERSION == 5


def test_a_manifest_read_again_is_the_same_frozen_record_and_a_changed_one_is_read_anew(builds):
    data = builds["sixth"].files["manifest.json"]
    first = read_manifest(data, NAME)
    assert read_manifest(bytearray(data), NAME) is first  # kept by its bytes
    changed = data.replace(b'"modules": 7', b'"modules": 6', 1)
    assert changed != data
    with pytest.raises(ManifestError):  # an error is raised every time, never kept
        read_manifest(changed, NAME)
    with pytest.raises(ManifestError):
        read_manifest(changed, NAME)
    with pytest.raises((AttributeError, TypeError, dataclasses.FrozenInstanceError)):
        first.parts[0].shape.length_mm = 1.0  # what is kept cannot be changed in place
    with pytest.raises(TypeError):
        first.plates[0].objects[0].settings["prusaslicer"] = {}


def test_a_manifest_over_the_kept_size_is_read_every_time(builds, monkeypatch):
    from fabgen.manifest import codec

    data = builds["sixth"].files["manifest.json"]
    monkeypatch.setattr(codec, "KEPT_MANIFEST_BYTES", len(data) - 1)
    first, second = read_manifest(data, NAME), read_manifest(data, NAME)
    assert first == second and first is not second


def test_records_come_back_as_their_types(builds):
    m = builds["second"].manifest
    assert isinstance(m, FingerManifest) and m.tendon_model is TendonModel.EXACT
    assert m.sides == (Side.SWITCHED,) + (Side.STRAIGHT,) * 6
    for part in m.parts:
        flat = part.role is PartRole.FLEXURE or part.stem == "fit-coupon-tab"
        assert isinstance(part.shape, FlexureShape if flat else LinkShape)
    assert [p.stem for p in m.link_parts][:2] == ["link-00-base", "link-01-crossing"]
    assert m.link_parts[1].channel is ChannelKind.CROSSING and m.flexure_parts[0].channel is None
    assert document(builds, "second")["parts"][2]["shape"]["kind"] == "link"
    settings = m.joints[0].print_settings
    assert isinstance(settings, types.MappingProxyType) and set(settings) == set(Slicer)
    with pytest.raises(TypeError):
        settings[Slicer.CURA] = {}
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.joints[0].infill_pct = 50.0
    assert isinstance(m.prediction.joint_angles_rad, tuple)
    methods = {name: r.manifest.design_method for name, r in builds.items()}
    assert methods["fit"].method is DesignMethod.FIT and methods["fit"].ik is None
    assert methods["fit"].fit.poorly_determined_joints  # 1-based joint numbers
    assert methods["paper"].method is DesignMethod.PAPER and methods["paper"].fit is None
    assert methods["paper"].ik.max_residual_mm < 1e-6
    assert methods["sixth"] == dataclasses.replace(methods["sixth"], ik=None, fit=None)
    # samples where a joint did not move are None (JSON null), not NaN
    per_sample = builds["fit"].manifest.prediction.per_sample_stiffness_nmm_per_rad
    assert all(v is None or v == v for row in per_sample for v in row)


def test_the_print_records_say_how_each_plate_prints(builds):
    """Issue 9: the printer and its layers, Table I's provenance, and every plate file's objects with their settings."""
    from fabgen.export.print_intent import flexure_intent, slicer_settings

    m = builds["sixth"].manifest
    assert (m.printer.nozzle_mm, m.printer.layer_step_mm, m.printer.bed_mm) == (0.4, 0.05, (200.0, 200.0))
    assert (m.printer.layer_height_mm, m.printer.flexure_layers) == (0.25, 10)
    provenance = m.material.table_provenance
    assert provenance.measured_with_print_settings == "unknown" and "Calibrate" in provenance.note
    assert "your printer" in provenance.calibration
    files = {p.file: p for p in m.plates}
    assert sorted(files) == sorted(f"sixth-{kind}{suffix}.3mf" for kind in ("tpu", "abs", "multi")
                                   for suffix in ("", "-orca"))
    for plate in m.plates:
        assert plate.bed_mm == m.printer.bed_mm
        assert plate.slicers == ((Slicer.PRUSASLICER,) if plate.layout == "prusaslicer"
                                 else (Slicer.ORCASLICER, Slicer.CURA))
    infill = {j.plate.object: j.infill_pct for j in m.joints}
    assert {j.plate.file for j in m.joints} == {"sixth-tpu.3mf"}
    for name in ("sixth-tpu.3mf", "sixth-tpu-orca.3mf", "sixth-multi.3mf", "sixth-multi-orca.3mf"):
        plate = files[name]
        multi = plate.material == "TPU+ABS"
        for obj in plate.objects:
            if not obj.name.startswith("flexure"):
                assert multi and obj.extruder == 1 and obj.modifiers == ()
                continue
            assert obj.infill_pct == infill[obj.name] and obj.extruder == (2 if multi else None)
            intent = flexure_intent(infill[obj.name], 0.25, extruder=obj.extruder)
            assert dict(obj.settings) == {s: slicer_settings(intent, s) for s in plate.slicers}, (name, obj.name)
            assert [t.name for t in obj.modifiers] == ["tab-proximal", "tab-distal"]
            for tab in obj.modifiers:
                assert set(tab.settings) == set(plate.slicers)
                for slicer, settings in tab.settings.items():
                    key = {"prusaslicer": "fill_density", "orcaslicer": "sparse_infill_density",
                           "cura": "infill_sparse_density"}[slicer]
                    assert settings[key] == ("100" if slicer == "cura" else "100%")
    orca_ids = [o.id for o in files["sixth-tpu-orca.3mf"].objects]
    assert orca_ids == [4 * i for i in range(1, 8)]  # the object over each flexure's part and two tabs


def decode_error(builds, edit) -> str:
    doc = copy.deepcopy(document(builds))
    edit(doc)
    with pytest.raises(ManifestError) as caught:
        read_manifest(json.dumps(doc).encode(), NAME)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{NAME}: ") and len(message) < 400
    return message.removeprefix(f"{NAME}: ")


def _set(path: str, value):
    def edit(doc):
        *parents, last = re.findall(r"\w+|\[\d+\]", path)
        for key in parents:
            doc = doc[int(key[1:-1])] if key.startswith("[") else doc[key]
        key = int(last[1:-1]) if last.startswith("[") else last
        if value is KeyError:
            del doc[key]
        else:
            doc[key] = value
    return edit


@pytest.mark.parametrize("path, value, message", [
    ("parts[3].bounds_mm", KeyError, "parts[3].bounds_mm: missing"),
    ("joints[0].infill_pct", "abc", "joints[0].infill_pct: must be a number, got 'abc'"),
    ("joints[0].infill_pct", None, "joints[0].infill_pct: must be a number, got null"),
    ("joints[2].stiffness_spread.samples_used", 2.5,
     "joints[2].stiffness_spread.samples_used: must be an integer, got 2.5"),
    ("parts[0].print_transform", [[1, 0, 0, 0]] * 3,
     "parts[0].print_transform: must be a list of 4 lists of 4 numbers, got a list of 3"),
    ("parts[0].print_transform[1]", [0, 1, 0],
     "parts[0].print_transform[1]: must be a list of 4 numbers, got a list of 3"),
    ("parts[0].print_transform", "identity",
     "parts[0].print_transform: must be a list of 4 lists of 4 numbers, got 'identity'"),
    ("parts[1].shape.kind", "cube", "parts[1].shape.kind: must be one of flexure, link, got 'cube'"),
    ("parts[1].shape.kind", KeyError, "parts[1].shape.kind: missing"),
    ("parts[1].shape.kind", ["link"], "parts[1].shape.kind: must be one of flexure, link, got a list of 1"),
    ("joints[0].infill_pct", "y" * 500, "joints[0].infill_pct: must be a number, got 'yyyy"),
    ("parts[1].shape.kind", "link", "parts[1].shape.thickness_mm: unknown field"),  # read as a link
    ("joints[0].routing", "sideways", "joints[0].routing: must be one of straight, switched, got 'sideways'"),
    ("parts[0].role", "wheel", "parts[0].role: must be one of base, flexure, link, tip, coupon, got 'wheel'"),
    ("parts[0].colour", "red", "parts[0].colour: unknown field"),
    ("parts[0].shape.tendon_offset_mm", 7.5, "parts[0].shape: invalid LinkShape: tendon_offset_mm"),
    ("joints[0].print_settings.prusaslicer.perimeters", 1,
     "joints[0].print_settings.prusaslicer.perimeters: must be text, got 1"),
    ("joints[0].print_settings.bambu", {}, "joints[0].print_settings.bambu: must be one of"),
    ("design_method.fit", {"match": "points"}, "design_method.fit.sensitivity_mm_per_log_k: missing"),
    ("prediction.joint_angles_rad[4]", [0.0] * 6,
     "prediction.joint_angles_rad[4]: must have 7 values (one per joint), got 6"),
    ("prediction.error_mm", [0.0], "prediction.error_mm: must have 21 samples (as force_n), got 1"),
    ("joints[1].index", 5, "joints[1].index: must be 2 (joints in order from 1), got 5"),
    ("parts[2].module", 9, "parts: must hold one link per module 0 to 7"),
    ("parts[0].role", "tip", "parts[0].role: module 0 must be base, got tip"),
    ("modules", 6, "joints: must list 6 joints (modules), got 7"),
    ("plates[1].objects[0].settings.cura.wall_line_count", 1,
     "plates[1].objects[0].settings.cura.wall_line_count: must be text, got 1"),
    ("plates[0].layout", "cura", "plates[0].layout: must be one of prusaslicer, components, got 'cura'"),
    ("plates[4].material", "PLA", "plates[4].material: must be one of TPU, ABS, TPU+ABS, got 'PLA'"),
    ("plates[0].objects[2].modifiers[0].name", KeyError, "plates[0].objects[2].modifiers[0].name: missing"),
    ("printer.flexure_layers", 9.5, "printer.flexure_layers: must be an integer, got 9.5"),
    ("material.table_provenance", KeyError, "material.table_provenance: missing"),
])
def test_a_bad_field_is_named_in_one_line(builds, path, value, message):
    assert decode_error(builds, _set(path, value)).startswith(message)


@pytest.mark.parametrize("version, message", [
    (1, "written by an older fabgen (manifest version 1); rebuild with fabgen build"),
    (2, "written by an older fabgen (manifest version 2); rebuild with fabgen build"),
    (3, "written by an older fabgen (manifest version 3); rebuild with fabgen build"),
    (KeyError, "written by an older fabgen (no manifest version); rebuild with fabgen build"),
    (3, "written by an older fabgen (manifest version 3); rebuild with fabgen build"),
    (4, "written by an older fabgen (manifest version 4); rebuild with fabgen build"),
    (6, "written by a newer fabgen (manifest version 6); this fabgen reads version 5"),
    ("5", "fabgen_manifest: must be an integer, got '5'"),
    (True, "fabgen_manifest: must be an integer, got true"),
])
def test_another_version_is_refused(builds, version, message):
    assert decode_error(builds, _set("fabgen_manifest", version)) == message


def test_unreadable_json_is_not_a_manifest():
    for data in (b"{not json", b"[1, 2]", b'{"fabgen_manifest": NaN}', b"\xff\xfe", b"[" * 100_000):
        with pytest.raises(ManifestError, match=f"^{NAME}: not a fabgen manifest"):
            read_manifest(data, NAME)


def readme_fields() -> set[str]:
    """Field paths in the first column of the README's manifest table."""
    text = (ROOT / "README.md").read_text()
    after = text.split("<!-- manifest fields -->\n")[1].splitlines()
    table = after[: next(i for i, line in enumerate(after) if not line.startswith("|"))]
    rows = [line for line in table if line.startswith("| `")]
    return {path for row in rows for path in re.findall(r"`([^`]+)`", row.split(" | ")[0])}


def test_readme_documents_every_manifest_field():
    fields = {"fabgen_manifest", *record_fields()}
    documented = readme_fields()
    assert not fields - documented, f"add to the README's manifest table: {sorted(fields - documented)}"
    assert not documented - fields, f"not manifest fields: {sorted(documented - fields)}"

"""The two 3MF layouts: modifier volumes for PrusaSlicer, components and parts for Orca/Bambu and Cura.

Orca and Bambu Studio cannot be installed here, so their files are checked
against what their source reads (see :mod:`fabgen.export.threemf_orca`): the
objects and parts it builds, and every key its own export writes.
"""

from __future__ import annotations

import io
import json
import struct
import xml.etree.ElementTree as ET
import zipfile
import zlib

import numpy as np
import pytest
from conftest import SIXTH
from fidelity import built_parts

from fabgen.export.png import png_bytes
from fabgen.export.print_intent import SLICERS, flexure_intent, slicer_settings, tab_intent
from fabgen.export.print_plates import PlatePart, multi_material_plates, plate_files, tpu_plates
from fabgen.export.slicer_profile import FLEXURE_PRINT_SETTINGS, plate_print_config, profile_values
from fabgen.export.threemf import CORE_NS, export_3mf
from fabgen.export.threemf_orca import orca_defaults
from fabgen.export.threemf_read import read_3mf
from fabgen.geometry.mesh import mesh_volume
from fabgen.pipeline import build

CORE = f"{{{CORE_NS}}}"
ORCA_LEGACY = {("sparse_infill_pattern", "zig-zag")}
"""Values Orca converts on load (``PrintConfigDef::handle_legacy``: zig-zag -> rectilinear), which Bambu
Studio still uses, so fabgen writes them for both."""


@pytest.fixture(scope="module")
def plates(tmp_path_factory):
    folder = build(SIXTH, tmp_path_factory.mktemp("layouts")).out_dir / "sixth"
    parts = [PlatePart(p.name, p.vertices_mm, p.faces, "TPU" if p.role == "flexure" else "ABS", p.infill_pct,
                       p.shape) for p in built_parts(folder)]
    tpu = tpu_plates([p for p in parts if p.material == "TPU"], layer_height_mm=0.25)
    multi = multi_material_plates(parts, layer_height_mm=0.25)
    files = {**plate_files(tpu, "sixth-tpu", plate_print_config("tpu", layer_height_mm=0.25)),
             **plate_files(multi, "sixth-multi", plate_print_config("multi", layer_height_mm=0.25))}
    return {"tpu": tpu[0], "multi": multi[0], "files": files}


def _entries(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def test_prusaslicer_layout_gives_each_tab_a_modifier_volume_over_its_own_triangles(plates):
    entries = _entries(plates["files"]["sixth-tpu.3mf"])
    model = ET.fromstring(entries["3D/3dmodel.model"])
    meta = {m.get("name"): m.text for m in model.findall(f"{CORE}metadata")}
    assert meta["slic3rpe:Version3mf"] == "1"  # or PrusaSlicer 2.5 leaves the modifiers at the origin
    objects = {o.get("id"): o for o in model.iter(f"{CORE}object")}
    config = ET.fromstring(entries["Metadata/Slic3r_PE_model.config"])
    for obj, item in zip(config.iter("object"), plates["tpu"]):
        triangles = len(list(objects[obj.get("id")].iter(f"{CORE}triangle")))
        volumes = obj.findall("volume")
        ranges = [(int(v.get("firstid")), int(v.get("lastid"))) for v in volumes]
        assert ranges[0] == (0, len(item.faces) - 1) and ranges[-1][1] == triangles - 1
        assert all(b[0] == a[1] + 1 for a, b in zip(ranges, ranges[1:]))  # contiguous, in order
        kinds = [{m.get("key"): m.get("value") for m in v.findall("metadata")} for v in volumes]
        assert [k["volume_type"] for k in kinds] == ["ModelPart", "ParameterModifier", "ParameterModifier"]
        assert all(k["modifier"] == "1" and k["fill_density"] == "100%" for k in kinds[1:])
        settings = {m.get("key"): m.get("value") for m in obj.findall("metadata")}
        assert settings == {"name": item.name, **slicer_settings(item.settings, "prusaslicer")}


def test_read_back_separates_the_part_from_its_modifiers(plates):
    for obj, item in zip(read_3mf(plates["files"]["sixth-tpu.3mf"]), plates["tpu"]):
        assert mesh_volume(obj.vertices_mm, obj.faces) == pytest.approx(mesh_volume(item.vertices_mm, item.faces))
        assert [m.name for m in obj.modifiers] == ["tab-proximal", "tab-distal"]
        tab = item.modifiers[0]
        assert np.allclose(obj.modifiers[0].vertices_mm, tab.vertices_mm)
    for obj, item in zip(read_3mf(plates["files"]["sixth-tpu-orca.3mf"]), plates["tpu"]):
        assert obj.name == item.name and len(obj.faces) == len(item.faces)
        assert [m.settings["orcaslicer"]["sparse_infill_density"] for m in obj.modifiers] == ["100%", "100%"]
        assert obj.infill == {"orcaslicer": f"{item.infill_pct:g}%", "cura": f"{item.infill_pct:g}"}


def test_tab_boxes_sit_inside_the_flexure_and_cover_its_tabs(plates):
    for item in plates["tpu"]:
        body_low, body_high = np.min(item.vertices_mm, axis=0), np.max(item.vertices_mm, axis=0)
        for modifier in item.modifiers:
            low, high = np.min(modifier.vertices_mm, axis=0), np.max(modifier.vertices_mm, axis=0)
            assert np.all(low > body_low - 1e-9) and np.all(high < body_high + 1e-9)
            assert np.all(high - low >= [0, body_high[1] - body_low[1] - 0.03, body_high[2] - body_low[2] - 0.03])
        inner = sorted(np.max(m.vertices_mm, axis=0)[0] if i == 0 else np.min(m.vertices_mm, axis=0)[0]
                       for i, m in enumerate(item.modifiers))
        assert inner[1] - inner[0] == pytest.approx(13.0)  # the free length l between the tabs


def test_components_layout_is_one_volume_per_part_with_its_subtype(plates):
    entries = _entries(plates["files"]["sixth-multi-orca.3mf"])
    model = ET.fromstring(entries["3D/3dmodel.model"])
    objects = {o.get("id"): o for o in model.iter(f"{CORE}object")}
    config = ET.fromstring(entries["Metadata/model_settings.config"])
    tops = [item.get("objectid") for item in model.iter(f"{CORE}item")]
    assert [o.get("id") for o in config.findall("object")] == tops
    for obj, item in zip(config.findall("object"), plates["multi"]):
        components = [c.get("objectid") for c in objects[obj.get("id")].iter(f"{CORE}component")]
        parts = obj.findall("part")
        assert [p.get("id") for p in parts] == components  # Orca: a part per component, matched by id
        assert all(objects[c].find(f"{CORE}mesh") is not None for c in components)
        assert [p.get("subtype") for p in parts] == ["normal_part"] + ["modifier_part"] * len(item.modifiers)
        settings = {m.get("key"): m.get("value") for m in obj.findall("metadata")}
        assert settings["extruder"] == str(item.settings.extruder)
        assert settings == {"name": item.name, **slicer_settings(item.settings, "orcaslicer")}
    plate = config.find("plate")
    instances = [{m.get("key"): m.get("value") for m in i.findall("metadata")}["object_id"]
                 for i in plate.findall("model_instance")]
    assert instances == tops


def test_cura_reads_the_components_as_a_group_with_infill_meshes(plates):
    model = ET.fromstring(_entries(plates["files"]["sixth-tpu-orca.3mf"])["3D/3dmodel.model"])
    objects = {o.get("id"): o for o in model.iter(f"{CORE}object")}
    item = plates["tpu"][0]
    top = objects[next(model.iter(f"{CORE}item")).get("objectid")]
    children = [objects[c.get("objectid")] for c in top.iter(f"{CORE}component")]

    def cura(element):
        return {m.get("name")[5:]: m.text for m in element.iter(f"{CORE}metadata")}

    body, *tabs = children
    assert cura(body)["infill_sparse_density"] == f"{item.infill_pct:g}"
    assert cura(body)["infill_line_distance"] == slicer_settings(item.settings, "cura")["infill_line_distance"]
    for tab in tabs:
        assert cura(tab) == slicer_settings(tab_intent(), "cura", "volume")
        assert cura(tab)["infill_mesh"] == "True" and cura(tab)["infill_sparse_density"] == "100"


def test_orca_metadata_is_what_its_export_writes(plates):
    model = ET.fromstring(_entries(plates["files"]["sixth-tpu-orca.3mf"])["3D/3dmodel.model"])
    meta = {m.get("name"): m.text for m in model.findall(f"{CORE}metadata")}
    data = orca_defaults()
    assert meta["Application"] == f"BambuStudio-{data['slic3r_version']}"  # what makes Orca/Bambu trust the file
    assert meta["OrcaSlicer"] == data["orcaslicer_version"] and meta["BambuStudio:3mfVersion"] == "1"
    assert "@" in data["source"] and "OrcaSlicer/OrcaSlicer" in data["source"]


def test_project_settings_hold_every_key_orcas_export_writes(plates):
    data = orca_defaults()
    for name, filaments in (("sixth-tpu-orca.3mf", 1), ("sixth-multi-orca.3mf", 2)):
        settings = json.loads(_entries(plates["files"][name])["Metadata/project_settings.config"])
        assert set(data["settings"]) <= set(settings)
        assert list(settings) == sorted(settings)  # Orca's JSON is a sorted map
        assert (settings["name"], settings["from"], settings["version"]) == ("project_settings", "project",
                                                                            data["slic3r_version"])
        for key, value in settings.items():
            if key in data["vector_keys"]:
                assert isinstance(value, list) and all(isinstance(v, str) for v in value), key
            else:
                assert isinstance(value, str), key
        for key in data["filament_keys"]:
            if key in data["vector_keys"] and settings[key] != ["nil"]:
                assert len(settings[key]) == filaments, key
        assert len(settings["flush_volumes_matrix"]) == filaments ** 2
    tpu = json.loads(_entries(plates["files"]["sixth-tpu-orca.3mf"])["Metadata/project_settings.config"])
    assert {k: tpu[k] for k in FLEXURE_PRINT_SETTINGS["orcaslicer"]} == dict(FLEXURE_PRINT_SETTINGS["orcaslicer"])
    multi = json.loads(_entries(plates["files"]["sixth-multi-orca.3mf"])["Metadata/project_settings.config"])
    assert multi["nozzle_temperature"] == ["245", "230"] and multi["filament_type"] == ["ABS", "TPU"]


def test_every_orca_key_fabgen_writes_is_an_orca_option_with_a_valid_value():
    data = orca_defaults()
    written = {}
    for intent in (flexure_intent(35.0, 0.25, extruder=2), tab_intent()):
        for scope in ("object", "volume", "global"):
            written.update(slicer_settings(intent, "orcaslicer", scope))
    written.update(profile_values("orcaslicer", "tpu"))
    written.update(profile_values("orcaslicer", "abs"))
    for slicer_config in (plate_print_config("tpu"), plate_print_config("abs"), plate_print_config("multi")):
        written.update(slicer_config["orcaslicer"])
    known = set(data["settings"]) | {"extruder", "profile_name"}  # extruder: a per-object key (normalize_fdm)
    assert sorted(set(written) - known) == []
    for key, value in written.items():
        allowed = data["enum_values"].get(key)
        if allowed is not None and (key, value) not in ORCA_LEGACY:
            assert value in allowed, (key, value, allowed)


def test_thumbnails_are_pngs_of_the_plate(plates):
    entries = _entries(plates["files"]["sixth-multi-orca.3mf"])
    for name, size in (("Metadata/plate_1.png", 256), ("Metadata/plate_1_small.png", 128)):
        data = entries[name]
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        width, height = struct.unpack(">II", data[16:24])
        assert (width, height) == (size, size)
    prusa = _entries(plates["files"]["sixth-multi.3mf"])
    assert "Metadata/thumbnail.png" in prusa
    assert b"thumbnail.png" in prusa["_rels/.rels"]


def test_png_round_trip():
    image = np.zeros((3, 2, 4), dtype=np.uint8)
    image[1, 1] = (10, 20, 30, 255)
    data = png_bytes(image)
    length = struct.unpack(">I", data[33:37])[0]
    raw = zlib.decompress(data[41:41 + length])
    rows = [raw[i * 9 + 1:(i + 1) * 9] for i in range(3)]
    assert np.array_equal(np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(3, 2, 4), image)


def test_both_layouts_are_byte_identical_on_two_builds(plates, tmp_path):
    folder = build(SIXTH, tmp_path).out_dir / "sixth"
    parts = [PlatePart(p.name, p.vertices_mm, p.faces, "TPU" if p.role == "flexure" else "ABS", p.infill_pct,
                       p.shape) for p in built_parts(folder)]
    again = plate_files(multi_material_plates(parts, layer_height_mm=0.25), "sixth-multi",
                        plate_print_config("multi", layer_height_mm=0.25))
    for name, data in again.items():
        assert data == plates["files"][name], name


def test_every_slicer_gets_the_same_intent(plates):
    item = plates["tpu"][0]
    objects = read_3mf(plates["files"]["sixth-tpu.3mf"])
    for slicer in SLICERS:
        expected = slicer_settings(item.settings, slicer)
        got = objects[0].settings[slicer]
        assert expected.items() <= got.items(), slicer
    assert export_3mf(plates["tpu"], plate_name="p") == export_3mf(plates["tpu"], plate_name="p")

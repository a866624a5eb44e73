"""Tests for fabgen.export.plate and fabgen.export.threemf: plate layout and the 3MF package."""

from __future__ import annotations

import io
import itertools
import json
import re
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
import trimesh
from conftest import SIXTH

from fabgen.errors import ExportError
from fabgen.export.plate import PlateItem, layout_plate
from fabgen.export.slicer_profile import plate_print_config
from fabgen.export.threemf import CURA_NS, export_3mf, format_number, format_transform
from fabgen.geometry import FlexureShape, build_flexure
from fabgen.geometry.mesh import mesh_volume
from fabgen.fabrication import build_part, plan_parts
from fabgen.pipeline import solve

CORE = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
EXPECTED_ENTRIES = ["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model", "Metadata/Slic3r_PE.config",
                    "Metadata/Slic3r_PE_model.config", "Metadata/model_settings.config",
                    "Metadata/project_settings.config"]
BED = (200.0, 200.0)
GAP = 5.0


@pytest.fixture(scope="module")
def template():
    """The template finger's flexures (with their infill) and links, as (name, vertices, faces)."""
    design, solutions = solve(SIXTH)
    solution = solutions[0]
    flexures, links = [], []
    for plan in plan_parts(solution, design):
        if plan.role == "coupon":
            continue
        part = build_part(plan)
        (flexures if plan.role == "flexure" else links).append((plan.name, part.vertices_mm, part.faces))
    infill = {f"flexure-{i:02d}": float(v) for i, v in enumerate(solution.infill.infill_pct, start=1)}
    return flexures, links, infill


@pytest.fixture(scope="module")
def tpu_items(template):
    flexures, _, infill = template
    return layout_plate(flexures, "flat-flexure", infill_pct=infill, bed_mm=BED, gap_mm=GAP, plate_name="sixth-tpu")


@pytest.fixture(scope="module")
def abs_items(template):
    _, links, _ = template
    return layout_plate(links, "link-upright", bed_mm=BED, gap_mm=GAP, plate_name="sixth-abs")


@pytest.fixture(scope="module")
def tpu_3mf(tpu_items):
    return export_3mf(tpu_items, plate_name="sixth-tpu", print_config=plate_print_config("tpu"))


@pytest.fixture(scope="module")
def abs_3mf(abs_items):
    return export_3mf(abs_items, plate_name="sixth-abs", print_config=plate_print_config("abs"))


def _entries(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def _model(data: bytes) -> ET.Element:
    return ET.fromstring(_entries(data)["3D/3dmodel.model"])


def _objects(data: bytes) -> dict[str, ET.Element]:
    return {obj.get("name"): obj for obj in _model(data).iter(f"{CORE}object")}


# ---------------------------------------------------------------- package


@pytest.mark.parametrize("plate", ["tpu_3mf", "abs_3mf"])
def test_core_parts_and_content_types(plate, request):
    data = request.getfixturevalue(plate)
    entries = _entries(data)
    assert list(entries) == EXPECTED_ENTRIES
    types = ET.fromstring(entries["[Content_Types].xml"])
    ns = "{http://schemas.openxmlformats.org/package/2006/content-types}"
    defaults = {d.get("Extension"): d.get("ContentType") for d in types.iter(f"{ns}Default")}
    overrides = {o.get("PartName"): o.get("ContentType") for o in types.iter(f"{ns}Override")}
    assert defaults["model"] == "application/vnd.ms-package.3dmanufacturing-3dmodel+xml"
    assert defaults["rels"] == "application/vnd.openxmlformats-package.relationships+xml"
    for name in entries:  # every part has a content type (OPC)
        if name != "[Content_Types].xml":
            assert f"/{name}" in overrides or name.rsplit(".", 1)[-1] in defaults, name
    assert set(overrides) <= {f"/{name}" for name in entries}
    rels = ET.fromstring(entries["_rels/.rels"])
    (rel,) = list(rels)
    assert rel.get("Target") == "/3D/3dmodel.model"
    assert rel.get("Type") == "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"


@pytest.mark.parametrize("plate", ["tpu_3mf", "abs_3mf"])
def test_xml_parses_and_model_is_millimetres(plate, request):
    data = request.getfixturevalue(plate)
    entries = _entries(data)
    for name, raw in entries.items():
        if name.endswith((".xml", ".rels", ".model", "model.config", "model_settings.config")):
            ET.fromstring(raw)
    json.loads(entries["Metadata/project_settings.config"])
    model = _model(data)
    assert model.tag == f"{CORE}model"
    assert model.get("unit") == "millimeter"
    assert f'xmlns:cura="{CURA_NS}"' in entries["3D/3dmodel.model"].decode()
    assert "UUID" not in entries["3D/3dmodel.model"].decode()


@pytest.mark.parametrize("plate, items", [("tpu_3mf", "tpu_items"), ("abs_3mf", "abs_items")])
def test_object_ids_unique_and_build_items_place_every_object(plate, items, request):
    data, placed = request.getfixturevalue(plate), request.getfixturevalue(items)
    model = _model(data)
    objects = list(model.iter(f"{CORE}object"))
    ids = [obj.get("id") for obj in objects]
    assert len(set(ids)) == len(ids) == len(placed)
    assert [obj.get("name") for obj in objects] == [item.name for item in placed]
    assert all(obj.get("type") == "model" for obj in objects)
    build = list(model.find(f"{CORE}build"))
    assert [b.get("objectid") for b in build] == ids
    for element, item in zip(build, placed):
        numbers = [float(v) for v in element.get("transform").split()]
        assert len(numbers) == 12
        matrix = np.eye(4)
        matrix[:3, :3] = np.reshape(numbers[:9], (3, 3)).T  # 3MF rows -> column-vector form
        matrix[:3, 3] = numbers[9:]
        assert np.array_equal(matrix, item.transform)


def test_three_slicers_metadata_agree_with_requested_infill(tpu_3mf, template):
    _, _, infill = template
    entries = _entries(tpu_3mf)
    objects = _objects(tpu_3mf)
    id_of = {name: obj.get("id") for name, obj in objects.items()}
    assert set(id_of) == set(infill)

    prusa = ET.fromstring(entries["Metadata/Slic3r_PE_model.config"])
    orca = ET.fromstring(entries["Metadata/model_settings.config"])
    for name, pct in infill.items():
        (p_obj,) = [o for o in prusa.iter("object") if o.get("id") == id_of[name]]
        meta = {m.get("key"): m.get("value") for m in p_obj.findall("metadata")}
        assert all(m.get("type") == "object" for m in p_obj.findall("metadata"))
        assert meta["name"] == name
        assert meta["fill_density"].endswith("%") and float(meta["fill_density"][:-1]) == pct

        (o_obj,) = [o for o in orca.iter("object") if o.get("id") == id_of[name]]
        meta = {m.get("key"): m.get("value") for m in o_obj.findall("metadata")}
        assert meta["name"] == name
        assert meta["sparse_infill_density"].endswith("%") and float(meta["sparse_infill_density"][:-1]) == pct
        assert len(o_obj.findall("part")) == 1

        group = objects[name].find(f"{CORE}metadatagroup")
        cura = {m.get("name"): m for m in group.findall(f"{CORE}metadata")}
        density = cura["cura:infill_sparse_density"]
        assert density.get("preserve") == "true" and float(density.text) == pct
        assert cura["cura:wall_line_count"].text == "1"
        assert cura["cura:top_layers"].text == cura["cura:bottom_layers"].text == "0"


def test_plate_print_configuration_per_slicer(tpu_3mf, abs_3mf):
    for data, expected in ((tpu_3mf, {"perimeters": "1", "top_solid_layers": "0", "bottom_solid_layers": "0",
                                      "solid_infill_below_area": "0", "fill_pattern": "rectilinear"}),
                           (abs_3mf, {"perimeters": "3", "fill_density": "20%"})):
        lines = _entries(data)["Metadata/Slic3r_PE.config"].decode().splitlines()
        assert not re.match(r"^; \w+ = ", lines[0]), "PrusaSlicer never reads the first line"
        settings = dict(re.match(r"^; (\w+) = (.*)$", line).groups() for line in lines[1:])
        assert all(len(line) >= 10 for line in lines[1:])
        assert expected.items() <= settings.items()
    orca = json.loads(_entries(tpu_3mf)["Metadata/project_settings.config"])
    assert {"wall_loops": "1", "top_shell_layers": "0", "bottom_shell_layers": "0",
            "minimum_sparse_infill_area": "0", "sparse_infill_pattern": "zig-zag"}.items() <= orca.items()
    orca = json.loads(_entries(abs_3mf)["Metadata/project_settings.config"])
    assert orca["wall_loops"] == "3" and orca["sparse_infill_density"] == "20%"


@pytest.mark.parametrize("plate", ["tpu_3mf", "abs_3mf"])
def test_prusa_volume_ranges_cover_each_objects_triangles(plate, request):
    data = request.getfixturevalue(plate)
    objects = {obj.get("id"): obj for obj in _model(data).iter(f"{CORE}object")}
    prusa = ET.fromstring(_entries(data)["Metadata/Slic3r_PE_model.config"])
    assert sorted(o.get("id") for o in prusa.iter("object")) == sorted(objects)
    for p_obj in prusa.iter("object"):
        triangles = len(list(objects[p_obj.get("id")].iter(f"{CORE}triangle")))
        (volume,) = p_obj.findall("volume")
        assert (int(volume.get("firstid")), int(volume.get("lastid"))) == (0, triangles - 1)
        meta = {m.get("key"): m.get("value") for m in volume.findall("metadata")}
        assert meta["volume_type"] == "ModelPart"


def test_byte_identical_on_two_calls(tpu_items, template):
    config = plate_print_config("tpu")
    first = export_3mf(tpu_items, plate_name="sixth-tpu", print_config=config)
    flexures, _, infill = template
    again = layout_plate(flexures, "flat-flexure", infill_pct=infill, bed_mm=BED, gap_mm=GAP, plate_name="sixth-tpu")
    second = export_3mf(again, plate_name="sixth-tpu", print_config=plate_print_config("tpu"))
    assert first == second
    with zipfile.ZipFile(io.BytesIO(first)) as archive:
        assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}


@pytest.mark.parametrize("plate, items", [("tpu_3mf", "tpu_items"), ("abs_3mf", "abs_items")])
def test_round_trip_through_trimesh(plate, items, request):
    data, placed = request.getfixturevalue(plate), request.getfixturevalue(items)
    scene = trimesh.load(io.BytesIO(data), file_type="3mf")
    by_name = {item.name: item for item in placed}
    assert set(scene.geometry) == set(by_name)
    nodes = scene.graph.nodes_geometry
    assert len(nodes) == len(placed)
    for node in nodes:
        matrix, geometry = scene.graph[node]
        item, mesh = by_name[geometry], scene.geometry[geometry]
        expected_volume = mesh_volume(np.asarray(item.vertices_mm), np.asarray(item.faces))
        assert len(mesh.faces) == len(item.faces)
        assert mesh.is_volume
        assert mesh.volume == pytest.approx(expected_volume, rel=1e-6)
        placed_mesh = mesh.copy()
        placed_mesh.apply_transform(matrix)
        assert placed_mesh.volume == pytest.approx(expected_volume, rel=1e-6)  # rotations are proper
        low, high = item.placed_bounds_mm()
        assert np.allclose(placed_mesh.bounds, [low, high], rtol=0, atol=1e-9)


# ---------------------------------------------------------------- layout


def _boxes(items):
    return [item.placed_bounds_mm() for item in items]


@pytest.mark.parametrize("items", ["tpu_items", "abs_items"])
def test_plate_items_apart_within_bed_and_on_z0(items, request):
    placed = request.getfixturevalue(items)
    boxes = _boxes(placed)
    for (low, high) in boxes:
        assert low[2] == pytest.approx(0.0, abs=1e-12)
        assert np.all(low[:2] >= GAP - 1e-9) and np.all(high[:2] <= np.array(BED) - GAP + 1e-9)
    for (a_low, a_high), (b_low, b_high) in itertools.combinations(boxes, 2):
        separation = np.maximum(b_low[:2] - a_high[:2], a_low[:2] - b_high[:2])
        assert separation.max() >= GAP - 1e-9, "two parts closer than the gap"
    lows = np.array([low for low, _ in boxes])
    highs = np.array([high for _, high in boxes])
    centre = (lows.min(axis=0)[:2] + highs.max(axis=0)[:2]) / 2
    assert np.allclose(centre, np.array(BED) / 2)


def test_orientations(tpu_items, abs_items):
    for item in tpu_items:  # flat: thickness (local y) along build z
        low, high = item.placed_bounds_mm()
        assert high[2] - low[2] == pytest.approx(2.5)
        assert np.allclose(item.transform[:3, :3] @ [0, 1, 0], [0, 0, 1])
    for item in abs_items:  # upright on the proximal face: local x along build z, x = 0 at the bed
        assert np.allclose(item.transform[:3, :3] @ [1, 0, 0], [0, 0, 1])
        placed = item.placed_vertices_mm()
        proximal = np.asarray(item.vertices_mm)[:, 0] == 0.0
        assert np.allclose(placed[proximal, 2], 0.0)
        assert placed[:, 2].max() == pytest.approx(14.0)
    for item in tpu_items + abs_items:
        assert np.linalg.det(item.transform[:3, :3]) == pytest.approx(1.0)
        assert not item.transform.flags.writeable and not item.vertices_mm.flags.writeable


def test_plate_that_cannot_fit_raises_naming_the_plate():
    part = build_flexure(FlexureShape(length_mm=13, tab_mm=4, thickness_mm=2.5, width_mm=21), "f")
    many = [(f"flexure-{i:02d}", part.vertices_mm, part.faces) for i in range(60)]
    with pytest.raises(ExportError, match="'crowded'"):
        layout_plate(many, "flat-flexure", plate_name="crowded")
    layout_plate(many[:49], "flat-flexure", plate_name="crowded")  # 7 x 7 just fits
    with pytest.raises(ExportError, match="'tiny'.*larger than"):
        layout_plate(many[:1], "flat-flexure", bed_mm=(25.0, 25.0), plate_name="tiny")


def test_layout_rejects_bad_input():
    part = build_flexure(FlexureShape(length_mm=13, tab_mm=4, thickness_mm=2.5, width_mm=21), "f")
    one = ("flexure-01", part.vertices_mm, part.faces)
    with pytest.raises(ExportError, match="orientation"):
        layout_plate([one], "on-edge")
    with pytest.raises(ExportError, match="unique"):
        layout_plate([one, one], "flat-flexure")
    with pytest.raises(ExportError, match="not on the plate"):
        layout_plate([one], "flat-flexure", infill_pct={"flexure-09": 30.0})


def test_export_rejects_bad_input(tpu_items):
    item = tpu_items[0]
    bad = PlateItem(item.name, item.vertices_mm, item.faces, item.transform, infill_pct=140.0)
    with pytest.raises(ExportError, match="0-100"):
        export_3mf([bad], plate_name="p")
    with pytest.raises(ExportError, match="unique"):
        export_3mf([item, item], plate_name="p")
    with pytest.raises(ExportError, match="unknown slicer"):
        export_3mf([item], plate_name="p", print_config={"simplify3d": {}})
    with pytest.raises(ExportError, match="one-line"):
        export_3mf([item], plate_name="p", print_config={"prusaslicer": {"start_gcode": "G28\nG1"}})
    nan = np.array(item.vertices_mm)
    nan[0, 0] = np.nan
    with pytest.raises(ExportError, match="non-finite"):
        export_3mf([PlateItem(item.name, nan, item.faces, item.transform)], plate_name="p")


def test_number_formatting_is_exact_and_fixed():
    for value in (0.1, 1 / 3, 12.5, -7.25e-5, 123456789.125):
        assert float(format_number(value)) == value
    assert format_number(-0.0) == "0" and format_number(21.0) == "21"
    assert format_transform(np.eye(4)) == "1 0 0 0 1 0 0 0 1 0 0 0"
    shifted = np.eye(4)
    shifted[:3, 3] = (1.5, 2, 3)
    assert format_transform(shifted).endswith(" 1.5 2 3")

"""The multi-material plate: links and flexures on one bed, each on its extruder, sliced by PrusaSlicer 2.5.

The plate is made from a real build's parts with fabgen's export API
(:func:`fabgen.export.print_plates.multi_material_plates`) and sliced with a
two-extruder printer profile the test writes. ABS is extruder 1 (``T0`` in
the G-code), TPU extruder 2 (``T1``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SIXTH
from fidelity import built_parts, flexure_figures, free_fill_filament_mm
from gcode import PRUSA_FEATURES, config_values, parse_toolpath
from slicers import prusa_slicer, slice_file

from fabgen.errors import ExportError
from fabgen.export.print_plates import (
    WIPE_TOWER_DEPTH_MM,
    PlatePart,
    multi_material_plates,
    plate_names,
    wipe_tower_position_mm,
)
from fabgen.export.print_process import ABS_BRIM_MM, MULTI_BED_TEMPERATURE_C, MULTI_EXTRUDERS
from fabgen.export.slicer_profile import export_prusa_ini, plate_print_config, profile_template, profile_values
from fabgen.export.threemf import export_3mf
from fabgen.export.threemf_read import read_3mf
from fabgen.pipeline import build

TWO_EXTRUDER_PRINTER = {
    "printer_technology": "FFF", "bed_shape": "0x0,200x0,200x200,0x200", "max_print_height": "200",
    "nozzle_diameter": "0.4,0.4", "extruder_offset": "0x0,0x0", "extruder_colour": "#FF8000,#0080FF",
    "retract_length": "0.8,0.8", "retract_length_toolchange": "4,4", "retract_speed": "35,35",
    "retract_lift": "0,0", "wipe": "0,0", "min_layer_height": "0.07,0.07", "max_layer_height": "0.3,0.3",
    "gcode_flavor": "marlin2",
}
"""A generic two-extruder (tool-changer or IDEX) printer profile."""


@pytest.fixture(scope="module")
def multi(tmp_path_factory):
    prusa_slicer()
    work = tmp_path_factory.mktemp("multi")
    folder = build(SIXTH, work / "out").out_dir / "sixth"
    built = built_parts(folder)
    parts = [PlatePart(p.name, p.vertices_mm, p.faces, "TPU" if p.role == "flexure" else "ABS", p.infill_pct, p.shape)
             for p in built]
    height = 0.25
    (items,) = multi_material_plates(parts, layer_height_mm=height)
    config = plate_print_config("multi", layer_height_mm=height)
    config["prusaslicer"].update(wipe_tower_position_mm())
    plate = work / "sixth-multi.3mf"
    plate.write_bytes(export_3mf(items, plate_name="sixth-multi", print_config=config))
    printer = work / "printer.ini"
    printer.write_text("".join(f"{k} = {v}\n" for k, v in TWO_EXTRUDER_PRINTER.items()))
    profile = work / "prusaslicer-multi-material.ini"
    profile.write_bytes(export_prusa_ini(profile_template("prusaslicer", "multi"),
                                         profile_values("prusaslicer", "multi", name=profile.stem,
                                                        layer_height_mm=height)))
    text, elapsed = slice_file(plate, work / "multi.gcode", "--load", str(printer), "--load", str(profile))
    print(f"\nPrusaSlicer sliced the multi-material plate in {elapsed:.1f} s")
    return {"items": items, "parts": {p.name: p for p in built}, "plate": plate, "text": text,
            "path": parse_toolpath(text), "height": height}


def test_each_object_prints_with_its_materials_extruder(multi):
    path = multi["path"]
    assert not path.errors
    printed = {o for o in path.objects if o is not None}
    assert printed == {item.name for item in multi["items"]}
    for name in printed:
        material = "TPU" if multi["parts"][name].role == "flexure" else "ABS"
        tools = set(path.tool[path.mask(name)].tolist())
        assert tools == {MULTI_EXTRUDERS[material] - 1}, (name, tools)  # G-code tools count from 0


def test_tool_changes_are_where_the_material_changes(multi):
    """Every stretch of objects printed with one tool starts after a change to that tool, and no other."""
    path = multi["path"]
    on_objects = np.flatnonzero([o is not None for o in path.objects])
    tools = path.tool[on_objects]
    starts = np.concatenate([[0], np.flatnonzero(np.diff(tools)) + 1])
    runs = [(int(on_objects[i]), int(tools[i])) for i in starts]  # (first move, tool) of each stretch
    changes = path.tool_changes
    used = [(index, tool) for k, (_, tool, index) in enumerate(changes)  # changes followed by object moves
            if any(index <= i < (changes[k + 1][2] if k + 1 < len(changes) else len(path.e)) for i in on_objects)]
    assert [tool for _, tool in used] == [tool for _, tool in runs]
    assert all(change <= first for (change, _), (first, _) in zip(used, runs))
    flexure_layers = round(2.5 / multi["height"])
    assert len(used) >= flexure_layers  # both materials on every flexure layer: a change per layer
    print(f"\n{len(changes)} tool changes, {len(used)} before object extrusion; tools per stretch: "
          + " ".join(f"T{tool}" for _, tool in runs))


def test_every_object_prints_at_the_flexure_layer_height_and_one_bed_temperature(multi):
    path, height = multi["path"], multi["height"]
    steps = path.z[[o is not None for o in path.objects]] / height
    assert np.allclose(steps, np.round(steps))
    config = config_values(multi["text"])
    assert config["layer_height"] == config["first_layer_height"] == f"{height:g}"
    assert config["wipe_tower"] == "1"
    assert set(config["bed_temperature"].split(",")) == {str(MULTI_BED_TEMPERATURE_C)}
    assert set(config["first_layer_bed_temperature"].split(",")) == {str(MULTI_BED_TEMPERATURE_C)}


def test_flexures_keep_their_designed_infill_and_solid_tabs_on_the_multi_plate(multi):
    path = multi["path"]
    rows = []
    for item in multi["items"]:
        part = multi["parts"][item.name]
        if part.role != "flexure":
            continue
        rows.append(flexure_figures(path, item, part, PRUSA_FEATURES))
        effective = rows[-1].sparse / free_fill_filament_mm(part, 0.45)
        assert effective == pytest.approx((part.infill_pct + 2.3) / 100, rel=0.10), item.name
        assert rows[-1].solid_layers == 0
    rows.sort(key=lambda r: r.infill_pct)
    assert all(b.sparse > a.sparse for a, b in zip(rows, rows[1:]) if b.infill_pct > a.infill_pct)
    tabs = [r.tab_sparse for r in rows]
    assert max(tabs) / min(tabs) < 1.03


def test_links_carry_their_abs_settings_and_extruder(multi):
    for obj in read_3mf(multi["plate"].read_bytes()):
        settings = obj.settings["prusaslicer"]
        if obj.name.startswith("link"):
            assert (settings["extruder"], settings["perimeters"], settings["fill_density"]) == ("1", "3", "20%")
        else:
            assert settings["extruder"] == "2" and len(obj.modifiers) == 2
        assert settings["layer_height"] == f"{multi['height']:g}"


def test_layout_keeps_brims_apart_and_the_wipe_tower_strip_free(multi):
    boxes = [item.placed_bounds_mm() for item in multi["items"]]
    for i, (a_low, a_high) in enumerate(boxes):
        assert a_high[1] <= 200 - WIPE_TOWER_DEPTH_MM + 1e-9
        for b_low, b_high in boxes[i + 1:]:
            separation = np.maximum(b_low[:2] - a_high[:2], a_low[:2] - b_high[:2]).max()
            assert separation > 2 * ABS_BRIM_MM


def test_a_small_bed_splits_the_finger_over_numbered_plates_and_a_part_too_big_is_refused(multi):
    parts = [PlatePart(p.name, p.vertices_mm, p.faces, "TPU" if p.role == "flexure" else "ABS", p.infill_pct,
                       p.shape) for p in multi["parts"].values()]
    plates = multi_material_plates(parts, layer_height_mm=0.25, bed_mm=(120.0, 120.0))
    assert len(plates) > 1
    assert sorted(i.name for plate in plates for i in plate) == sorted(p.name for p in parts)
    assert plate_names("sixth-multi", len(plates))[:2] == ["sixth-multi-1", "sixth-multi-2"]
    with pytest.raises(ExportError, match="larger than the"):
        multi_material_plates(parts, layer_height_mm=0.25, bed_mm=(30.0, 80.0))

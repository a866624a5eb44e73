"""design.yaml's ``printer``: whole-layer flexures and parts that fit the bed, refused at load (issue 9)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import SIXTH
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.design import LIMITS, load_design
from fabgen.design import printer as design_printer
from fabgen.errors import DesignError, ExportError
from fabgen.export import print_plates, print_process
from fabgen.export.plate import box_mesh

runner = CliRunner()
FINGER = "fingers:\n  - name: sixth\n    modules: 7\n"


def printer(fields: str) -> dict[str, str]:
    """The template's text edit that gives it ``printer: {fields}``."""
    return {"name: soft-sixthfinger": f"name: soft-sixthfinger\nprinter: {{{fields}}}"}


def test_defaults_and_the_whole_layers_kept_on_the_finger():
    design = load_design(SIXTH)
    assert (design.printer.nozzle_mm, design.printer.layer_step_mm, design.printer.bed_mm) == (0.4, 0.05, (200, 200))
    layers = design.fingers[0].flexure_layers
    assert (layers.thickness_mm, layers.layer_height_mm, layers.layers) == (2.5, 0.25, 10)


def test_printer_fields_set_the_layer_height(design_copy):
    path = design_copy(SIXTH, printer("nozzle_mm: 0.8, layer_step_mm: 0.05, bed_mm: [250, 210]"))
    design = load_design(path)
    assert design.printer == design_printer.PrinterSpec(0.8, 0.05, (250.0, 210.0))
    layers = design.fingers[0].flexure_layers  # 0.2-0.6 mm layers: 0.5 mm is the largest that divides 2.5 mm
    assert (layers.layer_height_mm, layers.layers) == (0.5, 5)


@pytest.mark.parametrize("replace, message", [
    ({"thickness_mm: 2.5": "thickness_mm: 2.57"},
     "module.flexure.thickness_mm: 2.57 mm is not a whole number of 0.1-0.3 mm layers (0.05 mm steps, 0.4 mm "
     "nozzle); nearest that are: 2.55 mm (17 x 0.15 mm), 2.6 mm (13 x 0.2 mm)"),
    ({FINGER: FINGER + "    module: {flexure: {thickness_mm: 2.57}}\n"},
     "fingers[0].module.flexure.thickness_mm: 2.57 mm is not a whole number"),
    ({"modules: 7": "modules: [{flexure: {thickness_mm: 2.57}}, {flexure: {thickness_mm: 2.57}}, "
                    "{flexure: {thickness_mm: 2.57}}, {flexure: {thickness_mm: 2.57}}, "
                    "{flexure: {thickness_mm: 2.57}}, {flexure: {thickness_mm: 2.57}}, "
                    "{flexure: {thickness_mm: 2.57}}]"},
     "fingers[0].modules[0].flexure.thickness_mm: 2.57 mm is not a whole number"),
    (printer("nozzle_mm: 0.4, layer_step_mm: 0.35"),
     "printer.layer_step_mm: 0.35 mm has no multiple between 0.1 and 0.3 mm"),
    (printer("nozzle_mm: 0.6, layer_step_mm: 0.04"),
     "module.flexure.thickness_mm: 2.5 mm is not a whole number of 0.16-0.44 mm layers (0.04 mm steps, 0.6 mm "
     "nozzle); nearest that are: 2.4 mm (6 x 0.4 mm), 2.52 mm (7 x 0.36 mm)"),
    (printer("nozzle_mm: 7"),
     "printer.nozzle_mm: must be from 0.1 to 2 mm, got 7"),
    (printer("layer_step_mm: 0.0001"),
     "printer.layer_step_mm: must be from 0.001 to 1 mm, got 0.0001"),
    (printer("bed_mm: 200"),
     "printer.bed_mm: must be [x, y] in mm, got 200"),
    (printer("bed_mm: [200, -1]"),
     "printer.bed_mm[1]: must be from 10 to 2000 mm, got -1"),
    (printer("colour: red"),
     "printer.colour: unknown field; expected one of nozzle_mm, layer_step_mm, bed_mm"),
])
def test_a_print_the_printer_cannot_make_is_refused_naming_the_field(design_copy, replace, message):
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, replace))
    assert str(info.value).startswith(message), str(info.value)


def test_a_finger_the_printer_cannot_make_fails_in_one_line_with_exit_2(design_copy, tmp_path):
    path = design_copy(SIXTH, {"thickness_mm: 2.5": "thickness_mm: 2.57"})
    result = runner.invoke(app, ["build", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "module.flexure.thickness_mm: 2.57 mm" in lines[0] and "2.6 mm (13 x 0.2 mm)" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("replace, part", [
    ({"length_mm: 13, thickness_mm": "length_mm: 185, thickness_mm"}, "flexure-01 is 193 x 21 mm laid flat"),
    ({"height_mm: 16, width_mm: 25": "height_mm: 16, width_mm: 190"}, "link-00 (the base) is 16 x 190 mm standing"),
])
def test_a_part_larger_than_the_bed_is_refused_at_load(design_copy, replace, part):
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, replace))
    assert str(info.value).startswith(f"printer.bed_mm: fingers[0] (sixth): {part}, larger than the "), \
        str(info.value)
    assert "200 x 200 mm bed" in str(info.value)


def test_the_margins_are_the_plates_own():
    assert design_printer.TPU_GAP_MM == 5.0  # tpu_plates' default gap
    assert design_printer.ABS_GAP_MM == print_process.plate_gap_mm(print_process.ABS_BRIM_MM)
    assert design_printer.WIPE_TOWER_DEPTH_MM == print_plates.WIPE_TOWER_DEPTH_MM


def _box(size_x: float, size_y: float, kind: str):
    """A part whose print footprint is size_x x size_y (local frame per the plates' rotation)."""
    if kind == "flexure":  # flat: local x -> x, local z -> y
        low, high = np.array([0, -1.25, -size_y / 2]), np.array([size_x, 1.25, size_y / 2])
    else:  # upright: local y -> x, local z -> y
        low, high = np.array([0, -size_x / 2, -size_y / 2]), np.array([14, size_x / 2, size_y / 2])
    return box_mesh(low, high)


@pytest.mark.parametrize("kind", ["flexure", "link"])
@pytest.mark.parametrize("bed", [(60.0, 100.0), (120.0, 90.0)])
def test_the_load_check_and_the_plates_agree_on_what_fits(kind, bed):
    """At the largest footprint the load check accepts, every plate lays the part out; a little more, it refuses."""
    plates = [(p, g, kept) for p, kinds, g, kept in design_printer.PLATES if kind in kinds]
    room_x = min(bed[0] - 2 * g for _, g, _ in plates)
    room_y = min(bed[1] - kept - 2 * g for _, g, kept in plates)
    for size, fits in (((room_x, room_y), True), ((room_x + 0.01, room_y), False), ((room_x, room_y + 0.01), False)):
        vertices, faces = _box(*size, kind)
        material = "TPU" if kind == "flexure" else "ABS"
        part = print_plates.PlatePart("p", vertices, faces, material, 50.0 if kind == "flexure" else None,
                                      {"length_mm": size[0] - 8, "tab_mm": 4, "thickness_mm": 2.5,
                                       "width_mm": size[1]} if kind == "flexure" else None)
        single = print_plates.tpu_plates if kind == "flexure" else print_plates.abs_plates
        attempts = [lambda: single([part], bed_mm=bed, **({"layer_height_mm": 0.25} if kind == "flexure" else {})),
                    lambda: print_plates.multi_material_plates([part], layer_height_mm=0.25, bed_mm=bed)]
        failed = []
        for attempt in attempts:
            try:
                attempt()
            except ExportError as error:
                assert "larger than the" in str(error)
                failed.append(error)
        assert (not failed) == fits, (size, failed)


def test_the_readme_states_the_printer_fields_and_their_limits():
    from conftest import ROOT

    readme = (ROOT / "README.md").read_text()
    for field in ("printer.nozzle_mm", "printer.layer_step_mm", "printer.bed_mm"):
        assert f"`{field}`" in readme, field
    limits = readme.split("## Limits")[1].split("\n## ")[0]
    rows = dict(re.findall(r"^\| (.+?) \| (.+?) \|$", limits, re.M))
    for field in ("nozzle_mm", "layer_step_mm", "bed_mm"):
        low, high = getattr(LIMITS, field)
        assert rows[f"`printer.{field}`"].startswith(f"{low:g} to {high:g} mm"), field

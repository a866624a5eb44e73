"""One print intent, three slicers' keys (fabgen.export.print_intent)."""

from __future__ import annotations

import json
import math

import pytest
from slicers import cura_resources

from fabgen.errors import ExportError
from fabgen.export.print_intent import (
    PATTERNS,
    SLICERS,
    PrintIntent,
    cura_line_distance_mm,
    flexure_intent,
    slicer_settings,
    tab_intent,
)

STIFFNESS_KEYS = {
    "prusaslicer": {"fill_density", "perimeters", "top_solid_layers", "bottom_solid_layers", "top_solid_min_thickness",
                    "bottom_solid_min_thickness", "solid_infill_below_area", "fill_pattern", "fill_angle",
                    "infill_every_layers", "layer_height", "infill_anchor", "perimeter_extrusion_width"},
    "orcaslicer": {"sparse_infill_density", "wall_loops", "top_shell_layers", "bottom_shell_layers",
                   "top_shell_thickness", "bottom_shell_thickness", "minimum_sparse_infill_area",
                   "sparse_infill_pattern", "infill_direction", "infill_combination", "layer_height", "infill_anchor"},
    "cura": {"infill_sparse_density", "infill_line_distance", "wall_line_count", "top_layers", "bottom_layers",
             "initial_bottom_layers", "top_thickness", "bottom_thickness", "min_infill_area", "infill_pattern",
             "infill_angles", "infill_sparse_thickness", "zig_zaggify_infill"},
}
"""What the issue (and the measurements) say must travel per object, in each slicer's keys."""


def test_every_stiffness_setting_travels_per_object_for_every_slicer():
    intent = flexure_intent(35.0, 0.25)
    for slicer, keys in STIFFNESS_KEYS.items():
        settings = slicer_settings(intent, slicer, "object")
        assert keys <= set(settings), (slicer, sorted(keys - set(settings)))
        assert all(isinstance(v, str) and v for v in settings.values())


def test_values_are_in_each_slicers_own_form():
    intent = flexure_intent(33.6, 0.25, extruder=2)
    prusa, orca, cura = (slicer_settings(intent, s) for s in SLICERS)
    assert prusa["fill_density"] == "33.6%" and orca["sparse_infill_density"] == "33.6%"
    assert cura["infill_sparse_density"] == "33.6"  # Cura: a number, no sign
    assert (prusa["extruder"], orca["extruder"], cura["extruder_nr"]) == ("2", "2", "1")  # Cura counts from 0
    assert (prusa["fill_pattern"], orca["sparse_infill_pattern"], cura["infill_pattern"]) == ("rectilinear", "zig-zag",
                                                                                            "lines")
    assert cura["infill_angles"] == "[45,135]"  # rectilinear turns 90 degrees every layer, as PrusaSlicer's does
    assert (prusa["layer_height"], orca["layer_height"]) == ("0.25", "0.25") and "layer_height" not in cura


def test_scopes_keep_print_wide_settings_print_wide():
    intent = flexure_intent(50.0, 0.2)
    for slicer in SLICERS:
        volume, obj, plate = (slicer_settings(intent, slicer, scope) for scope in ("volume", "object", "global"))
        assert "layer_height" not in volume
        assert set(volume) <= set(obj) <= set(plate)
    assert "first_layer_height" not in slicer_settings(intent, "prusaslicer")  # global in PrusaSlicer 2.5
    assert slicer_settings(intent, "prusaslicer", "global")["first_layer_height"] == "0.2"
    assert slicer_settings(intent, "orcaslicer", "global")["initial_layer_print_height"] == "0.2"
    assert slicer_settings(intent, "cura", "global")["layer_height_0"] == "0.2"


def test_cura_gets_what_its_front_end_would_derive():
    settings = slicer_settings(flexure_intent(40.0, 0.25), "cura")
    assert float(settings["infill_line_distance"]) == pytest.approx(0.45 * 100 / 40)
    assert settings["initial_bottom_layers"] == settings["bottom_layers"] == "0"
    assert float(settings["wall_thickness"]) == pytest.approx(0.45)
    assert float(settings["infill_sparse_thickness"]) == pytest.approx(0.25)
    assert slicer_settings(PrintIntent(infill_pct=0.0, line_width_mm=0.4), "cura")["infill_line_distance"] == "0"


@pytest.mark.parametrize("pattern", ["lines", "grid", "gyroid"])
@pytest.mark.parametrize("density", [5.0, 35.0, 64.0, 100.0])
def test_cura_line_distance_is_fdmprinters_own_formula(pattern, density):
    """An independent fact: the ``value`` expression of Cura's definition, evaluated."""
    definitions = json.loads((cura_resources() / "definitions" / "fdmprinter.def.json").read_text())

    def find(tree):
        for key, value in tree.items():
            if key == "infill_line_distance":
                return value
            found = find(value.get("children", {})) if isinstance(value, dict) else None
            if found:
                return found

    formula = find(definitions["settings"])["value"]
    expected = eval(formula, {"math": math}, {"infill_sparse_density": density, "infill_line_width": 0.45,  # noqa: S307
                                              "infill_pattern": pattern})
    assert cura_line_distance_mm(density, 0.45, pattern) == pytest.approx(expected)


def test_tab_intent_changes_only_the_density_in_prusaslicer_and_orca():
    prusa = slicer_settings(tab_intent(), "prusaslicer", "volume")
    assert prusa["fill_density"] == "100%" and "perimeters" not in prusa  # the tab keeps the object's one wall
    cura = slicer_settings(tab_intent(), "cura", "volume")
    assert (cura["infill_mesh"], cura["infill_sparse_density"], cura["wall_line_count"]) == ("True", "100", "0")
    assert float(cura["infill_line_distance"]) == pytest.approx(0.45)


def test_patterns_exist_in_every_slicer():
    assert set(PATTERNS) == {"rectilinear", "grid", "gyroid"}
    for pattern in PATTERNS:
        intent = PrintIntent(pattern=pattern)
        assert all(slicer_settings(intent, s) for s in SLICERS)


@pytest.mark.parametrize("bad", [dict(infill_pct=101), dict(walls=-1), dict(walls=1.5), dict(extruder=0),
                                 dict(pattern="honeycomb"), dict(layer_height_mm=0), dict(infill_every_layers=0),
                                 dict(solid_infill_below_area_mm2=-1)])
def test_bad_intent_is_refused(bad):
    with pytest.raises(ExportError, match="print intent"):
        PrintIntent(**bad)
    with pytest.raises(ExportError, match="unknown slicer"):
        slicer_settings(PrintIntent(), "simplify3d")
    with pytest.raises(ExportError, match="unknown settings scope"):
        slicer_settings(PrintIntent(), "cura", "plate")

"""Tests for fabgen.export.slicer_profile: print settings and profiles filled from templates."""

from __future__ import annotations

import json
import re

import pytest
from conftest import TEMPLATES

from fabgen.errors import ExportError
from fabgen.export.print_process import table_provenance
from fabgen.export.slicer_profile import (
    FLEXURE_PRINT_SETTINGS,
    PROFILE_TEMPLATES,
    export_cura_definition,
    export_orca_json,
    export_prusa_ini,
    flexure_layer_height_mm,
    flexure_print_settings,
    format_infill,
    plate_print_config,
    profile_template,
    profile_values,
    profiles_dir,
)

THIN_FLEXURE_PRUSA = {"perimeters": "1", "top_solid_layers": "0", "bottom_solid_layers": "0",
                      "solid_infill_below_area": "0", "fill_pattern": "rectilinear"}


def _ini(data: bytes) -> dict[str, str]:
    settings = {}
    for line in data.decode().splitlines():
        if line.strip() and not line.startswith(("#", ";")):
            key, value = (part.strip() for part in line.split("=", 1))
            settings[key] = value
    return settings


def _tpu_ini(infill_pct: float, name: str = "flexure-03") -> bytes:
    return export_prusa_ini(profile_template("prusaslicer", "tpu"),
                            profile_values("prusaslicer", "tpu", infill_pct, name))


def test_templates_are_found_in_the_repository():
    assert profiles_dir() == TEMPLATES / "profiles"
    for name in PROFILE_TEMPLATES.values():
        assert (profiles_dir() / name).is_file(), name


def test_filled_tpu_ini_has_percent_infill_and_thin_flexure_keys():
    data = _tpu_ini(33.6)
    settings = _ini(data)
    assert settings["fill_density"] == "33.6%"
    assert THIN_FLEXURE_PRUSA.items() <= settings.items()
    assert flexure_print_settings().items() <= settings.items()
    assert "@" not in data.decode()
    assert b"flexure-03" in data
    assert data.endswith(b"\n") and b"\r" not in data


def test_infill_always_carries_percent_for_prusa_and_orca():
    assert _ini(_tpu_ini(40))["fill_density"] == "40%"  # "40" would be read as 4000 %
    assert format_infill(40, "prusaslicer") == "40%"
    assert format_infill(33.6, "orcaslicer") == "33.6%"
    assert format_infill(33.6, "cura") == "33.6"
    for bad in (-1, 100.5, float("nan")):
        with pytest.raises(ExportError, match="0-100"):
            format_infill(bad, "prusaslicer")


def test_profiles_are_deterministic():
    assert _tpu_ini(35.0) == _tpu_ini(35.0)
    orca = profile_template("orcaslicer", "tpu")
    assert export_orca_json(orca, profile_values("orcaslicer", "tpu", 35.0)) == \
        export_orca_json(orca, profile_values("orcaslicer", "tpu", 35.0))


def test_abs_ini_has_ordinary_abs_settings():
    settings = _ini(export_prusa_ini(profile_template("prusaslicer", "abs"),
                                     profile_values("prusaslicer", "abs")))
    assert settings["perimeters"] == "3" and settings["fill_density"] == "20%"
    assert settings["filament_type"] == "ABS" and int(settings["temperature"]) >= 230


def test_orca_process_profiles():
    tpu = json.loads(export_orca_json(profile_template("orcaslicer", "tpu"),
                                      profile_values("orcaslicer", "tpu", 33.6, "flexure-03")))
    assert tpu["type"] == "process" and tpu["name"] == "flexure-03"
    assert tpu["sparse_infill_density"] == "33.6%"
    assert FLEXURE_PRINT_SETTINGS["orcaslicer"].items() <= tpu.items()
    assert all(isinstance(v, str) for v in tpu.values())
    abs_ = json.loads(export_orca_json(profile_template("orcaslicer", "abs"), profile_values("orcaslicer", "abs")))
    assert abs_["wall_loops"] == "3" and abs_["sparse_infill_density"] == "20%"


def test_placeholders_and_values_must_match():
    with pytest.raises(ExportError, match="no value for placeholder.*@fill_density@"):
        export_prusa_ini("fill_density = @fill_density@\n", {})
    with pytest.raises(ExportError, match="no placeholder for perimeters"):
        export_prusa_ini("fill_density = @fill_density@\n", {"fill_density": "20%", "perimeters": "1"})
    with pytest.raises(ExportError, match="single line"):
        export_prusa_ini("a_key = @v@\n", {"v": "1\n2"})
    with pytest.raises(ExportError, match="set twice"):
        export_prusa_ini("perimeters = 2\nperimeters = @v@\n", {"v": "1"})


def test_every_template_placeholder_is_a_defined_setting():
    for (slicer, material), name in PROFILE_TEMPLATES.items():
        text = profile_template(slicer, material)
        placeholders = set(re.findall(r"@([a-z][a-z0-9_]*)@", text))
        assert placeholders == set(profile_values(slicer, material, 50.0)), name


def test_flexure_print_settings_per_slicer():
    assert THIN_FLEXURE_PRUSA.items() <= flexure_print_settings("prusaslicer").items()
    assert {"wall_loops": "1", "top_shell_layers": "0", "bottom_shell_layers": "0",
            "minimum_sparse_infill_area": "0", "sparse_infill_pattern": "zig-zag"}.items() \
        <= flexure_print_settings("orcaslicer").items()
    assert {"wall_line_count": "1", "top_layers": "0", "bottom_layers": "0",
            "infill_pattern": "lines"}.items() <= flexure_print_settings("cura").items()
    settings = flexure_print_settings()
    settings["perimeters"] = "5"  # a copy: the constants stay as they are
    assert flexure_print_settings()["perimeters"] == "1"
    with pytest.raises(TypeError):
        FLEXURE_PRINT_SETTINGS["prusaslicer"]["perimeters"] = "5"  # type: ignore[index]
    tpu = plate_print_config("tpu")
    assert set(tpu) == {"prusaslicer", "orcaslicer", "cura"}
    assert flexure_print_settings().items() <= tpu["prusaslicer"].items()
    with pytest.raises(ExportError, match="unknown slicer"):
        flexure_print_settings("simplify3d")
    with pytest.raises(ExportError, match="unknown material"):
        plate_print_config("pla")


def test_layer_height_splits_the_flexure_into_whole_layers():
    # issue 9: the largest of the printer's heights (0.05 mm steps, 25-75 % of a 0.4 mm nozzle)
    # that divides the thickness; 2.4 and 1.5 mm were 0.2 / 0.15 under the former "nearest to 0.2" rule
    assert flexure_layer_height_mm(2.5) == 0.25  # not 0.2: 12.5 layers would print 2.4 or 2.6 mm
    assert flexure_layer_height_mm(2.4) == 0.3
    assert flexure_layer_height_mm(1.5) == 0.3
    for thickness in (2.5, 2.4, 1.5, 1.3, 3.1):
        height = flexure_layer_height_mm(thickness)
        assert 0.1 <= height <= 0.3
        assert thickness / height == pytest.approx(round(thickness / height), abs=1e-6)
    assert flexure_layer_height_mm(2.4, nozzle_mm=0.6, layer_step_mm=0.04) == pytest.approx(0.4)
    assert flexure_print_settings("prusaslicer", thickness_mm=2.4)["first_layer_height"] == "0.3"
    assert flexure_print_settings("orcaslicer", thickness_mm=2.4)["initial_layer_print_height"] == "0.3"
    assert flexure_print_settings()["layer_height"] == "0.25"
    assert flexure_print_settings(layer_height_mm=0.2)["first_layer_height"] == "0.2"
    assert plate_print_config("tpu", thickness_mm=2.4)["prusaslicer"]["layer_height"] == "0.3"
    with pytest.raises(ExportError, match="positive"):
        flexure_layer_height_mm(0)
    with pytest.raises(ExportError, match=r"2.57 mm is not a whole number.*2.55 mm \(17 x 0.15 mm\)"):
        flexure_print_settings(thickness_mm=2.57)


def test_profiles_state_the_tpu_process_and_make_no_claim_about_table_i():
    tpu = _tpu_ini(35.0).decode()
    settings = _ini(tpu.encode())
    assert float(settings["filament_retract_length"]) <= 1.0 and settings["filament_retract_lift"] == "0"
    assert float(settings["perimeter_speed"]) <= 30 and float(settings["default_acceleration"]) <= 1000
    assert float(settings["filament_max_volumetric_speed"]) <= 3
    for words in ("direct-drive", "dry it", "not measured with this profile", "first-layer height"):
        assert words in tpu, words
    abs_ = export_prusa_ini(profile_template("prusaslicer", "abs"), profile_values("prusaslicer", "abs")).decode()
    assert "enclosure" in abs_ and _ini(abs_.encode())["brim_width"] == "3"
    multi = export_prusa_ini(profile_template("prusaslicer", "multi"), profile_values("prusaslicer", "multi")).decode()
    beds = {_ini(multi.encode())[k] for k in ("bed_temperature", "first_layer_bed_temperature")}
    assert beds == {"90,90"} and "not measured with these settings" in multi
    cura = json.loads(export_cura_definition(profile_template("cura", "tpu"), profile_values("cura", "tpu")))
    assert "not measured with these settings" in cura["metadata"]["note"]
    assert cura["overrides"]["layer_height"]["default_value"] == cura["overrides"]["layer_height_0"]["default_value"]
    for text in (tpu, abs_, multi, json.dumps(cura)):
        assert "assumes" not in text  # no profile says the table was made with it


def test_table_provenance_is_unknown_for_table_i():
    record = table_provenance("tpu-table1", "not stated in the paper (FDM, NinjaFlex TPU)")
    assert record["measured_with_print_settings"] == "unknown" and "calibrat" in record["note"].lower()
    assert record["calibration"]
    own = table_provenance("my-printer", "PrusaSlicer 2.5, 0.25 mm layers, 1 perimeter")
    assert own["measured_with_print_settings"] == "PrusaSlicer 2.5, 0.25 mm layers, 1 perimeter"

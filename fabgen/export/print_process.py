"""How the TPU flexures and the ABS links are printed: filament, speed and plate settings per slicer.

None of this sets the bending stiffness the way
:func:`~fabgen.export.print_intent.flexure_intent` does; it makes TPU print
at all, and ABS print without warping:

- **TPU** is soft, so it buckles in the extruder when pushed fast or pulled
  back far: slow speeds (20-25 mm/s), low acceleration (500 mm/s²), a low
  volumetric limit (2 mm³/s), short slow retraction (0.4 mm at 20 mm/s, no
  z hop, no wipe) and the fan on. A direct-drive extruder is strongly
  advised; with a Bowden tube print slower still (1 mm³/s) and without
  retraction. TPU takes up water from the air, and wet TPU strings and
  bubbles: dry it (50-55 °C, 4-8 h) and print it from a dry box.
- **ABS** shrinks as it cools and warps or cracks in a draft: print it in an
  enclosure, with a brim (3 mm) and the bed at 100 °C, cooling off.
- **On one plate** (the multi-material plate) the bed has one temperature:
  90 °C, low for ABS (keep the enclosure closed and the brim) and high for
  TPU, which bonds very hard to hot PEI: print on a textured sheet or use glue
  stick as a release layer. Every object prints at the flexures' layer
  height, because a wipe tower needs one layer height for all objects
  (PrusaSlicer #2835).

Table I provenance: the paper gives the k(infill) table without the print
settings it was measured with, so fabgen cannot say the profiles reproduce
it; :data:`TABLE_PROVENANCE` is what the manifest records.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType


def _frozen(settings: dict[str, dict[str, str]]) -> Mapping[str, Mapping[str, str]]:
    return MappingProxyType({slicer: MappingProxyType(dict(keys)) for slicer, keys in settings.items()})


TPU_FILAMENT_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "filament_type": "FLEX",
        "temperature": "230",
        "first_layer_temperature": "230",
        "bed_temperature": "50",
        "first_layer_bed_temperature": "50",
        "filament_max_volumetric_speed": "2",
        "filament_retract_length": "0.4",
        "filament_retract_speed": "20",
        "filament_deretract_speed": "20",
        "filament_retract_lift": "0",
        "filament_wipe": "0",
        "cooling": "1",
        "fan_always_on": "1",
        "min_fan_speed": "50",
        "max_fan_speed": "100",
    },
    "orcaslicer": {
        "filament_type": "TPU",
        "nozzle_temperature": "230",
        "nozzle_temperature_initial_layer": "230",
        "hot_plate_temp": "50",
        "hot_plate_temp_initial_layer": "50",
        "textured_plate_temp": "50",
        "textured_plate_temp_initial_layer": "50",
        "filament_max_volumetric_speed": "2",
        "filament_retraction_length": "0.4",
        "filament_retraction_speed": "20",
        "filament_deretraction_speed": "20",
        "filament_z_hop": "0",
        "filament_wipe": "0",
    },
    "cura": {
        "material_print_temperature": "230",
        "material_print_temperature_layer_0": "230",
        "material_initial_print_temperature": "230",
        "material_final_print_temperature": "230",
        "material_bed_temperature": "50",
        "material_bed_temperature_layer_0": "50",
        "retraction_enable": "True",
        "retraction_amount": "0.4",
        "retraction_speed": "20",
        "retraction_hop_enabled": "False",
        "cool_fan_enabled": "True",
        "cool_fan_speed": "100",
    },
})
"""TPU filament: temperatures, a low volumetric limit, short slow retraction, fan on."""

TPU_PROCESS_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "perimeter_speed": "20",
        "external_perimeter_speed": "20",
        "small_perimeter_speed": "15",
        "infill_speed": "25",
        "solid_infill_speed": "20",
        "top_solid_infill_speed": "20",
        "gap_fill_speed": "15",
        "bridge_speed": "15",
        "first_layer_speed": "15",
        "travel_speed": "120",
        "default_acceleration": "500",
        "perimeter_acceleration": "500",
        "infill_acceleration": "500",
        "bridge_acceleration": "300",
        "first_layer_acceleration": "300",
        "skirts": "1",
        "brim_width": "0",
        "support_material": "0",
        "gcode_label_objects": "1",
    },
    "orcaslicer": {
        "outer_wall_speed": "20",
        "inner_wall_speed": "20",
        "sparse_infill_speed": "25",
        "internal_solid_infill_speed": "20",
        "top_surface_speed": "20",
        "gap_infill_speed": "15",
        "bridge_speed": "15",
        "initial_layer_speed": "15",
        "travel_speed": "120",
        "default_acceleration": "500",
        "outer_wall_acceleration": "500",
        "inner_wall_acceleration": "500",
        "sparse_infill_acceleration": "500",
        "top_surface_acceleration": "500",
        "initial_layer_acceleration": "300",
        "travel_acceleration": "1000",
        "enable_support": "0",
        "skirt_loops": "1",
        "brim_type": "no_brim",
    },
    "cura": {
        "speed_print": "20",
        "speed_wall": "20",
        "speed_wall_0": "20",
        "speed_wall_x": "20",
        "speed_infill": "25",
        "speed_topbottom": "20",
        "speed_layer_0": "15",
        "speed_print_layer_0": "15",
        "speed_travel": "120",
        "acceleration_enabled": "True",
        "acceleration_print": "500",
        "acceleration_wall": "500",
        "acceleration_infill": "500",
        "acceleration_travel": "1000",
        "acceleration_layer_0": "300",
        "support_enable": "False",
        "adhesion_type": "skirt",
    },
})
"""Slow speeds and low acceleration for the flexures (process settings)."""

ABS_BRIM_MM = 3.0
"""Brim of the ABS links; plates keep parts more than twice this apart so brims do not merge."""

ABS_PRINT_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "layer_height": "0.2",
        "first_layer_height": "0.2",
        "perimeters": "3",
        "top_solid_layers": "5",
        "bottom_solid_layers": "4",
        "fill_density": "20%",
        "fill_pattern": "grid",
        "support_material": "0",
        "brim_type": "outer_only",
        "brim_width": f"{ABS_BRIM_MM:g}",
    },
    "orcaslicer": {
        "layer_height": "0.2",
        "initial_layer_print_height": "0.2",
        "wall_loops": "3",
        "top_shell_layers": "5",
        "bottom_shell_layers": "4",
        "sparse_infill_density": "20%",
        "sparse_infill_pattern": "grid",
        "enable_support": "0",
        "brim_type": "outer_only",
        "brim_width": f"{ABS_BRIM_MM:g}",
    },
    "cura": {
        "wall_line_count": "3",
        "top_layers": "5",
        "bottom_layers": "4",
        "infill_sparse_density": "20",
        "infill_pattern": "grid",
    },
})
"""Ordinary print (process) settings of the ABS link plate, per slicer (read-only)."""

ABS_FILAMENT_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "filament_type": "ABS",
        "temperature": "245",
        "first_layer_temperature": "250",
        "bed_temperature": "100",
        "first_layer_bed_temperature": "100",
        "cooling": "0",
    },
    "orcaslicer": {
        "filament_type": "ABS",
        "nozzle_temperature": "245",
        "nozzle_temperature_initial_layer": "250",
        "hot_plate_temp": "100",
        "hot_plate_temp_initial_layer": "100",
        "textured_plate_temp": "100",
        "textured_plate_temp_initial_layer": "100",
    },
    "cura": {},
})
"""Filament settings of the ABS plate, per slicer (read-only)."""

MULTI_BED_TEMPERATURE_C = 90
"""The one bed temperature of the multi-material plate: the lowest ABS holds on (enclosed, with a brim),
and one TPU prints on (with a release layer on PEI)."""
MULTI_EXTRUDERS = {"ABS": 1, "TPU": 2}
"""Extruder (tool) of each material on the multi-material plate, 1-based."""

MULTI_PLATE_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "filament_type": "ABS;FLEX",
        "temperature": "245,230",
        "first_layer_temperature": "250,230",
        "bed_temperature": f"{MULTI_BED_TEMPERATURE_C},{MULTI_BED_TEMPERATURE_C}",
        "first_layer_bed_temperature": f"{MULTI_BED_TEMPERATURE_C},{MULTI_BED_TEMPERATURE_C}",
        "filament_max_volumetric_speed": "0,2",
        "wipe_tower": "1",
        "use_relative_e_distances": "1",
        "layer_gcode": "G92 E0",
        "brim_type": "outer_only",
        "brim_width": f"{ABS_BRIM_MM:g}",
        "gcode_label_objects": "1",
    },
    "orcaslicer": {
        "filament_type": "ABS;TPU",
        "nozzle_temperature": "245,230",
        "hot_plate_temp": f"{MULTI_BED_TEMPERATURE_C},{MULTI_BED_TEMPERATURE_C}",
        "textured_plate_temp": f"{MULTI_BED_TEMPERATURE_C},{MULTI_BED_TEMPERATURE_C}",
        "enable_prime_tower": "1",
        "brim_type": "outer_only",
        "brim_width": f"{ABS_BRIM_MM:g}",
    },
    "cura": {},
})
"""Print-wide settings of the multi-material plate (lists: extruder 1 = ABS, extruder 2 = TPU)."""

PROVENANCE_NOTE = ("fabgen's profiles and per-object settings are how the flexures are printed, not how the "
                   "table was measured; where the table's print settings are unknown, the printed stiffness "
                   "can differ from the table's. Calibrate on your own printer for a table of your own.")
CALIBRATION = ("fabgen calibrate coupons, then fabgen calibrate fit: a k(infill) table measured on coupons printed "
               "with your printer and fabgen's settings (README: Calibrate your printer)")

TABLE_PROVENANCE: Mapping[str, str] = MappingProxyType({
    "table": "tpu-table1",
    "source": "Table I of the paper (Salvietti et al.): TPU flexure stiffness against infill",
    "measured_with_print_settings": "unknown",
    "printed_with": "joints[].print_settings",
    "note": "The paper does not state the print settings, slicer or printer Table I was measured with. "
            + PROVENANCE_NOTE,
    "calibration": CALIBRATION,
})
"""What the manifest says about Table I's print settings (the profiles make no claim)."""


def table_provenance(table: str, stated_print_settings: str | None = None) -> dict[str, str]:
    """The manifest's record of the print settings a k(infill) table was measured with.

    ``stated_print_settings`` is the table's own ``# print_settings:`` line
    (:class:`fabgen.materials.table.MaterialTable`); anything that says it is
    not stated (Table I: ``not stated in the paper ...``) is ``"unknown"``.
    """
    text = (stated_print_settings or "").strip()
    unknown = not text or text.lower().startswith(("not stated", "unknown"))
    record = dict(TABLE_PROVENANCE) if table == TABLE_PROVENANCE["table"] else {
        "table": table, "source": "the design's material table", "printed_with": "joints[].print_settings",
        "note": PROVENANCE_NOTE, "calibration": CALIBRATION}
    record["measured_with_print_settings"] = "unknown" if unknown else text
    return record


def plate_gap_mm(brim_mm: float) -> float:
    """Clearance between parts on a plate so their brims do not merge: twice the brim plus 2 mm."""
    return 2.0 * float(brim_mm) + 2.0

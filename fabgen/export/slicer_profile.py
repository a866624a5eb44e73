"""Slicer print settings for the TPU flexures and ABS links, and profiles filled from templates.

Why the flexure settings are what they are (measured with PrusaSlicer 2.5 on
a flat 13 × 21 × 2.5 mm flexure, see the project's slicer notes): with a
default profile (2 perimeters, 4 top + 4 bottom solid layers) the solid layers
dominate a 2.5 mm plate, and the filament used changes by only 6 % from 14 %
to 33.6 % infill, so infill would hardly set the bending stiffness. With one
perimeter and no solid top or bottom layers, the sparse infill tracks the
requested density (effective 17 / 36 / 51 / 96 % for 14 / 33.6 / 50 / 100 %).
``solid_infill_below_area`` 0 keeps small regions sparse too. The layer
height divides the thickness into whole layers (0.25 mm for 2.5 mm, see
:func:`flexure_layer_height_mm`), so the printed plate is as thick as designed.
The k(infill) table holds only under these settings, which is why the
manifest records them (:func:`flexure_print_settings`).

Not verified by slicing: the Orca/Bambu and Cura keys (read from their
sources), and whether Orca imports the process presets as they are.

Each slicer gets the same intent in its own keys:

- PrusaSlicer: ``perimeters``, ``top_solid_layers``, ``bottom_solid_layers``,
  ``solid_infill_below_area``, ``fill_pattern`` (and ``fill_density`` per part).
- OrcaSlicer / Bambu Studio: ``wall_loops``, ``top_shell_layers``,
  ``bottom_shell_layers``, ``minimum_sparse_infill_area``,
  ``sparse_infill_pattern`` (``zig-zag`` is Orca's name for rectilinear) and
  ``sparse_infill_density``.
- Cura: ``wall_line_count``, ``top_layers``, ``bottom_layers``,
  ``min_infill_area``, ``infill_pattern`` (``lines``) and
  ``infill_sparse_density`` (a number, no ``%``); per object only, because a
  plain 3MF carries no Cura global settings.

Profiles: the base profiles live in ``templates/profiles/`` with ``@key@``
placeholders; :func:`profile_values` gives the values for one of them and
:func:`export_prusa_ini` / :func:`export_orca_json` fill it in. Every
placeholder must get a value and every value a placeholder, so a template
cannot drift from the settings defined here.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from fabgen.errors import ExportError

SLICERS = ("prusaslicer", "orcaslicer", "cura")
MATERIALS = ("tpu", "abs")


def _frozen(settings: dict[str, dict[str, str]]) -> Mapping[str, Mapping[str, str]]:
    return MappingProxyType({slicer: MappingProxyType(dict(keys)) for slicer, keys in settings.items()})


FLEXURE_PRINT_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "layer_height": "0.25",
        "first_layer_height": "0.25",
        "perimeters": "1",
        "top_solid_layers": "0",
        "bottom_solid_layers": "0",
        "top_solid_min_thickness": "0",
        "bottom_solid_min_thickness": "0",
        "solid_infill_below_area": "0",
        "fill_pattern": "rectilinear",
        "fill_angle": "45",
        "infill_every_layers": "1",
    },
    "orcaslicer": {
        "layer_height": "0.25",
        "initial_layer_print_height": "0.25",
        "wall_loops": "1",
        "top_shell_layers": "0",
        "bottom_shell_layers": "0",
        "top_shell_thickness": "0",
        "bottom_shell_thickness": "0",
        "minimum_sparse_infill_area": "0",
        "sparse_infill_pattern": "zig-zag",
        "infill_direction": "45",
    },
    "cura": {
        "wall_line_count": "1",
        "top_layers": "0",
        "bottom_layers": "0",
        "min_infill_area": "0",
        "infill_pattern": "lines",
    },
})
"""The thin-flexure print settings the k(infill) table assumes, per slicer (read-only).

Layer heights are for a 2.5 mm flexure (Table I); :func:`flexure_print_settings`
adapts them to another thickness. Cura sets the layer height only globally,
so its per-object settings leave it out.
"""

TABLE_THICKNESS_MM = 2.5
"""Flexure thickness the layer heights in :data:`FLEXURE_PRINT_SETTINGS` are chosen for."""

COMMON_LAYER_HEIGHTS_MM = (0.1, 0.15, 0.2, 0.25, 0.3)
NOMINAL_LAYER_HEIGHT_MM = 0.2

LAYER_HEIGHT_KEYS = {"prusaslicer": ("layer_height", "first_layer_height"),
                     "orcaslicer": ("layer_height", "initial_layer_print_height"), "cura": ()}
"""Each slicer's keys for the layer height and the first layer's height."""

TPU_FILAMENT_SETTINGS: Mapping[str, Mapping[str, str]] = _frozen({
    "prusaslicer": {
        "filament_type": "FLEX",
        "temperature": "230",
        "first_layer_temperature": "230",
        "bed_temperature": "50",
        "first_layer_bed_temperature": "50",
        "filament_max_volumetric_speed": "2",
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
    },
    "cura": {},
})
"""Filament settings of the TPU plate (not part of what the table assumes; Cura: none per object)."""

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

PRINT_SETTINGS = {"tpu": FLEXURE_PRINT_SETTINGS, "abs": ABS_PRINT_SETTINGS}
FILAMENT_SETTINGS = {"tpu": TPU_FILAMENT_SETTINGS, "abs": ABS_FILAMENT_SETTINGS}

PLATE_DEFAULT_INFILL_PCT = 20.0
"""``fill_density`` of the TPU plate profile; each flexure in the 3MF overrides it with its own."""

INFILL_KEY = {"prusaslicer": "fill_density", "orcaslicer": "sparse_infill_density",
              "cura": "infill_sparse_density"}
"""Each slicer's key for the sparse-infill density."""

PROFILE_TEMPLATES = {
    ("prusaslicer", "tpu"): "prusaslicer-tpu-flexure.ini",
    ("prusaslicer", "abs"): "prusaslicer-abs-link.ini",
    ("orcaslicer", "tpu"): "orcaslicer-tpu-flexure.json",
    ("orcaslicer", "abs"): "orcaslicer-abs-link.json",
}
"""Template file in :func:`profiles_dir` of each (slicer, material)."""

_PLACEHOLDER = re.compile(r"@([a-z][a-z0-9_]*)@")


def _check(slicer: str, material: str | None = None) -> None:
    if slicer not in SLICERS:
        raise ExportError(f"unknown slicer {slicer!r}, expected one of {', '.join(SLICERS)}")
    if material is not None and material not in MATERIALS:
        raise ExportError(f"unknown material {material!r}, expected one of {', '.join(MATERIALS)}")


def format_infill(infill_pct: float, slicer: str) -> str:
    """A density in a slicer's own form: ``"33.6%"`` for PrusaSlicer and Orca, ``"33.6"`` for Cura.

    PrusaSlicer reads a ``fill_density`` without ``%`` as a legacy fraction
    (``"40"`` would become 4000 %), so the sign is never left out there.
    """
    _check(slicer)
    value = float(infill_pct)
    if not (math.isfinite(value) and 0.0 <= value <= 100.0):
        raise ExportError(f"infill {infill_pct!r} % is outside 0-100 %")
    text = f"{value:.6g}"
    return text if slicer == "cura" else text + "%"


def flexure_layer_height_mm(thickness_mm: float) -> float:
    """A layer height that splits a flat flexure's thickness into whole layers.

    A slicer cuts each layer at its mid-height; when the thickness is not a
    whole number of layers the top face falls on (or near) a cut, and the
    part gets one layer more or less depending on rounding: measured with
    PrusaSlicer 2.5, a 2.5 mm flexure at 0.2 mm printed 12 layers from the
    3MF and 13 from the float32 STL (8 % more infill), i.e. 2.4 or 2.6 mm,
    which is -11 % / +12 % bending stiffness (t³).

    Returns the common height (0.1-0.3 mm in 0.05 mm steps) nearest to
    0.2 mm that divides the thickness exactly (the thinner one on a tie);
    failing that, ``thickness / round(thickness / 0.2)``.
    """
    thickness = float(thickness_mm)
    if not (math.isfinite(thickness) and thickness > 0):
        raise ExportError(f"flexure thickness {thickness_mm!r} mm must be positive")
    dividing = [h for h in COMMON_LAYER_HEIGHTS_MM
                if abs(thickness / h - round(thickness / h)) < 1e-6 and round(thickness / h) >= 1]
    if dividing:
        return min(dividing, key=lambda h: (round(abs(h - NOMINAL_LAYER_HEIGHT_MM), 9), h))
    return thickness / max(1, round(thickness / NOMINAL_LAYER_HEIGHT_MM))


def _with_layer_height(settings: dict[str, str], slicer: str, thickness_mm: float | None) -> dict[str, str]:
    if thickness_mm is not None:
        height = f"{flexure_layer_height_mm(thickness_mm):.6g}"
        settings.update({key: height for key in LAYER_HEIGHT_KEYS[slicer]})
    return settings


def flexure_print_settings(slicer: str = "prusaslicer", thickness_mm: float | None = None) -> dict[str, str]:
    """The thin-flexure print settings the k(infill) table assumes, in ``slicer``'s keys (a new dict).

    Args:
        slicer: ``"prusaslicer"``, ``"orcaslicer"`` or ``"cura"``.
        thickness_mm: Flexure thickness; sets the layer height with
            :func:`flexure_layer_height_mm` (default: the values for 2.5 mm).
    """
    _check(slicer)
    return _with_layer_height(dict(FLEXURE_PRINT_SETTINGS[slicer]), slicer, thickness_mm)


def plate_print_config(material: str, thickness_mm: float | None = None) -> dict[str, dict[str, str]]:
    """The print configuration of a plate per slicer, as :func:`~fabgen.export.threemf.export_3mf` takes it.

    ``"tpu"``: the thin-flexure settings (layer height for ``thickness_mm``,
    see :func:`flexure_print_settings`) plus TPU temperatures; each flexure
    carries its own infill as object metadata. ``"abs"``: ordinary ABS
    settings (``thickness_mm`` is ignored).
    """
    _check("prusaslicer", material)
    config = {slicer: {**PRINT_SETTINGS[material][slicer], **FILAMENT_SETTINGS[material][slicer]}
              for slicer in SLICERS}
    if material == "tpu":
        for slicer, settings in config.items():
            _with_layer_height(settings, slicer, thickness_mm)
    return config


def profile_values(slicer: str, material: str, infill_pct: float | None = None,
                   name: str | None = None, thickness_mm: float | None = None) -> dict[str, str]:
    """Placeholder values of the ``(slicer, material)`` profile template.

    A PrusaSlicer ``.ini`` holds print and filament settings; an OrcaSlicer
    profile is a process preset (``"type": "process"``), so it holds only the
    print settings, and the filament is chosen in Orca.

    Args:
        slicer: ``"prusaslicer"`` or ``"orcaslicer"`` (Cura has no plain profile file).
        material: ``"tpu"`` or ``"abs"``.
        infill_pct: Sparse-infill density of this profile: a flexure's own
            infill for a per-flexure TPU profile. None for a plate profile
            (ABS: its 20 %; TPU: :data:`PLATE_DEFAULT_INFILL_PCT`, which the
            per-object infill in the 3MF overrides).
        name: Profile name written into the file (default: the template's stem).
        thickness_mm: TPU only: flexure thickness, for the layer height.
    """
    _check(slicer, material)
    if (slicer, material) not in PROFILE_TEMPLATES:
        raise ExportError(f"no {slicer} profile template for {material}")
    values = dict(PRINT_SETTINGS[material][slicer])
    if material == "tpu":
        _with_layer_height(values, slicer, thickness_mm)
    if slicer == "prusaslicer":  # a PrusaSlicer config bundles print and filament settings
        values.update(FILAMENT_SETTINGS[material][slicer])
    if infill_pct is not None:
        values[INFILL_KEY[slicer]] = format_infill(infill_pct, slicer)
    else:
        values.setdefault(INFILL_KEY[slicer], format_infill(PLATE_DEFAULT_INFILL_PCT, slicer))
    values["profile_name"] = name or Path(PROFILE_TEMPLATES[slicer, material]).stem
    return values


def profiles_dir():
    """The base profiles: ``templates/profiles`` of the checkout, or ``fabgen.profiles`` in a wheel."""
    checkout = Path(__file__).resolve().parents[2] / "templates" / "profiles"
    if checkout.is_dir():
        return checkout
    from importlib import resources

    return resources.files("fabgen.profiles")  # a Traversable: joins with / and reads like a Path


def profile_template(slicer: str, material: str) -> str:
    """Text of the base profile of ``(slicer, material)``.

    Raises ExportError when the template file is missing (e.g. fabgen was
    installed without its ``fabgen.profiles`` package data).
    """
    _check(slicer, material)
    path = profiles_dir() / PROFILE_TEMPLATES[slicer, material]
    try:
        return path.read_text(encoding="utf-8")
    except OSError as error:
        raise ExportError(f"profile template {path} cannot be read: {error.strerror or error}") from None


def _check_value(key: str, value: str) -> str:
    if not isinstance(value, str):
        raise ExportError(f"profile value {key!r} must be a string, got {type(value).__name__}")
    if "\n" in value or "\r" in value:
        raise ExportError(f"profile value {key!r} must be a single line")
    return value


def _fill(template_text: str, values: Mapping[str, str], what: str, quote=lambda text: text) -> str:
    wanted = set(_PLACEHOLDER.findall(template_text))
    missing = sorted(wanted - set(values))
    unused = sorted(set(values) - wanted)
    if missing:
        raise ExportError(f"{what}: no value for placeholder(s) {', '.join(f'@{k}@' for k in missing)}")
    if unused:
        raise ExportError(f"{what}: the template has no placeholder for {', '.join(unused)}")
    return _PLACEHOLDER.sub(lambda match: quote(_check_value(match[1], values[match[1]])), template_text)


def export_prusa_ini(template_text: str, values: Mapping[str, str]) -> bytes:
    """Fill a PrusaSlicer ``.ini`` template: every ``@key@`` becomes ``values[key]``.

    The result loads with ``prusa-slicer --load`` or *File > Import > Import
    Config*. Line endings are normalised to ``\\n``, with a final newline.

    Raises:
        ExportError: a placeholder without a value, a value without a
            placeholder, a value spanning lines, or a key set twice in the result.
    """
    text = _fill(template_text, values, "PrusaSlicer profile")
    lines = text.replace("\r\n", "\n").replace("\r", "\n").rstrip("\n").split("\n")
    seen: set[str] = set()
    for line in lines:
        if line.strip() and not line.lstrip().startswith(("#", ";")):
            key = line.split("=", 1)[0].strip()
            if key in seen:
                raise ExportError(f"PrusaSlicer profile: {key!r} is set twice")
            seen.add(key)
    return ("\n".join(lines) + "\n").encode("utf-8")


def export_orca_json(template_text: str, values: Mapping[str, str]) -> bytes:
    """Fill an OrcaSlicer process/filament JSON template (``"@key@"`` string values).

    Placeholders must be whole JSON strings; the key order of the template is
    kept and the result is indented JSON with a final newline.
    """
    text = _fill(template_text, values, "OrcaSlicer profile", quote=lambda value: json.dumps(value)[1:-1])
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ExportError(f"OrcaSlicer profile template is not valid JSON: {error}") from None
    return (json.dumps(data, indent=4, ensure_ascii=False) + "\n").encode("utf-8")

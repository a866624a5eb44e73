"""Slicer print settings for the TPU flexures and ABS links, and profiles filled from templates.

The flexure settings are :func:`~fabgen.export.print_intent.flexure_intent`
written in each slicer's keys by
:func:`~fabgen.export.print_intent.slicer_settings` (see that module for why
each one matters to the bending stiffness); this module adds the material
and process settings of :mod:`fabgen.export.print_process` and fills the
profile templates.

The layer height is the largest of the printer's heights that divides the
flexure thickness (:func:`fabgen.materials.process.whole_layer_height_mm`:
0.25 mm for 2.5 mm, 10 layers), and the first layer is as thick: PrusaSlicer
and Orca set the first-layer height for the whole plate only, and a thinner
first layer makes the flexure one layer-height difference thinner (0.2 mm
first layer: 2.45 mm, measured), so a profile loaded for the flexures must
keep it equal to the flexure layer height.

Profiles: the base profiles live in ``templates/profiles/`` with ``@key@``
placeholders; :func:`profile_values` gives the values for one of them and
:func:`export_prusa_ini` / :func:`export_orca_json` /
:func:`export_cura_definition` fill it in. Every placeholder must get a value
and every value a placeholder, so a template cannot drift from the settings
defined here. Cura's profile is a machine definition (``.def.json``,
``inherits: fdmprinter``) for CuraEngine, since Cura keeps the layer height
print-wide.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from fabgen.errors import ExportError, FieldError
from fabgen.export.print_intent import PrintIntent, flexure_intent, format_infill, slicer_settings
from fabgen.export.print_process import (  # noqa: F401 - re-exported, the settings' former home
    ABS_FILAMENT_SETTINGS,
    ABS_PRINT_SETTINGS,
    MULTI_EXTRUDERS,
    MULTI_PLATE_SETTINGS,
    TABLE_PROVENANCE,
    TPU_FILAMENT_SETTINGS,
    TPU_PROCESS_SETTINGS,
)
from fabgen.materials.process import DEFAULT_LAYER_STEP_MM, DEFAULT_NOZZLE_MM, whole_layer_height_mm

SLICERS = ("prusaslicer", "orcaslicer", "cura")
MATERIALS = ("tpu", "abs", "multi")

TABLE_THICKNESS_MM = 2.5
"""Flexure thickness the layer heights in :data:`FLEXURE_PRINT_SETTINGS` are chosen for."""

LAYER_HEIGHT_KEYS = {"prusaslicer": ("layer_height", "first_layer_height"),
                     "orcaslicer": ("layer_height", "initial_layer_print_height"), "cura": ()}
"""Each slicer's keys for the layer height and the first layer's height (Cura: print-wide only)."""

_SCOPE = {"prusaslicer": "global", "orcaslicer": "global", "cura": "object"}
"""Plate-level settings: PrusaSlicer and Orca have a plate configuration; a plain 3MF carries Cura's per object."""


def _flexure_settings(slicer: str, layer_height_mm: float, nozzle_mm: float = DEFAULT_NOZZLE_MM) -> dict[str, str]:
    return slicer_settings(flexure_intent(None, layer_height_mm, nozzle_mm=nozzle_mm), slicer, _SCOPE[slicer])


FLEXURE_PRINT_SETTINGS: Mapping[str, Mapping[str, str]] = MappingProxyType({
    slicer: MappingProxyType(_flexure_settings(slicer, 0.25)) for slicer in SLICERS})
"""The thin-flexure print settings, per slicer (read-only), for a 2.5 mm flexure (0.25 mm layers).

:func:`flexure_print_settings` adapts them to another thickness or printer.
Cura sets the layer height only print-wide, so its per-object settings leave
it out.
"""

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
    ("prusaslicer", "multi"): "prusaslicer-multi-material.ini",
    ("orcaslicer", "tpu"): "orcaslicer-tpu-flexure.json",
    ("orcaslicer", "abs"): "orcaslicer-abs-link.json",
    ("cura", "tpu"): "cura-tpu-flexure.def.json",
}
"""Template file in :func:`profiles_dir` of each (slicer, material)."""

_PLACEHOLDER = re.compile(r"@([a-z][a-z0-9_]*)@")


def _check(slicer: str, material: str | None = None) -> None:
    if slicer not in SLICERS:
        raise ExportError(f"unknown slicer {slicer!r}, expected one of {', '.join(SLICERS)}")
    if material is not None and material not in MATERIALS:
        raise ExportError(f"unknown material {material!r}, expected one of {', '.join(MATERIALS)}")


def flexure_layer_height_mm(thickness_mm: float, nozzle_mm: float = DEFAULT_NOZZLE_MM,
                            layer_step_mm: float = DEFAULT_LAYER_STEP_MM) -> float:
    """The layer height that splits a flat flexure's thickness into whole layers (ExportError if none does).

    :func:`fabgen.materials.process.whole_layer_height_mm`: the largest
    multiple of the printer's z step, from 25 % to 75 % of the nozzle, that
    divides the thickness (2.5 mm -> 0.25 mm). A slicer cuts each layer at
    its mid-height, so a thickness that is not whole layers prints a layer
    more or less: measured with PrusaSlicer 2.5, 2.5 mm at 0.2 mm printed
    2.4 mm, and CuraEngine 4.13 2.6 mm (-11 % / +12.5 % stiffness, t³).
    """
    try:
        return whole_layer_height_mm(thickness_mm, nozzle_mm, layer_step_mm).layer_height_mm
    except FieldError as error:
        raise ExportError(f"flexure {error.message}") from None


def _layer_height(thickness_mm: float | None, layer_height_mm: float | None, nozzle_mm: float,
                  layer_step_mm: float) -> float:
    if layer_height_mm is not None:
        return float(layer_height_mm)
    if thickness_mm is None:
        return flexure_layer_height_mm(TABLE_THICKNESS_MM)
    return flexure_layer_height_mm(thickness_mm, nozzle_mm, layer_step_mm)


def flexure_print_settings(slicer: str = "prusaslicer", thickness_mm: float | None = None, *,
                           layer_height_mm: float | None = None, nozzle_mm: float = DEFAULT_NOZZLE_MM,
                           layer_step_mm: float = DEFAULT_LAYER_STEP_MM) -> dict[str, str]:
    """The thin-flexure print settings in ``slicer``'s keys (a new dict; PrusaSlicer and Orca print-wide).

    Args:
        slicer: ``"prusaslicer"``, ``"orcaslicer"`` or ``"cura"`` (Cura: the
            per-object settings, without the print-wide layer heights).
        thickness_mm: Flexure thickness; sets the layer height with
            :func:`flexure_layer_height_mm` (default: 2.5 mm).
        layer_height_mm: The layer height itself (e.g. chosen when the
            design was loaded); overrides ``thickness_mm``.
        nozzle_mm, layer_step_mm: The printer (design fields
            ``printer.nozzle_mm`` and ``printer.layer_step_mm``).
    """
    _check(slicer)
    height = _layer_height(thickness_mm, layer_height_mm, nozzle_mm, layer_step_mm)
    return _flexure_settings(slicer, height, nozzle_mm)


def plate_print_config(material: str, thickness_mm: float | None = None, *, layer_height_mm: float | None = None,
                       nozzle_mm: float = DEFAULT_NOZZLE_MM, layer_step_mm: float = DEFAULT_LAYER_STEP_MM
                       ) -> dict[str, dict[str, str]]:
    """The print configuration of a plate per slicer, as :func:`~fabgen.export.threemf.export_3mf` takes it.

    ``"tpu"``: the thin-flexure settings (layer height and first-layer height
    for ``thickness_mm``, see :func:`flexure_print_settings`) plus TPU
    filament and speed settings; each flexure also carries its own settings
    as object metadata. ``"abs"``: ordinary ABS settings (``thickness_mm`` is
    ignored). ``"multi"``: both materials on one bed: the flexure layer height
    for every object, a wipe tower, the one bed temperature
    (:data:`~fabgen.export.print_process.MULTI_PLATE_SETTINGS`) and the TPU
    speeds.
    """
    _check("prusaslicer", material)
    if material == "abs":
        return {slicer: {**ABS_PRINT_SETTINGS[slicer], **ABS_FILAMENT_SETTINGS[slicer]} for slicer in SLICERS}
    height = _layer_height(thickness_mm, layer_height_mm, nozzle_mm, layer_step_mm)
    config = {}
    for slicer in SLICERS:
        flexure = _flexure_settings(slicer, height, nozzle_mm)
        if material == "tpu":
            config[slicer] = {**flexure, **TPU_FILAMENT_SETTINGS[slicer]}
            if slicer != "cura":
                config[slicer].update(TPU_PROCESS_SETTINGS[slicer])
        else:
            layers = slicer_settings(PrintIntent(layer_height_mm=height, first_layer_height_mm=height), slicer,
                                     _SCOPE[slicer])
            process = TPU_PROCESS_SETTINGS[slicer] if slicer != "cura" else {}
            config[slicer] = {**process, **layers, **MULTI_PLATE_SETTINGS[slicer]}
    return config


def profile_values(slicer: str, material: str, infill_pct: float | None = None,
                   name: str | None = None, thickness_mm: float | None = None, *,
                   layer_height_mm: float | None = None, nozzle_mm: float = DEFAULT_NOZZLE_MM,
                   layer_step_mm: float = DEFAULT_LAYER_STEP_MM,
                   bed_mm: tuple[float, float] = (200.0, 200.0)) -> dict[str, str]:
    """Placeholder values of the ``(slicer, material)`` profile template.

    A PrusaSlicer ``.ini`` holds print and filament settings; an OrcaSlicer
    profile is a process preset (``"type": "process"``), so it holds only the
    print settings, and the filament is chosen in Orca; the Cura profile is a
    CuraEngine machine definition holding print and material settings.

    Args:
        slicer: ``"prusaslicer"``, ``"orcaslicer"`` or ``"cura"`` (TPU only).
        material: ``"tpu"``, ``"abs"`` or (PrusaSlicer) ``"multi"``.
        infill_pct: Sparse-infill density of this profile: a flexure's own
            infill for a per-flexure TPU profile. None for a plate profile
            (ABS: its 20 %; TPU: :data:`PLATE_DEFAULT_INFILL_PCT`, which the
            per-object infill in the 3MF overrides).
        name: Profile name written into the file (default: the template's stem).
        thickness_mm: TPU only: flexure thickness, for the layer height.
        layer_height_mm, nozzle_mm, layer_step_mm: as for :func:`flexure_print_settings`.
        bed_mm: The bed: Cura's machine (CuraEngine places a mesh's origin at its middle), and where the
            multi-material profile puts the wipe tower.
    """
    _check(slicer, material)
    if (slicer, material) not in PROFILE_TEMPLATES:
        raise ExportError(f"no {slicer} profile template for {material}")
    if material == "multi":
        from fabgen.export.print_plates import wipe_tower_position_mm

        values = dict(plate_print_config("multi", thickness_mm, layer_height_mm=layer_height_mm, nozzle_mm=nozzle_mm,
                                         layer_step_mm=layer_step_mm)[slicer])
        values.update(wipe_tower_position_mm(bed_mm))  # the strip the plate keeps free (a profile outranks the 3MF)
    elif material == "tpu":
        height = _layer_height(thickness_mm, layer_height_mm, nozzle_mm, layer_step_mm)
        scope = "global" if slicer == "cura" else _SCOPE[slicer]
        values = slicer_settings(flexure_intent(None, height, nozzle_mm=nozzle_mm), slicer, scope)
        values.update(TPU_PROCESS_SETTINGS[slicer])
        if slicer != "orcaslicer":  # Orca: a process preset; the filament is a preset of its own
            values.update(TPU_FILAMENT_SETTINGS[slicer])
    else:
        values = dict(ABS_PRINT_SETTINGS[slicer])
        if slicer == "prusaslicer":  # a PrusaSlicer config bundles print and filament settings
            values.update(ABS_FILAMENT_SETTINGS[slicer])
    if material != "multi":
        if infill_pct is not None:
            _check(slicer)
            values[INFILL_KEY[slicer]] = format_infill(infill_pct, slicer)
        else:
            values.setdefault(INFILL_KEY[slicer], format_infill(PLATE_DEFAULT_INFILL_PCT, slicer))
    if slicer == "cura":
        values.update(_cura_machine(nozzle_mm, bed_mm))
    if slicer == "cura":  # derived from the density: the fdmprinter formula CuraEngine does not evaluate
        intent = flexure_intent(float(values["infill_sparse_density"]), 1.0, nozzle_mm=nozzle_mm)
        values["infill_line_distance"] = slicer_settings(intent, "cura")["infill_line_distance"]
    values["profile_name"] = name or Path(PROFILE_TEMPLATES[slicer, material]).stem.removesuffix(".def")
    return values


def _cura_machine(nozzle_mm: float, bed_mm: tuple[float, float]) -> dict[str, str]:
    return {"machine_width": f"{float(bed_mm[0]):g}", "machine_depth": f"{float(bed_mm[1]):g}",
            "machine_height": "200", "machine_heated_bed": "True", "machine_center_is_zero": "False",
            "machine_nozzle_size": f"{float(nozzle_mm):g}"}


def cura_extruder_settings(nozzle_mm: float = DEFAULT_NOZZLE_MM, filament_mm: float = 1.75) -> dict[str, str]:
    """Extruder-train settings for CuraEngine (``-e0 -s key=value``): ``fdmextruder`` keeps its own defaults
    (a 2.85 mm filament) whatever the machine definition overrides."""
    return {"material_diameter": f"{float(filament_mm):g}", "machine_nozzle_size": f"{float(nozzle_mm):g}"}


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
    return _fill_json(template_text, values, "OrcaSlicer profile")


def _fill_json(template_text: str, values: Mapping[str, str], what: str) -> bytes:
    text = _fill(template_text, values, what, quote=lambda value: json.dumps(value)[1:-1])
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ExportError(f"{what} template is not valid JSON: {error}") from None
    return (json.dumps(data, indent=4, ensure_ascii=False) + "\n").encode("utf-8")


def export_cura_definition(template_text: str, values: Mapping[str, str]) -> bytes:
    """Fill a CuraEngine machine definition template (``"@key@"`` string values, like Orca's).

    The result is a ``.def.json`` that ``CuraEngine slice -j`` loads, with
    Cura's ``fdmprinter`` definitions on ``CURA_ENGINE_SEARCH_PATH``; every
    override is a ``default_value``, the only value CuraEngine reads.
    """
    return _fill_json(template_text, values, "Cura definition")

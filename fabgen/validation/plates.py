"""Checks of a 3MF plate against the manifest: its meshes, every setting it carries for its slicers, its tabs.

One file of each plate is for PrusaSlicer (``<name>.3mf``: object metadata
and modifier volumes), the other for Orca, Bambu Studio and Cura
(``<name>-orca.3mf``: objects of parts); :attr:`PlateRecord.slicers` says
which. The checks:

- ``plate.objects``: each object's model part is its part's mesh;
- ``plate.infill``: each object's own infill, in every slicer's metadata the
  file holds, is the manifest's (a flexure's is its joint's ``infill_pct``);
- ``plate.settings``: every setting the manifest lists for an object is in
  the file for the plate's slicers, and a flexure's are the ones its
  stiffness needs: what :func:`~fabgen.export.print_intent.flexure_intent`
  gives for its infill and the printer's layer height and nozzle (so a
  manifest edited along with the file is still caught); on the
  multi-material plate each object is on its material's extruder;
- ``plate.tabs``: each flexure has its two tab modifiers, at 100 % infill
  for the plate's slicers, covering the first and last ``tab_mm``;
- ``plate.layers``: the plate's print configuration sets the first layer as
  thick as the flexure layers (print-wide in PrusaSlicer and Orca; issue 9);
- ``plate.layout``: the objects lie apart on the bed.
"""

from __future__ import annotations

import json
from typing import Iterator

import numpy as np

from ..enums import Slicer
from ..errors import ExportError
from ..export.slicer_profile import INFILL_KEY
from ..manifest import PlateObject, PlateRecord, PrinterRecord
from .model import DIMENSION_TOLERANCE_FRAC, FingerPart, bounds_error, relative_error

TAB_TOLERANCE_MM = 0.02
"""How far a tab modifier's box may be from the tab (the modifiers stay 0.01 mm inside the flexure)."""
FIRST_LAYER_KEYS = {"prusaslicer": ("Metadata/Slic3r_PE.config", "layer_height", "first_layer_height"),
                    "components": ("Metadata/project_settings.config", "layer_height", "initial_layer_print_height")}
"""Where each layout keeps its print-wide layer heights."""


def _percent(text: str | None, slicer: str) -> float | None:
    """An infill value as a slicer reads it: PrusaSlicer and Orca need the '%' sign."""
    if text is None:
        return None
    text = text.strip()
    if slicer != Slicer.CURA:
        if not text.endswith("%"):
            return None  # PrusaSlicer would read a bare number as a fraction
        text = text[:-1]
    try:
        return float(text)
    except ValueError:
        return None


def plate_checks(plate: PlateRecord, data: bytes, parts: dict[str, FingerPart],
                 infill_by_name: dict[str, float], printer: PrinterRecord | None = None) -> Iterator[tuple]:
    """Every ``plate.*`` check of one plate file (rows of check, passed, measured, required, figures)."""
    from ..export.threemf_read import read_3mf

    objects = read_3mf(data)
    records = {o.name: o for o in plate.objects}
    yield _objects_row(plate, objects, parts)
    yield _infill_row(objects, records, infill_by_name)
    yield _settings_row(plate, objects, records, parts, infill_by_name, printer)
    if plate.material != "ABS":  # the plates with flexures
        yield _tabs_row(plate, objects, records, parts)
        if printer is not None:
            yield _layers_row(plate, data, printer)
    yield _layout_row(plate, objects)


def _objects_row(plate: PlateRecord, objects, parts: dict[str, FingerPart]) -> tuple:
    from ..geometry.mesh import mesh_volume

    listed = {o.name for o in plate.objects}
    names = {o.name for o in objects}
    mismatch = []
    worst_volume = worst_bounds = 0.0
    for obj in objects:
        part = parts.get(obj.name)
        if part is None:
            mismatch.append(f"{obj.name}: no such part")
            continue
        if not len(obj.faces):
            mismatch.append(f"{obj.name}: no triangles")
            continue
        volume = mesh_volume(obj.vertices_mm, obj.faces)
        want = mesh_volume(part.vertices, part.faces)
        lo, hi = obj.vertices_mm.min(axis=0), obj.vertices_mm.max(axis=0)
        bounds = np.stack([part.vertices.min(axis=0), part.vertices.max(axis=0)])
        volume_error = relative_error(volume, want)  # a tampered part may have none
        bound_error = bounds_error(np.stack([lo, hi]), bounds)
        worst_volume, worst_bounds = max(worst_volume, volume_error), max(worst_bounds, bound_error)
        if volume_error > 1e-6 or bound_error > DIMENSION_TOLERANCE_FRAC:
            mismatch.append(f"{obj.name}: volume {volume:.6g} vs {want:.6g} mm³")
    if names != listed:
        mismatch.append(f"objects {sorted(names)} but the manifest lists {sorted(listed)}")
    return ("plate.objects", not mismatch,
            "; ".join(mismatch) if mismatch else f"{len(objects)} objects match their STLs",
            "every object's mesh equals its part's (volume 1e-6, bounds 1e-3 rel)",
            {"worst_volume_error_frac": worst_volume, "worst_bounds_error_frac": worst_bounds})


def _infill_row(objects, records: dict[str, PlateObject], infill_by_name: dict[str, float]) -> tuple:
    wrong = []
    for obj in objects:
        record = records.get(obj.name)
        want = record.infill_pct if record is not None else None
        if obj.name in infill_by_name and want != infill_by_name[obj.name]:
            wrong.append(f"{obj.name} manifest {want!r} % (its joint's: {infill_by_name[obj.name]:g} %)")
        if want is None and obj.name not in infill_by_name:
            continue  # no infill of its own: the plate's applies
        for slicer, text in obj.infill.items():
            value = _percent(text, slicer)
            if value is None or want is None or abs(value - want) > 1e-9:
                wrong.append(f"{obj.name} {slicer} {text!r}")
    return ("plate.infill", not wrong,
            "disagree: " + ", ".join(wrong) if wrong
            else "every object's own infill equals the manifest's in each slicer's metadata",
            "each object's infill = the manifest's (a flexure's: its joint's infill_pct; '%' for PrusaSlicer, Orca)",
            {"disagreements": len(wrong)})


def _differences(want, got, where: str) -> list[str]:
    """Each key of ``want`` that ``got`` lacks or holds another value for."""
    return [f"{where} {key} = {got.get(key)!r}, not {value!r}" for key, value in want.items() if got.get(key) != value]


def _expected(plate: PlateRecord, record: PlateObject, part: FingerPart | None, infill: float | None,
              printer: PrinterRecord | None) -> tuple[dict, list[str]]:
    """What fabgen's intent gives a flexure (its stiffness settings), and the object's extruder problems."""
    from ..enums import PrintMaterial
    from ..export.print_intent import flexure_intent, slicer_settings
    from ..export.print_process import MULTI_EXTRUDERS

    problems = []
    material = part.record.material if part is not None else None
    extruder = MULTI_EXTRUDERS[material.value] if plate.material == "TPU+ABS" and material is not None else None
    if record.extruder != extruder:
        problems.append(f"{record.name} extruder {record.extruder!r}, not {extruder!r}")
    if material is not PrintMaterial.TPU or printer is None or infill is None:
        return {}, problems
    intent = flexure_intent(infill, printer.layer_height_mm, nozzle_mm=printer.nozzle_mm, extruder=extruder)
    return {s: slicer_settings(intent, s) for s in plate.slicers}, problems


def _settings_row(plate: PlateRecord, objects, records: dict[str, PlateObject], parts: dict[str, FingerPart],
                  infill_by_name: dict[str, float], printer: PrinterRecord | None) -> tuple:
    wrong, checked = [], 0
    for obj in objects:
        record = records.get(obj.name)
        if record is None:
            continue  # plate.objects reports it
        intended, problems = _expected(plate, record, parts.get(obj.name), infill_by_name.get(obj.name), printer)
        wrong += problems
        for slicer in plate.slicers:
            listed = record.settings.get(slicer, {})
            wrong += _differences(listed, obj.settings.get(slicer, {}), f"{obj.name} {slicer}")
            if slicer in intended:
                wrong += _differences(intended[slicer], listed, f"{obj.name} {slicer} (manifest)")
            checked += len(listed)
    slicers = ", ".join(plate.slicers)
    return ("plate.settings", not wrong,
            "; ".join(wrong[:8]) + (f"; ... {len(wrong)} in all" if len(wrong) > 8 else "") if wrong
            else f"{checked} settings for {slicers} as the manifest lists them; each flexure's as its stiffness needs",
            f"every object's settings for {slicers} = the manifest's; a flexure's = its print intent "
            "(infill, one wall, no solid layers, the flexure layer height, ...); multi plate: ABS extruder 1, TPU 2",
            {"disagreements": len(wrong), "settings": checked})


def _tab_boxes(part: FingerPart) -> list[tuple[float, float]]:
    shape = part.shape
    return [(0.0, shape.tab_mm), (shape.length_mm + shape.tab_mm, shape.length_mm + 2 * shape.tab_mm)]


def _tabs_row(plate: PlateRecord, objects, records: dict[str, PlateObject], parts: dict[str, FingerPart]) -> tuple:
    from ..enums import PrintMaterial

    wrong, worst, tabs = [], 0.0, 0
    for obj in objects:
        part, record = parts.get(obj.name), records.get(obj.name)
        if part is None or record is None or part.record.material is not PrintMaterial.TPU:
            continue
        regions = {r.name: r for r in obj.modifiers}
        if sorted(regions) != sorted(m.name for m in record.modifiers) or len(regions) != 2:
            wrong.append(f"{obj.name} modifiers {sorted(regions)}, manifest {[m.name for m in record.modifiers]}")
            continue
        spans = []
        for modifier in record.modifiers:
            region = regions[modifier.name]
            for slicer in plate.slicers:
                got = region.settings.get(slicer, {})
                wrong += _differences(modifier.settings.get(slicer, {}), got, f"{obj.name} {modifier.name} {slicer}")
                if _percent(got.get(INFILL_KEY[slicer]), slicer) != 100.0:
                    wrong.append(f"{obj.name} {modifier.name} {slicer} infill {got.get(INFILL_KEY[slicer])!r}")
            low, high = region.vertices_mm.min(axis=0), region.vertices_mm.max(axis=0)
            half = np.array([part.shape.thickness_mm, part.shape.width_mm]) / 2
            across = float(np.max(np.abs(np.concatenate([half - high[1:], low[1:] + half]))))
            spans.append((float(low[0]), float(high[0]), across))
            tabs += 1
        for (x0, x1), (low, high, across) in zip(_tab_boxes(part), sorted(spans)):
            error = max(abs(low - x0), abs(high - x1), across)
            worst = max(worst, error)
            if error > TAB_TOLERANCE_MM:
                wrong.append(f"{obj.name} tab {x0:g}-{x1:g} mm covered by {low:.3g}-{high:.3g} mm "
                             f"({across:.3g} mm short across)")
    return ("plate.tabs", not wrong, "; ".join(wrong[:8]) if wrong else f"{tabs} tabs at 100 % for "
            f"{', '.join(plate.slicers)}, each covering its tab within {worst:.3g} mm",
            "each flexure: two modifiers at 100 % infill over its first and last tab_mm "
            f"(within {TAB_TOLERANCE_MM:g} mm)",
            {"tabs": tabs, "worst_coverage_error_mm": worst, "disagreements": len(wrong)})


def _print_config(data: bytes, layout: str) -> dict[str, str]:
    """The plate's print-wide settings as written (PrusaSlicer's ``; key = value`` lines, Orca's JSON)."""
    from ..export.zipread import read_entries

    path = FIRST_LAYER_KEYS[layout][0]
    try:  # within the zip caps: a bomb in the config is the objects check's FAIL, not a read here
        text = read_entries(data, (path,))[path].decode("utf-8")
    except (KeyError, ExportError, UnicodeDecodeError):
        return {}
    if layout == "components":
        try:
            return {k: str(v) for k, v in json.loads(text).items()}
        except (ValueError, AttributeError):
            return {}
    return dict(line[2:].split(" = ", 1) for line in text.splitlines()[1:] if line.startswith("; ") and " = " in line)


def _layers_row(plate: PlateRecord, data: bytes, printer: PrinterRecord) -> tuple:
    _, layer_key, first_key = FIRST_LAYER_KEYS[plate.layout]
    config = _print_config(data, plate.layout)
    want = printer.layer_height_mm
    heights = {key: config.get(key) for key in (layer_key, first_key)}
    wrong = []
    for key, text in heights.items():
        try:
            ok = text is not None and abs(float(text) - want) < 1e-9
        except ValueError:
            ok = False
        if not ok:
            wrong.append(f"{key} = {text!r}")
    return ("plate.layers", not wrong,
            ("plate config: " + ", ".join(wrong)) if wrong else f"{layer_key} = {first_key} = {want:g} mm",
            f"the plate's layer height and first-layer height = the flexure layer height {want:g} mm "
            f"({printer.flexure_layers} whole layers; a slicer sets the first layer for the whole plate)",
            {"layer_height_mm": want})


def _layout_row(plate: PlateRecord, objects) -> tuple:
    from ..geometry.measure import transform_points

    bed = np.array(plate.bed_mm)
    boxes = []
    for obj in (o for o in objects if len(o.vertices_mm)):
        placed = transform_points(obj.vertices_mm, obj.transform)
        boxes.append((obj.name, placed.min(axis=0), placed.max(axis=0)))
    problems = [f"{n} outside the {bed[0]:g} x {bed[1]:g} mm bed" for n, lo, hi in boxes
                if np.any(lo[:2] < -1e-9) or np.any(hi[:2] > bed + 1e-9)]
    problems += [f"{n} not on the bed (z from {lo[2]:.3g})" for n, lo, hi in boxes if abs(lo[2]) > 1e-6]
    if boxes:  # every pair at once: footprints overlap when each starts before the other ends
        lo = np.array([b[1][:2] for b in boxes])
        hi = np.array([b[2][:2] for b in boxes])
        apart = np.any(lo[:, None, :] >= hi[None, :, :], axis=2) | np.any(lo[None, :, :] >= hi[:, None, :], axis=2)
        for i, j in zip(*np.nonzero(np.triu(~apart, k=1))):
            problems.append(f"{boxes[i][0]} overlaps {boxes[j][0]}")
    return ("plate.layout", not problems, "; ".join(problems) if problems else
            f"{len(boxes)} objects apart, on the bed", "no overlaps, inside the bed, resting on z = 0",
            {"problems": len(problems)})

"""The print files of a finger: STLs in print orientation, the TPU, ABS and multi-material
3MF plates in PrusaSlicer's and Orca's layouts, and the slicer profiles."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..enums import PartRole, Slicer
from ..manifest import PlateModifier, PlateObject, PlateRecord, frozen
from ..masses import orientation_of as lies
from ..masses import print_transform
from ..tasks import in_order

from .plan import PartPlan


LAYOUTS = (("prusaslicer", "", (Slicer.PRUSASLICER,)), ("components", "-orca", (Slicer.ORCASLICER, Slicer.CURA)))
"""Each plate's two files: PrusaSlicer's ``<name>.3mf``, and ``<name>-orca.3mf`` for Orca, Bambu Studio and Cura."""


PLATES = (("tpu", "TPU", "flat-flexure"), ("abs", "ABS", "link-upright"), ("multi", "TPU+ABS", "mixed"))
"""Each plate: its file stem's suffix, its material(s) and how its parts lie (the ABS plate's are
``mixed`` when a crossing link lies on its side)."""


def orientation_of(plan: PartPlan) -> str:
    """How a part lies in print (:func:`fabgen.masses.orientation_of` of its shape)."""
    return lies(plan.shape)


@dataclass(frozen=True, eq=False)
class PrintFiles:
    """The files a user prints from, and what the manifest says about them."""

    files: dict[str, bytes]
    transforms: dict[str, np.ndarray]  # part name -> local-to-STL transform
    plates: tuple[PlateRecord, ...]
    profiles: tuple[str, ...]
    flexure_settings: Mapping[Slicer, Mapping[str, str]]  # the plate settings the flexures print with


def _settings(intent, slicers, scope: str) -> Mapping[Slicer, Mapping[str, str]]:
    from ..export.print_intent import slicer_settings

    return MappingProxyType({s: MappingProxyType(slicer_settings(intent, s, scope)) for s in slicers})


def _plate_records(plates, stem: str, material: str, orientation: str, bed_mm) -> list[PlateRecord]:
    """The manifest's record of each plate file: per object its placement, extruder, settings and modifiers."""
    from ..export.print_plates import plate_names
    from ..export.threemf import object_ids

    records = []
    for name, items in zip(plate_names(stem, len(plates)), plates):
        for layout, suffix, slicers in LAYOUTS:
            objects = tuple(PlateObject(
                id=object_id, name=item.name, infill_pct=_pct(item.settings.infill_pct),
                transform=frozen(item.transform), extruder=item.settings.extruder,
                settings=_settings(item.settings, slicers, "object"),
                modifiers=tuple(PlateModifier(m.name, _settings(m.intent, slicers, "volume")) for m in item.modifiers))
                for object_id, item in zip(object_ids(items, layout), items))
            records.append(PlateRecord(file=f"{name}{suffix}.3mf", material=material, bed_mm=bed_mm,
                                       orientation=orientation, layout=layout, slicers=slicers, objects=objects))
    return records


def _plates(finger_name: str, parts: dict, infill_by_part: dict[str, float], layer_height_mm: float,
            nozzle_mm: float, bed_mm: tuple[float, float],
            abs_infill_by_part: Mapping[str, float], thumbnails: bool = True, run=in_order
            ) -> tuple[dict[str, bytes], list[PlateRecord]]:
    """The TPU, ABS and multi-material plates (each numbered when the bed needs more than one), both layouts."""
    from ..export.print_plates import PlatePart, abs_plates, multi_material_plates, tpu_plates, wipe_tower_position_mm
    from ..export.slicer_profile import plate_print_config

    everything = []
    for name, (plan, part) in parts.items():
        if plan.role is PartRole.COUPON:  # the fit coupon prints from its STLs, before the finger
            continue
        flexure = plan.role is PartRole.FLEXURE
        everything.append(PlatePart(name, part.vertices_mm, part.faces, "TPU" if flexure else "ABS",
                                    infill_by_part[name] if flexure else abs_infill_by_part.get(name),
                                    dataclasses.asdict(plan.shape) if flexure else None,
                                    orientation_of(plan)))
    h, n = layer_height_mm, nozzle_mm
    multi = plate_print_config("multi", layer_height_mm=h, nozzle_mm=n)
    multi["prusaslicer"].update(wipe_tower_position_mm(bed_mm))
    laid = {
        "tpu": (tpu_plates([p for p in everything if p.material == "TPU"], layer_height_mm=h, nozzle_mm=n,
                           bed_mm=bed_mm, plate_name=f"{finger_name}-tpu"),
                plate_print_config("tpu", layer_height_mm=h, nozzle_mm=n)),
        "abs": (abs_plates([p for p in everything if p.material == "ABS"], bed_mm=bed_mm,
                           plate_name=f"{finger_name}-abs"), plate_print_config("abs")),
        "multi": (multi_material_plates(everything, layer_height_mm=h, nozzle_mm=n, bed_mm=bed_mm,
                                        plate_name=f"{finger_name}-multi"), multi),
    }
    files: dict[str, bytes] = {}
    records: list[PlateRecord] = []
    tasks = [(laid[kind][0], f"{finger_name}-{kind}", laid[kind][1], bed_mm, thumbnails) for kind, _, _ in PLATES]
    costs = [sum(len(item.faces) for plate in plates for item in plate) for plates, *_ in tasks]
    for (kind, material, orientation), made in zip(PLATES, run(_plate_files, tasks, costs=costs)):
        plates = laid[kind][0]
        if {p.lies for p in everything if material in ("TPU+ABS", p.material)} - {orientation}:
            orientation = "mixed"  # a crossing link on its side
        files |= made
        records += _plate_records(plates, f"{finger_name}-{kind}", material, orientation, bed_mm)
    return files, records


def _plate_files(plates, stem: str, config, bed_mm: tuple[float, float], thumbnails: bool) -> dict[str, bytes]:
    """One kind's plates (a task: :mod:`fabgen.tasks`)."""
    from ..export.print_plates import plate_files

    return plate_files(plates, stem, config, bed_mm=bed_mm, thumbnail=thumbnails)


def _profiles(infill_by_part: dict[str, float], layer_height_mm: float, nozzle_mm: float,
              bed_mm: tuple[float, float]) -> dict[str, bytes]:
    """Per slicer a TPU plate profile and one per flexure; PrusaSlicer's and Orca's ABS, PrusaSlicer's multi."""
    from ..export.slicer_profile import (export_cura_definition, export_orca_json, export_prusa_ini,
                                        profile_template, profile_values)

    writers = {"prusaslicer": ("ini", export_prusa_ini), "orcaslicer": ("json", export_orca_json),
               "cura": ("def.json", export_cura_definition)}
    files = {}
    for slicer, (ext, write) in writers.items():
        jobs = [(f"{slicer}-tpu-plate", "tpu", None)]
        jobs += [(f"{slicer}-abs", "abs", None)] if slicer != "cura" else []
        jobs += [("prusaslicer-multi-material", "multi", None)] if slicer == "prusaslicer" else []
        jobs += [(f"{slicer}-{name}", "tpu", pct) for name, pct in infill_by_part.items()]
        for stem, material, pct in jobs:
            values = profile_values(slicer, material, infill_pct=pct, name=stem, layer_height_mm=layer_height_mm,
                                    nozzle_mm=nozzle_mm, bed_mm=bed_mm)
            files[f"profiles/{stem}.{ext}"] = write(profile_template(slicer, material), values)
    return files


def print_files(finger_name: str, parts: dict, infill_by_part: dict[str, float], *, layer_height_mm: float,
                nozzle_mm: float, bed_mm: tuple[float, float],
                abs_infill_by_part: Mapping[str, float] | None = None, thumbnails: bool = True,
                run=in_order) -> PrintFiles:
    """STLs in print orientation, the TPU, ABS and multi-material 3MF plates and the slicer profiles of a finger.

    ``layer_height_mm`` splits the flexures into whole layers (the design's
    ``FingerSpec.flexure_layers``); ``nozzle_mm`` and ``bed_mm`` are the
    design's printer. ``abs_infill_by_part``: ABS parts that print at their
    own infill (the calibration coupons' levers, solid so that their stated
    mass holds). ``thumbnails=False`` leaves the plates' pictures out (the layout
    check before any mesh, whose files are not kept). ``run`` runs each kind of
    plate (:mod:`fabgen.tasks`).
    """
    from ..export.slicer_profile import flexure_print_settings
    from ..export.stl import export_stl

    files: dict[str, bytes] = {}
    transforms = {}
    for name, (plan, part) in parts.items():
        transform = print_transform(part.vertices_mm, orientation_of(plan))
        transforms[name] = transform
        files[f"parts/{name}.stl"] = export_stl(part, transform)
    bed = (float(bed_mm[0]), float(bed_mm[1]))
    plate_bytes, plates = _plates(finger_name, parts, infill_by_part, layer_height_mm, nozzle_mm, bed,
                                  abs_infill_by_part or {}, thumbnails, run)
    files |= plate_bytes
    files |= _profiles(infill_by_part, layer_height_mm, nozzle_mm, bed)
    return PrintFiles(
        files=files, transforms=transforms, plates=tuple(plates),
        profiles=tuple(sorted(n for n in files if n.startswith("profiles/"))),
        flexure_settings=MappingProxyType({s: MappingProxyType(flexure_print_settings(
            s, layer_height_mm=layer_height_mm, nozzle_mm=nozzle_mm)) for s in Slicer}))


def _pct(value: float | None) -> float | None:
    return None if value is None else float(value)

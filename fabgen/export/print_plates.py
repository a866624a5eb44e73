"""The finger's print plates: TPU flexures, ABS links, and both on one multi-material plate.

Each function lays parts out on as many numbered plates as the bed needs
(:func:`~fabgen.export.plate.layout_plates`, which refuses a part larger than
the bed) with every object's own settings:

- a flexure: :func:`~fabgen.export.print_intent.flexure_intent` (its infill,
  one wall, no solid layers, the flexure layer height, ...) and a 100 %
  modifier on each tab (:func:`~fabgen.export.plate.tab_modifiers`);
- a link: the ABS settings, at its plate's layer height.

On the multi-material plate every object is assigned to its material's
extruder (:data:`~fabgen.export.print_process.MULTI_EXTRUDERS`: ABS 1, TPU 2)
and prints at the flexures' layer height, because a wipe tower needs one
layer height for all objects (PrusaSlicer #2835). The back of the bed is left
free for the wipe tower, and parts stay more than twice the brim apart.

:func:`plate_files` turns plates into the files a user opens: for each
plate a PrusaSlicer 3MF and an Orca/Bambu/Cura 3MF (the ``components``
layout, see :mod:`fabgen.export.threemf`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fabgen.errors import ExportError
from fabgen.export.plate import PlateItem, layout_plates, tab_modifiers
from fabgen.export.print_intent import PrintIntent, flexure_intent, tab_intent
from fabgen.export.print_process import ABS_BRIM_MM, MULTI_EXTRUDERS, plate_gap_mm

WIPE_TOWER_DEPTH_MM = 40.0
"""Strip along the back of the bed kept free for the wipe tower on a multi-material plate."""
WIPE_TOWER_WIDTH_MM = 60.0

ORIENTATION = {"TPU": "flat-flexure", "ABS": "link-upright"}


@dataclass(frozen=True, eq=False)
class PlatePart:
    """A part to print, in its design frame.

    Attributes:
        name: File stem, e.g. ``"flexure-03"``.
        vertices_mm, faces: The mesh.
        material: ``"TPU"`` (a flexure) or ``"ABS"`` (a link).
        infill_pct: A flexure's designed infill; an ABS part's own, when it
            must not take the plate's (a calibration lever prints solid).
        shape: A flexure's ``length_mm``, ``tab_mm``, ``thickness_mm`` and
            ``width_mm`` (``FlexureShape`` as a dict), for its tabs.
    """

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    material: str
    infill_pct: float | None = None
    shape: Mapping[str, float] | None = None


def abs_intent(layer_height_mm: float | None = None, extruder: int | None = None) -> PrintIntent:
    """The links' settings (ordinary ABS: 3 walls, 5 top / 4 bottom layers, 20 % grid)."""
    return PrintIntent(infill_pct=20.0, layer_height_mm=layer_height_mm, walls=3, top_layers=5, bottom_layers=4,
                       pattern="grid", extruder=extruder)


def _flexure(part: PlatePart, layer_height_mm: float, nozzle_mm: float, extruder: int | None, tabs: bool):
    if part.infill_pct is None:
        raise ExportError(f"flexure {part.name!r} has no infill")
    intent = flexure_intent(part.infill_pct, layer_height_mm, nozzle_mm=nozzle_mm, extruder=extruder)
    if not tabs:
        return intent, ()
    if part.shape is None:
        raise ExportError(f"flexure {part.name!r} has no shape for its tabs")
    shape = part.shape
    return intent, tab_modifiers(shape["length_mm"], shape["tab_mm"], shape["thickness_mm"], shape["width_mm"],
                                 tab_intent(nozzle_mm=nozzle_mm))


def _check_materials(parts: Sequence[PlatePart], allowed: set[str], plate_name: str) -> None:
    wrong = [f"{p.name} ({p.material})" for p in parts if p.material not in allowed]
    if wrong:
        raise ExportError(f"plate {plate_name!r}: parts of another material: {', '.join(wrong)}")


def tpu_plates(parts: Sequence[PlatePart], *, layer_height_mm: float, nozzle_mm: float = 0.4,
               bed_mm: tuple[float, float] = (200.0, 200.0), gap_mm: float = 5.0, tabs: bool = True,
               plate_name: str = "tpu") -> tuple[tuple[PlateItem, ...], ...]:
    """The flexures flat, each with its whole intent and solid tabs, on numbered plates."""
    _check_materials(parts, {"TPU"}, plate_name)
    settings = {p.name: _flexure(p, layer_height_mm, nozzle_mm, None, tabs) for p in parts}
    return layout_plates([(p.name, p.vertices_mm, p.faces) for p in parts], ORIENTATION["TPU"],
                         infill_pct={p.name: p.infill_pct for p in parts},
                         intent={n: s[0] for n, s in settings.items()},
                         modifiers={n: s[1] for n, s in settings.items()}, bed_mm=bed_mm, gap_mm=gap_mm,
                         plate_name=plate_name)


def abs_plates(parts: Sequence[PlatePart], *, bed_mm: tuple[float, float] = (200.0, 200.0),
               gap_mm: float | None = None, plate_name: str = "abs") -> tuple[tuple[PlateItem, ...], ...]:
    """The links upright (channels vertical), brims apart, on numbered plates.

    Their settings are the plate's; a part with its own ``infill_pct`` gets
    the ABS intent at that infill.
    """
    _check_materials(parts, {"ABS"}, plate_name)
    own = {p.name: abs_intent().with_(infill_pct=p.infill_pct) for p in parts if p.infill_pct is not None}
    return layout_plates([(p.name, p.vertices_mm, p.faces) for p in parts], ORIENTATION["ABS"], bed_mm=bed_mm,
                         gap_mm=plate_gap_mm(ABS_BRIM_MM) if gap_mm is None else gap_mm, plate_name=plate_name,
                         intent=own or None)


def multi_material_plates(parts: Sequence[PlatePart], *, layer_height_mm: float, nozzle_mm: float = 0.4,
                          bed_mm: tuple[float, float] = (200.0, 200.0), gap_mm: float | None = None,
                          extruders: Mapping[str, int] = MULTI_EXTRUDERS, tabs: bool = True,
                          plate_name: str = "multi") -> tuple[tuple[PlateItem, ...], ...]:
    """Links and flexures on one bed (or numbered plates), each object on its material's extruder.

    Every object gets the flexures' layer height; the links their ABS
    settings, the flexures their whole intent and solid tabs. The parts are
    laid out in front of a :data:`WIPE_TOWER_DEPTH_MM` strip at the back of
    the bed (:func:`wipe_tower_position_mm`), ``gap_mm`` (default: more than
    twice the ABS brim) apart.
    """
    _check_materials(parts, set(extruders), plate_name)
    bed = np.asarray(bed_mm, dtype=float)
    if bed[1] <= WIPE_TOWER_DEPTH_MM:
        raise ExportError(f"plate {plate_name!r}: a {bed[0]:g} x {bed[1]:g} mm bed has no room for a wipe tower")
    ordered = sorted(parts, key=lambda p: (p.material != "ABS", ))  # links first: taller rows at the front
    intents, modifiers = {}, {}
    for part in ordered:
        if part.material == "TPU":
            intents[part.name], modifiers[part.name] = _flexure(part, layer_height_mm, nozzle_mm,
                                                                extruders["TPU"], tabs)
        else:
            intents[part.name] = abs_intent(layer_height_mm, extruders[part.material])
            if part.infill_pct is not None:
                intents[part.name] = intents[part.name].with_(infill_pct=part.infill_pct)
    return layout_plates([(p.name, p.vertices_mm, p.faces) for p in ordered],
                         {p.name: ORIENTATION["TPU" if p.material == "TPU" else "ABS"] for p in ordered},
                         intent=intents, modifiers=modifiers, bed_mm=(bed[0], bed[1] - WIPE_TOWER_DEPTH_MM),
                         gap_mm=plate_gap_mm(ABS_BRIM_MM) if gap_mm is None else gap_mm, plate_name=plate_name)


def wipe_tower_position_mm(bed_mm: tuple[float, float] = (200.0, 200.0)) -> dict[str, str]:
    """PrusaSlicer's wipe tower settings for the strip :func:`multi_material_plates` keeps free."""
    bed = np.asarray(bed_mm, dtype=float)
    return {"wipe_tower_x": f"{(bed[0] - WIPE_TOWER_WIDTH_MM) / 2:g}",
            "wipe_tower_y": f"{bed[1] - WIPE_TOWER_DEPTH_MM + 5:g}",
            "wipe_tower_width": f"{WIPE_TOWER_WIDTH_MM:g}", "wipe_tower_rotation_angle": "0"}


def plate_names(stem: str, count: int) -> list[str]:
    """``stem`` for a single plate, else ``stem-1``, ``stem-2``, ... (numbered plates)."""
    return [stem] if count == 1 else [f"{stem}-{i}" for i in range(1, count + 1)]


def plate_files(plates: Sequence[Sequence[PlateItem]], stem: str,
                print_config: Mapping[str, Mapping[str, str]], *, bed_mm: tuple[float, float] = (200.0, 200.0),
                thumbnail: bool = True, components: bool = True) -> dict[str, bytes]:
    """The files of numbered plates: ``<name>.3mf`` (PrusaSlicer) and ``<name>-orca.3mf`` (Orca/Bambu, Cura)."""
    from fabgen.export.threemf import export_3mf

    files = {}
    for name, items in zip(plate_names(stem, len(plates)), plates):
        files[f"{name}.3mf"] = export_3mf(items, plate_name=name, print_config=print_config, thumbnail=thumbnail,
                                          bed_mm=bed_mm)
        if components:
            files[f"{name}-orca.3mf"] = export_3mf(items, plate_name=name, print_config=print_config,
                                                   flavour="components", thumbnail=thumbnail, bed_mm=bed_mm)
    return files

"""design.yaml's ``printer``: the nozzle, z step and bed the parts are printed with (issue 9).

    printer: {nozzle_mm: 0.4, layer_step_mm: 0.05, bed_mm: [200, 200]}   # the defaults

Two printing rules are checked when the design loads, so a design that cannot
be printed as asked is refused in one line before any solving or meshing:

- **whole layers**: each finger's flexure thickness is split into layers of
  the largest height the printer can print well that divides it
  (:func:`fabgen.materials.process.whole_layer_height_mm`; 2.5 mm -> 10 x
  0.25 mm), kept on the finger as :attr:`FingerSpec.flexure_layers`; when no
  height divides it, the message names the thickness's own YAML path and the
  nearest thicknesses that would work;
- **the bed**: every part must fit every plate it is laid out on, with that
  plate's margins (:data:`PLATES`): the flexures flat on the TPU plate, the
  links upright on the ABS plate, and all of them on the multi-material
  plate, whose back :data:`WIPE_TOWER_DEPTH_MM` is kept for the wipe tower.
  A finger that needs several beds is split over numbered plates; only a
  single part too large is refused.

The margins are the export's own (``fabgen/export/print_plates.py``,
``print_process.plate_gap_mm``); design may not import export, so they are
restated here and ``tests/test_printer.py`` checks that the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator

from ..errors import DesignError, FieldError
from ..materials.process import DEFAULT_LAYER_STEP_MM, DEFAULT_NOZZLE_MM, WholeLayers, whole_layer_height_mm

TPU_GAP_MM = 5.0
"""Margin and gap of the TPU plate (``tpu_plates``'s ``gap_mm``)."""
ABS_GAP_MM = 8.0
"""Margin and gap of the ABS and multi-material plates: ``plate_gap_mm(ABS_BRIM_MM)``, twice the 3 mm brim + 2."""
WIPE_TOWER_DEPTH_MM = 40.0
"""The strip at the back of the multi-material plate kept for the wipe tower."""

PLATES = (("TPU plate", ("flexure",), TPU_GAP_MM, 0.0),
          ("ABS plate", ("link",), ABS_GAP_MM, 0.0),
          ("multi-material plate", ("flexure", "link"), ABS_GAP_MM, WIPE_TOWER_DEPTH_MM))
"""Each plate: its name, the parts it holds, its margin, and the depth kept free at the back."""


@dataclass(frozen=True)
class PrinterSpec:
    """The printer: nozzle diameter, the z axis's step and the bed (x, y), all in mm."""

    nozzle_mm: float = DEFAULT_NOZZLE_MM
    layer_step_mm: float = DEFAULT_LAYER_STEP_MM
    bed_mm: tuple[float, float] = (200.0, 200.0)


def parse_printer(raw: Any) -> PrinterSpec:
    """The ``printer`` mapping (every field optional)."""
    from .fields import mapping, number, shown  # not at the top: records imports this module for PrinterSpec
    from .records import LIMITS

    raw = mapping(raw, "printer", ("nozzle_mm", "layer_step_mm", "bed_mm"))
    nozzle = number(raw.get("nozzle_mm", DEFAULT_NOZZLE_MM), "printer.nozzle_mm", *LIMITS.nozzle_mm, unit=" mm")
    step = number(raw.get("layer_step_mm", DEFAULT_LAYER_STEP_MM), "printer.layer_step_mm",
                  *LIMITS.layer_step_mm, unit=" mm")
    bed = raw.get("bed_mm", [200.0, 200.0])
    if not isinstance(bed, list) or len(bed) != 2:
        raise DesignError("printer.bed_mm", f"must be [x, y] in mm, got {shown(bed)}")
    bed_mm = tuple(number(v, f"printer.bed_mm[{i}]", *LIMITS.bed_mm, unit=" mm") for i, v in enumerate(bed))
    return PrinterSpec(nozzle_mm=nozzle, layer_step_mm=step, bed_mm=bed_mm)


def flexure_layers(printer: PrinterSpec, thickness_mm: float, thickness_field: str) -> WholeLayers:
    """The flexure thickness in whole layers; DesignError naming ``thickness_field`` or ``printer.*``."""
    try:
        return whole_layer_height_mm(thickness_mm, printer.nozzle_mm, printer.layer_step_mm)
    except FieldError as error:
        field = thickness_field if error.field == "thickness_mm" else f"printer.{error.field}"
        raise DesignError(field, error.reason) from None


def thickness_field(raw_finger: dict, where: str) -> str:
    """Where a finger's flexure thickness was written: its first module, its ``module``, or the defaults.

    Every module of a finger has the same thickness (the loader checks), so
    the first module that sets it names it; the top-level ``module`` is named
    when nothing closer does (also for the built-in default).
    """
    modules = raw_finger.get("modules")
    if isinstance(modules, list):
        for i, module in enumerate(modules):
            if _sets_thickness(module):
                return f"{where}.modules[{i}].flexure.thickness_mm"
    if _sets_thickness(raw_finger.get("module")):
        return f"{where}.module.flexure.thickness_mm"
    return "module.flexure.thickness_mm"


def _sets_thickness(module: Any) -> bool:
    flexure = module.get("flexure") if isinstance(module, dict) else None
    return isinstance(flexure, dict) and "thickness_mm" in flexure


def _footprints(finger) -> Iterator[tuple[str, str, str, float, float]]:
    """Every part of a finger: kind, name, how it lies, and its (x, y) size on the bed.

    The plates lay a flexure flat (``l + 2 tab`` along x, its width along y)
    and stand a link on its proximal face (its height along x, its width
    along y; ``fabgen/export/plate.py`` ``ROTATION``).
    """
    yield "link", "link-00 (the base)", "standing", finger.base_link.height_mm, finger.base_link.width_mm
    for i, module in enumerate(finger.modules, start=1):
        f, k = module.flexure, module.link
        yield "flexure", f"flexure-{i:02d}", "laid flat", f.length_mm + 2 * f.tab_mm, f.width_mm
        yield "link", f"link-{i:02d}", "standing", k.height_mm, k.width_mm


def check_bed(printer: PrinterSpec, finger) -> None:
    """Refuse a part that no bed of ``printer.bed_mm`` can take on a plate it is laid out on."""
    bed_x, bed_y = printer.bed_mm
    for kind, part, lies, size_x, size_y in _footprints(finger):
        for plate, kinds, gap, kept in PLATES:
            room = (bed_x - 2 * gap, bed_y - kept - 2 * gap)
            if kind in kinds and (size_x > room[0] + 1e-9 or size_y > room[1] + 1e-9):
                back = f", less the back {kept:g} mm kept for the wipe tower" if kept else ""
                raise DesignError("printer.bed_mm", (
                    f"{finger.field} ({finger.name}): {part} is {size_x:g} x {size_y:g} mm {lies}, larger than "
                    f"the {plate} takes on a {bed_x:g} x {bed_y:g} mm bed ({room[0]:g} x {room[1]:g} mm inside "
                    f"its {gap:g} mm margins{back})"))

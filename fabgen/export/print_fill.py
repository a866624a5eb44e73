"""The printed fill of a part: how much of each region its print settings deposit, and its mass.

The other half of the mass estimate: :mod:`fabgen.geometry.fill` splits a part's
layers into walls, solid, bridging and sparse regions; this module gives each
region its share of material from the print settings fabgen writes, and so a
part's mass and centre of mass:

- walls, solid infill: full (:mod:`fabgen.geometry.fill`: PrusaSlicer's flow model
  lays its lines one spacing apart, so a band of lines deposits its area times
  the layer height);
- bridging (the first solid layer over sparse infill or over a void): PrusaSlicer
  2.5 prints it as round threads of the nozzle's diameter ``d``, ``d + 0.05`` mm
  apart (``Flow::bridging_flow``, ``BRIDGE_EXTRA_SPACING``): ``(pi d² / 4) / ((d +
  0.05) h)`` of a full layer, 1.40 for 0.4 mm at 0.2 mm layers;
- sparse infill at a density ``p``: ``(p + 2.3) / 100`` of full, the affine law the
  slicer notes measured (PrusaSlicer's infill anchors and line ends add about 2.3
  percentage points), 0 at 0 % and at most full;
- a top or bottom surface's solid reaches 3 mm into the infill around it
  (PrusaSlicer's ``EXTERNAL_INFILL_MARGIN``), and an infill island smaller than
  ``solid_infill_below_area`` (70 mm², PrusaSlicer's default, which fabgen's ABS
  settings keep) prints solid.

The settings are the ones fabgen writes: the ABS links' (:data:`~.print_process.ABS_PRINT_SETTINGS`,
PrusaSlicer's: 3 perimeters, 5 top and 4 bottom layers, 20 % grid, 0.2 mm layers,
its automatic 1.125 × nozzle width), and the flexures' (:func:`~.print_intent.flexure_intent`:
one wall, no solid layers, the design's infill, solid tabs). Checked against
PrusaSlicer's own G-code for the same parts (``tests/test_masses.py``: within 10 %;
measured per part in the README). Densities: the solid materials'
(:data:`SOLID_DENSITY_G_PER_CM3`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .print_intent import FLEXURE_LINE_WIDTH_FACTOR, flexure_intent
from .print_process import ABS_PRINT_SETTINGS

#: solid densities, g/cm³ (ABS: 1.04, Ineos Styrolution Terluran GP-35 and the usual 1.04-1.06
#: of ABS filament data sheets; TPU 95A: 1.21, NinjaFlex-class data sheets give 1.19-1.23)
SOLID_DENSITY_G_PER_CM3 = {"ABS": 1.04, "TPU": 1.21}
#: PrusaSlicer's sparse infill deposits (p + this) % of full (the slicer notes: 10/20/40 % boxes)
SPARSE_OFFSET_PP = 2.3
#: PrusaSlicer 2.5: a top, bottom or bridging surface's solid reaches this far into the infill
SOLID_MARGIN_MM = 3.0
#: PrusaSlicer 2.5: bridge threads lie their diameter plus this apart
BRIDGE_EXTRA_SPACING_MM = 0.05
#: PrusaSlicer's default solid_infill_below_area (mm²), which fabgen's ABS settings keep
SOLID_BELOW_AREA_MM2 = 70.0
#: PrusaSlicer's automatic extrusion width, as a multiple of the nozzle
AUTO_WIDTH_FACTOR = 1.125


@dataclass(frozen=True)
class PrintFill:
    """How one part prints, for its mass: the layer rules (as :class:`fabgen.geometry.fill.FillRules`
    takes them), the infill and the material."""

    layer_height_mm: float
    line_width_mm: float
    walls: int
    top_layers: int
    bottom_layers: int
    solid_below_area_mm2: float
    solid_margin_mm: float
    bridge_factor: float
    infill_pct: float
    material: str  # "ABS" or "TPU"

    @property
    def rules(self) -> dict:
        """The keyword arguments of :class:`fabgen.geometry.fill.FillRules`."""
        return {"layer_height_mm": self.layer_height_mm, "line_width_mm": self.line_width_mm,
                "walls": self.walls, "top_layers": self.top_layers,
                "bottom_layers": self.bottom_layers, "solid_below_area_mm2": self.solid_below_area_mm2,
                "solid_margin_mm": self.solid_margin_mm}


def bridge_factor(nozzle_mm: float, layer_height_mm: float) -> float:
    """A bridging layer's material relative to a full one: ``(pi d² / 4) / ((d + 0.05) h)``."""
    return math.pi * nozzle_mm**2 / 4.0 / ((nozzle_mm + BRIDGE_EXTRA_SPACING_MM) * layer_height_mm)


def sparse_fraction(infill_pct: float) -> float:
    """The share of full material a sparse infill of ``infill_pct`` deposits (module docstring)."""
    if infill_pct <= 0:
        return 0.0
    return min(1.0, (float(infill_pct) + SPARSE_OFFSET_PP) / 100.0)


def abs_link_fill(nozzle_mm: float = 0.4) -> PrintFill:
    """The ABS links' fill: PrusaSlicer's settings of :data:`ABS_PRINT_SETTINGS`."""
    settings = ABS_PRINT_SETTINGS["prusaslicer"]
    height = float(settings["layer_height"])
    return PrintFill(layer_height_mm=height, line_width_mm=AUTO_WIDTH_FACTOR * nozzle_mm,
                     walls=int(settings["perimeters"]), top_layers=int(settings["top_solid_layers"]),
                     bottom_layers=int(settings["bottom_solid_layers"]),
                     solid_below_area_mm2=SOLID_BELOW_AREA_MM2, solid_margin_mm=SOLID_MARGIN_MM,
                     bridge_factor=bridge_factor(nozzle_mm, height),
                     infill_pct=float(settings["fill_density"].rstrip("%")), material="ABS")


def flexure_fill(infill_pct: float, layer_height_mm: float, nozzle_mm: float = 0.4) -> PrintFill:
    """A flexure's fill: :func:`flexure_intent` (one wall, no solid layers, nothing solid by area)."""
    intent = flexure_intent(infill_pct, layer_height_mm, nozzle_mm=nozzle_mm)
    return PrintFill(layer_height_mm=layer_height_mm,
                     line_width_mm=intent.line_width_mm or FLEXURE_LINE_WIDTH_FACTOR * nozzle_mm,
                     walls=int(intent.walls), top_layers=int(intent.top_layers),
                     bottom_layers=int(intent.bottom_layers),
                     solid_below_area_mm2=float(intent.solid_infill_below_area_mm2),
                     solid_margin_mm=SOLID_MARGIN_MM,
                     bridge_factor=bridge_factor(nozzle_mm, layer_height_mm),
                     infill_pct=float(infill_pct), material="TPU")


@dataclass(frozen=True, eq=False)
class PieceMass:
    """A printed piece: its filament volume (cm³), mass (g) and centre of mass (mm, the part's frame)."""

    filament_cm3: float
    mass_g: float
    com_mm: np.ndarray  # (3,)


def deposited(volume_mm3: dict, moment_mm4: dict, fill: PrintFill, zone_infill_pct=None,
              zones=("",)) -> PieceMass:
    """The filament, mass and centre of mass of the regions of ``zones`` (as
    :class:`fabgen.geometry.fill.FillRegions` keys them) under ``fill``; a zone's sparse
    infill is ``zone_infill_pct[zone]`` where given (a modifier), else the part's."""
    share = {"wall": 1.0, "solid": 1.0, "bridge": fill.bridge_factor}
    override = zone_infill_pct or {}
    volume, moment = 0.0, np.zeros(3)
    for (zone, kind), v in volume_mm3.items():
        if zone not in zones:
            continue
        factor = share.get(kind) if kind != "sparse" else sparse_fraction(
            override.get(zone, fill.infill_pct))
        volume += factor * v
        moment = moment + factor * np.asarray(moment_mm4[zone, kind], dtype=float)
    density = SOLID_DENSITY_G_PER_CM3[fill.material]
    com = moment / volume if volume > 0 else np.zeros(3)
    return PieceMass(filament_cm3=volume / 1000.0, mass_g=density * volume / 1000.0, com_mm=com)

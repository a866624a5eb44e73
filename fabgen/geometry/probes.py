"""Solids that stand for the hardware a check fits into a part, and a label's deboss as cut.

Each round probe's facets lie outside its circle, so a probe that cuts no
material proves the round part it stands for fits.
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import CrossSection, FillRule, Manifold

from .features import Label, hexagon_mm
from .text import label_section

#: facets of a round probe: 64, so that one 0.01 mm narrower than a line-to-line hole of 32 facets fits
#: it (up to an 8 mm hole)
SEGMENTS = 64


def _circumscribed(diameter_mm: float) -> float:
    return diameter_mm / 2 / math.cos(math.pi / SEGMENTS)


def pin(diameter_mm: float, x_mm: float, z_mm: float, height_mm: float) -> Manifold:
    """A pin along y through a part ``height_mm`` tall (1 mm beyond both faces), its axis at (x, z)."""
    solid = Manifold.cylinder(height_mm + 2.0, _circumscribed(diameter_mm), circular_segments=SEGMENTS)
    return solid.rotate((-90.0, 0.0, 0.0)).translate((x_mm, -height_mm / 2 - 1.0, z_mm))


def along_x(diameter_mm: float, x0_mm: float, x1_mm: float, y_mm: float, z_mm: float) -> Manifold:
    """A round rod along x from ``x0`` to ``x1`` on the axis (y, z): a screw, a knot, a crimp's sleeve."""
    solid = Manifold.cylinder(x1_mm - x0_mm, _circumscribed(diameter_mm), circular_segments=SEGMENTS)
    return solid.rotate((0.0, 90.0, 0.0)).translate((x0_mm, y_mm, z_mm))


def sliding_nut(flats_mm: float, height_mm: float, x_mm: float, z_mm: float, travel_y_mm: float) -> Manifold:
    """A hex nut (axis along x, flats across z) at (x, 0, z), and every place it passes sliding by ``travel_y``."""
    nut = Manifold.extrude(CrossSection([hexagon_mm(flats_mm)], FillRule.Positive), height_mm)
    nut = nut.transform(np.array([[0.0, 0.0, 1.0, x_mm], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, z_mm]]))
    return Manifold.batch_hull([nut, nut.translate((0.0, travel_y_mm, 0.0))])


def deboss_error_frac(solid: Manifold, label: Label) -> float:
    """Area between a face's deboss (its section half the label's depth in) and the label's outline.

    As a share of the outline's area, within the outline's box (0.15 mm around it).
    """
    outline = label_section(label.text, label.em_mm, label.arrow_mm)
    frame = np.vstack([np.asarray(v, dtype=float) for v in (label.right, label.up, label.normal)])
    shift = -frame @ np.asarray(label.centre_mm, dtype=float)
    material = solid.transform(np.column_stack([frame, shift])).slice(-label.depth_mm / 2)
    bounds = np.array(outline.bounds())
    box = CrossSection.square(tuple(bounds[2:] - bounds[:2] + 0.3)).translate(tuple(bounds[:2] - 0.15))
    debossed = box - material
    return float(((debossed - outline).area() + (outline - debossed).area()) / outline.area())

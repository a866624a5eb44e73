"""Printing process rules the design must satisfy: a flexure is a whole number of layers.

Pure stdlib, so :mod:`fabgen.design` can refuse a thickness when it loads a
design and :mod:`fabgen.export` can set the slicers' layer heights from the
same rule.

Why whole layers: a slicer cuts each layer at its mid-height, so a 2.5 mm
plate at 0.2 mm layers (12.5 layers) prints 12 or 13 layers, 2.4 or 2.6 mm:
measured with PrusaSlicer 2.5 (2.4 mm) and CuraEngine 4.13 (2.6 mm). The
bending stiffness of the plate goes with t³ (``EI = E w t³ / 12``), which is
-11 % / +12.5 %.

The rule (issue 9): the printer moves its z axis in steps of
``layer_step_mm`` (default 0.05 mm); a layer prints well from 25 % to 75 % of
the nozzle diameter (default 0.4 mm, so 0.1-0.3 mm). Among those heights the
largest that divides the thickness is used (fewest layers, shortest print):
2.5 mm -> 0.25 mm, 10 layers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fabgen.errors import FieldError

DEFAULT_NOZZLE_MM = 0.4
DEFAULT_LAYER_STEP_MM = 0.05
MIN_LAYER_FRACTION = 0.25
"""Thinnest layer, as a fraction of the nozzle diameter."""
MAX_LAYER_FRACTION = 0.75
"""Thickest layer, as a fraction of the nozzle diameter."""
_DIGITS = 9  # heights and thicknesses are compared after rounding to 1 nm


@dataclass(frozen=True)
class WholeLayers:
    """A thickness split into whole layers: ``layers × layer_height_mm == thickness_mm``."""

    thickness_mm: float
    layer_height_mm: float
    layers: int


def _positive(value: float, field: str) -> float:
    number = float(value)
    if not (math.isfinite(number) and number > 0):
        raise FieldError(field, f"must be a positive number of mm, got {value!r}")
    return number


def allowed_layer_heights_mm(nozzle_mm: float = DEFAULT_NOZZLE_MM,
                             layer_step_mm: float = DEFAULT_LAYER_STEP_MM) -> tuple[float, ...]:
    """The layer heights a printer can print well: multiples of its z step from 25 % to 75 % of the nozzle.

    Ascending; 0.4 mm nozzle, 0.05 mm step: ``(0.1, 0.15, 0.2, 0.25, 0.3)``.

    Raises:
        FieldError: ``nozzle_mm`` or ``layer_step_mm`` not positive, or no
            multiple of the step in the range (field ``layer_step_mm``).
    """
    nozzle = _positive(nozzle_mm, "nozzle_mm")
    step = _positive(layer_step_mm, "layer_step_mm")
    low, high = MIN_LAYER_FRACTION * nozzle, MAX_LAYER_FRACTION * nozzle
    first, last = math.ceil(round(low / step, 6)), math.floor(round(high / step, 6))
    heights = tuple(round(k * step, _DIGITS) for k in range(max(first, 1), last + 1))
    if not heights:
        raise FieldError("layer_step_mm", f"{step:g} mm has no multiple between {low:g} and {high:g} mm "
                                          f"(25-75 % of the {nozzle:g} mm nozzle)")
    return heights


def _layers(thickness: float, height: float) -> int | None:
    count = round(thickness / height)
    return count if count >= 1 and abs(thickness - count * height) <= 1e-6 * max(thickness, 1.0) else None


def nearest_whole_layer_thicknesses_mm(thickness_mm: float, nozzle_mm: float = DEFAULT_NOZZLE_MM,
                                       layer_step_mm: float = DEFAULT_LAYER_STEP_MM
                                       ) -> tuple[WholeLayers | None, WholeLayers | None]:
    """The nearest thicknesses below and above ``thickness_mm`` that are whole layers of an allowed height.

    Each is given with the height the rule would choose for it (the largest
    that divides it); ``None`` below when no allowed height fits under the
    thickness.
    """
    thickness = _positive(thickness_mm, "thickness_mm")
    heights = allowed_layer_heights_mm(nozzle_mm, layer_step_mm)
    below, above = set(), set()
    for height in heights:
        count = thickness / height
        low, high = math.floor(count + 1e-9), math.ceil(count - 1e-9)
        if low >= 1 and round(low * height, _DIGITS) < round(thickness, _DIGITS):
            below.add(round(low * height, _DIGITS))
        if round(high * height, _DIGITS) > round(thickness, _DIGITS):
            above.add(round(high * height, _DIGITS))

    def whole(value: float) -> WholeLayers:
        height = max(h for h in heights if _layers(value, h))
        return WholeLayers(value, height, _layers(value, height))

    return (whole(max(below)) if below else None), whole(min(above))


def whole_layer_height_mm(thickness_mm: float, nozzle_mm: float = DEFAULT_NOZZLE_MM,
                          layer_step_mm: float = DEFAULT_LAYER_STEP_MM) -> WholeLayers:
    """The largest allowed layer height (:func:`allowed_layer_heights_mm`) that divides the thickness.

    Raises:
        FieldError: field ``thickness_mm`` when no allowed height divides
            it, naming the nearest thicknesses that would work, e.g.
            ``thickness_mm: 2.57 mm is not a whole number of 0.1-0.3 mm
            layers (0.05 mm steps, 0.4 mm nozzle); nearest that are:
            2.55 mm (17 x 0.15 mm), 2.6 mm (13 x 0.2 mm)``.
    """
    thickness = _positive(thickness_mm, "thickness_mm")
    heights = allowed_layer_heights_mm(nozzle_mm, layer_step_mm)
    for height in reversed(heights):
        count = _layers(thickness, height)
        if count:
            return WholeLayers(thickness, height, count)
    below, above = nearest_whole_layer_thicknesses_mm(thickness, nozzle_mm, layer_step_mm)
    options = ", ".join(f"{w.thickness_mm:g} mm ({w.layers} x {w.layer_height_mm:g} mm)"
                        for w in (below, above) if w is not None)
    raise FieldError("thickness_mm", f"{thickness:g} mm is not a whole number of {heights[0]:g}-{heights[-1]:g} mm "
                                     f"layers ({float(layer_step_mm):g} mm steps, {float(nozzle_mm):g} mm nozzle); "
                                     f"nearest that are: {options}")

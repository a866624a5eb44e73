"""What the coupons are: shapes from the design's module, and the masses to hang on each.

A stiffness coupon is the design's module (the first finger's first module:
its flexure section and free length, its base link's pocket for the clamp,
its link's pocket for the lever). The masses for each coupon are chosen so that,
at the stiffness the design's table expects at the coupon's infill (rescaled
by eq. (13) to the coupon's flexure, as a build does), the largest bends the
coupon to :func:`target_angle_rad`: the design's working range (its largest
joint angle) with a margin, at least 0.5 rad (below that the readings say
little), at most 1 rad (where the model is tested). Masses are whole grams, on
the nearest hole that needs no more than :data:`MAX_MASS_G`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import FieldError
from ..geometry.coupons import ClampShape, FrictionBlockShape, LeverShape, PocketSection
from ..geometry.shapes import FlexureShape, LinkShape
from ..manifest.coupons import LoadStep
from ..materials import FlexureGeometry, scale_to_geometry, stiffness_at
from ..mechanics.coupon_fit import CouponLoading

DEFAULT_INFILL_PCT = (20.0, 35.0, 50.0, 65.0, 80.0, 100.0)
DEFAULT_REPEATS = 2
MAX_COUPONS = 25
"""Two markers per coupon, and the dictionary has 50."""
ABS_DENSITY_G_PER_CM3 = 1.04
"""Solid ABS (typical datasheet value); the levers print at 100 % infill."""
TPU_DENSITY_G_PER_CM3 = 1.21
"""Solid TPU 95A (typical datasheet value; NinjaFlex states 1.19)."""
MARKER_MM = 12.0
"""The black square of a printed marker (2 mm cells); its pad is 16 mm, quiet zone included."""
PAD_THICKNESS_MM = 1.5
CLAMP_GRIP_MM = 24.0
"""Length of the clamp block behind its marker pad, for a vice or a C-clamp."""
LEVER_END_WALL_MM = 2.0
LEVER_ARM_HEIGHT_MM = 7.0
LEVER_ARM_WIDTH_MM = 5.0
HOLE_DIAMETER_MM = 2.5
HOLE_PITCH_MM = 10.0
HOLES = 5
MAX_MASS_G = 400.0
LOAD_STEPS = 8
DRUM_RADIUS_MM = 6.0
DRUM_LENGTH_MM = 15.0
DRUM_WRAPS_DEG = (90.0, 180.0, 360.0)
MOUTH_WRAPS_DEG = (30.0, 60.0, 90.0)
SWITCHED_WRAPS_DEG = (0.0, 30.0, 60.0)
FRICTION_MASSES_G = (50.0, 100.0)


@dataclass(frozen=True)
class CouponRequest:
    """What the user asks ``fabgen calibrate coupons`` for."""

    infill_pct: tuple[float, ...] = DEFAULT_INFILL_PCT
    repeats: int = DEFAULT_REPEATS
    printer: str = "not stated"

    def checked(self) -> "CouponRequest":
        levels = self.infill_pct
        if not levels or any(not (0 < v <= 100) for v in levels):
            raise FieldError("--infill", f"every level must be a percentage in (0, 100], got "
                                         f"{','.join(f'{v:g}' for v in levels) or 'none'}")
        if len(set(levels)) != len(levels):
            raise FieldError("--infill", "a level appears twice")
        if not 1 <= self.repeats <= MAX_COUPONS:
            raise FieldError("--repeats", f"must be from 1 to {MAX_COUPONS}, got {self.repeats}")
        if len(levels) * self.repeats > MAX_COUPONS:
            raise FieldError("--infill", f"{len(levels)} levels x {self.repeats} repeats make "
                                         f"{len(levels) * self.repeats} coupons, more than the {MAX_COUPONS} "
                                         "that the 50 markers of DICT_4X4_50 can tell apart")
        if not self.printer.isprintable() or not 0 < len(self.printer) <= 80:
            raise FieldError("--printer", "must be one line of 1 to 80 printable characters")
        return CouponRequest(tuple(sorted(float(v) for v in levels)), self.repeats, self.printer)


@dataclass(frozen=True)
class CouponShapes:
    """The shapes every stiffness coupon of a design shares, and the friction block's."""

    flexure: FlexureShape
    clamp: ClampShape  # label set per coupon
    lever: LeverShape
    friction: FrictionBlockShape
    design_geometry: FlexureGeometry


def coupon_shapes(design: Design) -> CouponShapes:
    """The coupons' shapes from the design's first module, base link and tendon."""
    finger = design.fingers[0]
    module, base = finger.modules[0], finger.base_link
    f, link, tendon = module.flexure, module.link, module.tendon
    pad = MARKER_MM * 8 / 6

    def pocket(clearance: float) -> PocketSection:
        return PocketSection(f.thickness_mm, f.width_mm, f.tab_mm, clearance)

    lever_pocket = pocket(link.pocket_clearance_mm)
    head = lever_pocket.depth_mm + LEVER_END_WALL_MM
    first = HOLE_PITCH_MM * math.ceil((head + HOLE_DIAMETER_MM / 2 + 1.5) / HOLE_PITCH_MM)
    holes = tuple(first + HOLE_PITCH_MM * i for i in range(HOLES))

    def channel(exit_side: int) -> LinkShape:
        return LinkShape(
            length_mm=link.length_mm, height_mm=link.height_mm, width_mm=link.width_mm,
            flexure_thickness_mm=f.thickness_mm, flexure_width_mm=f.width_mm, tab_mm=f.tab_mm,
            pocket_clearance_mm=link.pocket_clearance_mm, tendon_offset_mm=tendon.offset_mm,
            channel_diameter_mm=tendon.channel_diameter_mm, chamfer_mm=tendon.chamfer_mm,
            entry_side=1, exit_side=exit_side, has_proximal_pocket=False, has_distal_pocket=False)

    return CouponShapes(
        flexure=FlexureShape(length_mm=f.length_mm, tab_mm=f.tab_mm, thickness_mm=f.thickness_mm,
                             width_mm=f.width_mm),
        clamp=ClampShape(CLAMP_GRIP_MM + pad, base.height_mm, base.width_mm,
                         pocket(base.pocket_clearance_mm), pad, PAD_THICKNESS_MM),
        lever=LeverShape(head, link.height_mm, link.width_mm, lever_pocket, holes[-1] + 4.0,
                         min(LEVER_ARM_HEIGHT_MM, link.height_mm), LEVER_ARM_WIDTH_MM, HOLE_DIAMETER_MM,
                         holes, pad, PAD_THICKNESS_MM, pad_y_mm=_pad_y(lever_pocket, pad)),
        friction=FrictionBlockShape(channel(1), channel(-1), DRUM_RADIUS_MM, DRUM_LENGTH_MM),
        design_geometry=FlexureGeometry(f.length_mm, f.thickness_mm, f.width_mm))


def _pad_y(pocket: PocketSection, pad_mm: float) -> float:
    """The lever pad's lower edge: its upper edge 0.5 mm under the head hole (a wall above the pocket)."""
    from ..geometry.coupons import HEAD_HOLE_WALL_MM

    return pocket.half_y_mm + HEAD_HOLE_WALL_MM - 0.5 - pad_mm


def expected_stiffness(design: Design, geometry: FlexureGeometry, infill_pct) -> np.ndarray:
    """What the design's own table says at ``infill_pct`` for the coupon's flexure (eq. 13)."""
    table = scale_to_geometry(design.material.table, geometry)
    return stiffness_at(table, np.asarray(infill_pct, dtype=float), design.material.mapping)


def target_angle_rad(working_range_rad: float) -> float:
    """The angle the largest mass should reach: 1.1 x the working range, within [0.5, 1] rad."""
    return float(np.clip(1.1 * working_range_rad, 0.5, 1.0))


def _mass_for_angle(loading: CouponLoading, k: float, holes: np.ndarray, target_rad: float) -> np.ndarray:
    """Per hole (along, across), the hanging mass (g) that bends the coupon to ``target_rad`` (bisection)."""
    low, high = np.zeros(len(holes)), np.full(len(holes), 5000.0)
    for _ in range(50):
        mid = 0.5 * (low + high)
        angle = loading.angle_rad(k, mid, holes[:, 0], holes[:, 1])
        over = ~(angle <= target_rad)  # NaN (past 90 degrees) is over
        low, high = np.where(over, low, mid), np.where(over, mid, high)
    return 0.5 * (low + high)


def load_plan(loading: CouponLoading, k: float, holes_mm: tuple[tuple[float, float], ...],
              target_rad: float) -> tuple[int, tuple[LoadStep, ...], str | None]:
    """The hole (its index), the readings (zero, loading, unloading back to zero) and a warning if any."""
    holes = np.asarray(holes_mm, dtype=float)
    baseline = float(loading.angle_rad(k, 0.0, holes[0, 0])[0])
    warning = None
    if not baseline < target_rad - 0.1:
        warning = (f"the lever alone is expected to bend it by {math.degrees(baseline):.0f} degrees: "
                   "hang small masses and stop before the lever points down")
        target_rad = min(baseline + 0.3, 1.3)
    needed = _mass_for_angle(loading, k, holes, target_rad)
    fitting = np.flatnonzero(needed <= MAX_MASS_G)
    pick = int(fitting[0]) if fitting.size else len(holes) - 1
    top = float(needed[pick])
    if not fitting.size:
        warning = f"needs {top:.0f} g at the farthest hole to reach {math.degrees(target_rad):.0f} degrees"
    masses = sorted({max(1.0, float(round(top * j / LOAD_STEPS))) for j in range(1, LOAD_STEPS + 1)})
    angles = np.degrees(loading.angle_rad(k, np.array([0.0] + masses), *holes[pick]))
    load = [LoadStep(0.0, "load", float(angles[0]))]
    load += [LoadStep(m, "load", float(a)) for m, a in zip(masses, angles[1:])]
    # unloading starts by reading the largest mass again, a hold later: every mass is read both ways
    unload = [LoadStep(s.mass_g, "unload", s.expected_angle_deg) for s in reversed(load)]
    return pick, tuple(load + unload), warning

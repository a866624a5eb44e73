"""The assembly features of the parts, as records and closed-form geometry (pure numpy).

- :class:`PinHoles`: a cross pin per pocket, through both link walls and the
  flexure's tab (along y), and the play a pinned tab leaves (:func:`pocket_play_rad`);
- :class:`Label`: text debossed on a face (:mod:`fabgen.geometry.text` lays it out);
- :class:`Mount`: the base's bolt pattern, through holes and nut traps (:data:`SCREWS`);
- :func:`s_curve`: the smooth path of a channel that changes side, and the
  channel's section as printed (:func:`section_polygon`, a teardrop when the
  channel runs horizontally in print).

Every part's frame is :mod:`fabgen.geometry.shapes`': x along the finger, y the
bending direction, z across the width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .channel import (SEGMENTS, channel_path_mm, channel_reach_z_mm, channel_section, exit_angle_rad,
                      section_area_mm2, trumpet_extra_mm3)

Vec3 = tuple[float, float, float]


# ---------------------------------------------------------------- records

@dataclass(frozen=True)
class PinHoles:
    """A cross pin per pocket: holes along y through the link's walls and the flexure's tabs.

    Attributes:
        pin_diameter_mm: The pin (default a length of 1.75 mm filament).
        diameter_mm: The link's holes: the pin plus its clearance, so it slides through the ABS.
        inset_mm: The pin's axis from the pocket's face (link), or from the end
            of the free length into the tab (flexure): the same point once assembled.
        offset_mm: The axis at z = +offset (link); the flexure has a hole at
            both ±offset, so it goes in either way up.
        tab_diameter_mm: The flexure's holes: the pin's own diameter (line to line,
            their facets outside the circle), so the TPU grips the pin and the
            tab cannot tilt on it.
    """

    pin_diameter_mm: float
    diameter_mm: float
    inset_mm: float
    offset_mm: float
    tab_diameter_mm: float


@dataclass(frozen=True)
class Label:
    """Text debossed into a face: its ink box centred on ``centre_mm``, reading along ``right``.

    The face's outward normal is ``right × up``; the text is cut ``depth_mm``
    deep into it. ``arrow_mm`` > 0 adds an arrow of that length under the text,
    pointing along ``right``.
    """

    text: str
    centre_mm: Vec3
    right: Vec3
    up: Vec3
    em_mm: float
    depth_mm: float
    arrow_mm: float = 0.0

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.right, self.up)


@dataclass(frozen=True)
class ExitGuide:
    """The base's rounded tendon exit: an arc of ``radius_mm`` that opens the bore by ``growth_mm``."""

    radius_mm: float
    growth_mm: float

    @property
    def angle_rad(self) -> float:
        """How far from the finger's axis the tendon may leave without touching an edge."""
        return exit_angle_rad(self.radius_mm, self.growth_mm)


@dataclass(frozen=True)
class Screw:
    """An ISO metric screw (ISO 4762 socket head) and its hex nut (ISO 4032)."""

    diameter_mm: float
    clearance_hole_mm: float  # ISO 273 medium series
    nut_flats_mm: float
    nut_height_mm: float


SCREWS = {"M2": Screw(2.0, 2.4, 4.0, 1.6), "M2.5": Screw(2.5, 2.9, 5.0, 2.0),
          "M3": Screw(3.0, 3.4, 5.5, 2.4), "M4": Screw(4.0, 4.5, 7.0, 3.2)}
#: ISO 4762 lengths stocked everywhere, mm
SCREW_LENGTHS_MM = (4, 5, 6, 8, 10, 12, 16, 20, 25, 30, 35, 40)
#: a nut trap is this much larger than its nut, across the flats and along the axis
NUT_TRAP_CLEARANCE_MM = 0.2


@dataclass(frozen=True)
class Mount:
    """The base link's bolt pattern: screws along x from the proximal face into nut traps.

    The nuts slide into their traps through slots that open on the ``slot_side``
    face (the y face away from the tendon channel).
    """

    screw: str
    screw_diameter_mm: float
    hole_diameter_mm: float
    hole_depth_mm: float  # from the proximal face
    nut_flats_mm: float  # the nut's own size (the trap is NUT_TRAP_CLEARANCE_MM larger)
    nut_height_mm: float
    nut_x_mm: float  # where the trap starts, from the proximal face
    positions_z_mm: tuple[float, ...]
    slot_side: int
    screw_length_mm: float  # to buy (ISO 4762)

    @property
    def trap_flats_mm(self) -> float:
        return self.nut_flats_mm + NUT_TRAP_CLEARANCE_MM

    @property
    def trap_height_mm(self) -> float:
        return self.nut_height_mm + NUT_TRAP_CLEARANCE_MM


# ---------------------------------------------------------------- play

def slot_rocking_rad(clearance_per_side_mm: float, thickness_mm: float, insertion_mm: float) -> float:
    """Largest tilt of a rigid plate (``thickness`` × ``insertion``) in a slot ``2 c`` wider.

    (A plate pinned nowhere: it may shift across the slot as it tilts.)

    The tilted plate spans ``a sin θ + t cos θ`` across the slot; it jams when
    that equals ``t + 2c``. Solved exactly: with ``ρ = sqrt(a² + t²)`` and
    ``φ = atan2(t, a)``, ``ρ sin(θ + φ) = t + 2c``. 0 for ``c <= 0`` (a zero or
    interference fit). About ``2c / a`` for small clearances: 0.3 mm in a 4 mm
    pocket rocks 0.075 rad (the issue's figure).
    """
    c, t, a = clearance_per_side_mm, thickness_mm, insertion_mm
    if c <= 0:
        return 0.0
    rho, phi = math.hypot(a, t), math.atan2(t, a)
    return float(math.asin(min(1.0, (t + 2 * c) / rho)) - phi)


def pin_tilt_rad(pins: PinHoles, tab_thickness_mm: float, wall_span_mm: float) -> float:
    """How far a pin lets the tab tilt about z: the tab on the pin, and the pin in the link's two walls.

    A pin of diameter ``d`` in a hole of diameter ``D`` and length ``L`` is, in
    the plane of the tilt, a ``d × L`` rectangle in a slot ``D`` wide: it tilts
    by :func:`slot_rocking_rad` of ``(D - d) / 2`` (about ``(D - d) / L``). The
    tab's hole is ``tab_thickness`` long (line to line: no tilt), the link's
    holes span ``wall_span`` (the link's height).
    """
    d = pins.pin_diameter_mm
    in_tab = slot_rocking_rad((pins.tab_diameter_mm - d) / 2, d, tab_thickness_mm)
    in_link = slot_rocking_rad((pins.diameter_mm - d) / 2, d, wall_span_mm)
    return float(in_tab + in_link)


def pocket_play_rad(clearance_per_side_mm: float, thickness_mm: float, insertion_mm: float,
                    pins: PinHoles | None = None, wall_span_mm: float = 0.0) -> float:
    """Angular play (about the bending axis) of one tab in one pocket: the pin-retained model.

    The tab rocks until the slot's thickness clearance jams it
    (:func:`slot_rocking_rad`) or, when pinned, until the pin does
    (:func:`pin_tilt_rad`), whichever comes first. A joint's play is the sum
    over its two pockets.
    """
    rocking = slot_rocking_rad(clearance_per_side_mm, thickness_mm, insertion_mm)
    if pins is None:
        return rocking
    return min(rocking, pin_tilt_rad(pins, thickness_mm, wall_span_mm))


def screw_length_mm(grip_mm: float) -> float:
    """The shortest stocked ISO 4762 length at least ``grip_mm``; ValueError when none is."""
    for length in SCREW_LENGTHS_MM:
        if length >= grip_mm - 1e-9:
            return float(length)
    raise ValueError(f"no stocked screw is {grip_mm:g} mm long")


def hexagon_mm(flats_mm: float) -> np.ndarray:
    """A hexagon with two flats at ``z = ±flats/2`` and corners on the y axis (y, z), counter-clockwise."""
    radius = flats_mm / math.sqrt(3)
    angles = np.radians(np.arange(6) * 60.0)
    return np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)



# ---------------------------------------------------------------- a link's features (duck-typed LinkShape)

#: a pin hole's teardrop flank (its apex must stay clear of a pocket's face: 45° keeps it r √2 away)
PIN_FLANK_DEG = 45.0


def pin_positions_mm(s) -> tuple[float, ...]:
    """x of each pocket's pin axis in a link (proximal pocket first)."""
    if s.pins is None:
        return ()
    inset = s.pins.inset_mm
    return (inset,) * s.has_proximal_pocket + (s.length_mm - inset,) * s.has_distal_pocket


def pin_apex_mm(s) -> tuple[float, float]:
    """How far a link's pin hole reaches from its axis toward +x and +z (a teardrop points up in print)."""
    r = s.pins.diameter_mm / 2
    tip = r * math.sqrt(2)
    return (r, tip) if s.printed_on_side else (tip, r)


def _pin_problems(s) -> list[str]:
    if s.pins is None:
        return []
    p, r = s.pins, s.pins.diameter_mm / 2
    reach_x, reach_z = pin_apex_mm(s)
    half_y, half_z = s.pocket_half_mm
    _, _, flank = channel_section(s)
    channel_z = channel_reach_z_mm(s.channel_diameter_mm / 2, s.chamfer_mm, s.layer_mm) if flank else \
        s.channel_diameter_mm / 2 + s.chamfer_mm
    checks = [
        (not 0 < p.pin_diameter_mm < p.diameter_mm + 1e-12,
         f"pins: the hole ({p.diameter_mm:g} mm) must be at least the pin's {p.pin_diameter_mm:g} mm"),
        (p.inset_mm - r <= 0, f"pins: inset_mm = {p.inset_mm:g} puts the hole through the pocket's face"),
        (s.has_distal_pocket and p.inset_mm - reach_x <= 0,
         f"pins: inset_mm = {p.inset_mm:g} puts the distal pocket's hole through the face"),
        (s.has_proximal_pocket and p.inset_mm + reach_x >= s.pocket_depth_mm,
         f"pins: inset_mm = {p.inset_mm:g} puts the hole past the pocket's bottom"),
        (p.offset_mm + r >= half_z, f"pins: offset_mm = {p.offset_mm:g} puts the hole past the pocket's side"),
        (p.offset_mm - r <= channel_z, f"pins: offset_mm = {p.offset_mm:g} puts the hole into the tendon channel"),
        (s.has_anchor and p.inset_mm + reach_x >= s.length_mm - s.anchor_depth_mm,
         "pins: the tip's pin hole reaches its anchor"),
        (s.mount is not None and s.mount.hole_depth_mm >= s.length_mm - p.inset_mm - reach_x,
         "pins: the base's distal pin hole reaches its screw holes"),
    ]
    return [message for bad, message in checks if bad]


def _mount_problems(s) -> list[str]:
    m = s.mount
    if m is None:
        return []
    corner = m.trap_flats_mm / math.sqrt(3)
    half_y, half_z = s.height_mm / 2, s.width_mm / 2
    h = s.tendon_offset_mm
    checks = [
        (m.slot_side not in (1, -1) or m.slot_side == s.entry_side,
         "mount: the nut slots must open on the face away from the tendon channel"),
        (m.hole_depth_mm <= m.nut_x_mm + m.trap_height_mm,
         "mount: the screw holes must reach through the nut traps"),
        (s.has_distal_pocket and m.hole_depth_mm >= s.length_mm - s.pocket_depth_mm,
         "mount: the screw holes reach the flexure pocket (a shorter screw or a longer base)"),
        (any(abs(z) + m.trap_flats_mm / 2 >= half_z for z in m.positions_z_mm),
         "mount: a nut trap breaks through the side of the base"),
        (any(math.hypot(h, z) <= corner + s.channel_diameter_mm / 2 + s.chamfer_mm + (s.exit_guide.growth_mm if s.exit_guide else 0.0)
             for z in m.positions_z_mm), "mount: a nut trap reaches the tendon channel"),
        (len(m.positions_z_mm) > 1 and min(np.diff(sorted(m.positions_z_mm))) <= m.trap_flats_mm,
         "mount: the nut traps overlap (a wider spacing)"),
        (m.hole_diameter_mm / 2 >= half_y, "mount: the screw holes are wider than the base"),
    ]
    return [message for bad, message in checks if bad]


def _label_problems(s) -> list[str]:
    from .text import label_box_mm, unknown_characters

    label = s.label
    if label is None:
        return []
    missing = unknown_characters(label.text)
    if missing or not label.text:
        return [f"label {label.text!r}: the shipped font has no {missing or 'text'!r}"]
    width, height = label_box_mm(label.text, label.em_mm, label.arrow_mm)
    cx, cy = label.centre_mm[0], label.centre_mm[1]
    inside = abs(cx - s.length_mm / 2) + width / 2 < s.length_mm / 2 and abs(cy) + height / 2 < s.height_mm / 2
    return [] if inside else [f"label {label.text!r} does not fit the link's side"]


def feature_problems(s) -> list[str]:
    """Every reason the link's assembly features cannot be built (messages)."""
    problems = []
    t_fit = s.thickness_fit_mm
    if not (math.isfinite(t_fit) and t_fit > -s.flexure_thickness_mm / 4):
        problems.append(f"thickness_clearance_mm = {t_fit:g} must exceed -flexure_thickness_mm/4")
    for name in ("depth_clearance_mm",):
        value = getattr(s, name)
        if value is not None and not (math.isfinite(value) and value >= 0):
            problems.append(f"{name} must be a finite number >= 0, got {value!r}")
    for name in ("bend_radius_mm", "layer_mm"):
        value = getattr(s, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            problems.append(f"{name} must be a finite number >= 0, got {value!r}")
    if problems:
        return problems
    if s.entry_side * s.tendon_offset_mm != s.exit_y_mm:
        try:
            channel_path_mm(s)
        except ValueError as error:
            problems.append(f"bend_radius_mm = {s.bend_radius_mm:g}: {error}")
    guide = s.exit_guide
    if guide is not None:
        if not (guide.radius_mm > 0 and 0 < guide.growth_mm <= guide.radius_mm):
            problems.append(f"exit_guide: needs 0 < growth_mm <= radius_mm, got {guide}")
        elif s.has_proximal_pocket:
            problems.append("exit_guide: only the base (no proximal pocket) has a rounded tendon exit")
        elif s.tendon_offset_mm + s.channel_diameter_mm / 2 + guide.growth_mm >= s.height_mm / 2:
            problems.append("exit_guide: the rounded exit breaks through the outer wall")
    return problems + _pin_problems(s) + _mount_problems(s) + _label_problems(s)


def link_feature_volume_mm3(s) -> float:
    """Volume the pin holes, screw holes, nut traps and rounded exit remove (labels excluded)."""
    volume = 0.0
    if s.pins is not None:
        r = s.pins.diameter_mm / 2
        r /= math.cos(math.pi / SEGMENTS)  # the holes circumscribe their circle (the builder's)
        volume += len(pin_positions_mm(s)) * section_area_mm2(r, 0.0, PIN_FLANK_DEG) * (
            s.height_mm - 2 * s.pocket_half_mm[0])
    m = s.mount
    if m is not None:
        hole = math.pi * (m.hole_diameter_mm / 2) ** 2
        hexagon = math.sqrt(3) / 2 * m.trap_flats_mm ** 2
        trap = m.trap_height_mm * (hexagon / 2 + m.trap_flats_mm * s.height_mm / 2)
        volume += len(m.positions_z_mm) * (hole * (m.hole_depth_mm - m.trap_height_mm) + trap)
    if s.exit_guide is not None:
        volume += trumpet_extra_mm3(s.channel_diameter_mm / 2, s.exit_guide.radius_mm, s.exit_guide.growth_mm)
    return volume

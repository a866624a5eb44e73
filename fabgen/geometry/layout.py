"""Where each assembly feature goes on each part, from the design's numbers (pure numpy).

Every rule that places a feature keeps the walls around it at least
``min_wall_mm`` (the ``wall.*`` checks of ``fabgen validate``). When the
design's numbers leave no place, the function raises
:class:`~fabgen.errors.DesignError` naming the ``assembly`` field to change,
before any mesh is made.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DesignError
from .channel import MIN_RUN_MM, SEGMENTS, s_curve
from .features import NUT_TRAP_CLEARANCE_MM, SCREWS, ExitGuide, Label, Mount, PinHoles, screw_length_mm
from .text import fit_em_mm

#: the base material between the mount face and a nut, which the screw clamps, mm
NUT_SEAT_MM = 3.0
#: how far a screw reaches past its nut, and the room left beyond its end, mm
SCREW_PAST_NUT_MM, SCREW_END_ROOM_MM = 1.0, 0.5
#: a label's margin to the edges of its face (or to a pin hole), mm
LABEL_MARGIN_MM = 0.3
#: below this em (mm) a label's digits are under 1.5 mm tall: too small to read on a part
MIN_LABEL_EM_MM = 2.0
#: a knot's counterbore is this much wider than the knot; a crimp's, than the sleeve (mm)
KNOT_ROOM_MM, CRIMP_ROOM_MM = 0.5, 0.2
#: a crimp's counterbore is this much deeper than the sleeve, mm
CRIMP_DEPTH_ROOM_MM = 0.5
#: what a counterbore keeps beyond checks.min_wall_mm, so the wall survives the STL's float32 round-off
WALL_MARGIN_MM = 0.1
#: what a pin hole's and a nut trap's walls keep beyond it (a tab leaves a pin little room: 4 mm holds
#: a 1.9 mm hole between walls of 0.8 mm with 0.13 mm to spare)
PIN_WALL_MARGIN_MM = 0.02


def pin_holes(pin_diameter_mm: float, clearance_mm: float, tab_mm: float, flexure_width_mm: float,
              channel_reach_mm: float, min_wall_mm: float) -> PinHoles:
    """The cross pin's holes: between the pocket's face and the tab's end, near the tab's edge.

    Along x the pin sits in the middle of where both walls hold: ``r √2 + wall``
    from the face (a link printed upright points its teardrop there) and
    ``r + wall`` from the tab's end (the tab's own, line-to-line hole). Across,
    it sits one hole diameter (or the wall, if thicker) in from the tab's edge,
    clear of the tendon channel (``channel_reach_mm`` from the mid-plane, in z)
    and leaving the middle of the tab for its label. Every wall keeps
    PIN_WALL_MARGIN_MM beyond ``min_wall_mm``; radii are the holes' facets'
    (they circumscribe their circles).
    """
    diameter = pin_diameter_mm + clearance_mm
    facets = math.cos(math.pi / SEGMENTS)
    r, r_tab = diameter / 2 / facets, pin_diameter_mm / 2 / facets
    wall = min_wall_mm + PIN_WALL_MARGIN_MM
    low, high = r * math.sqrt(2) + wall, tab_mm - r_tab - wall
    if low > high:
        raise DesignError("assembly.pin.diameter_mm", (
            f"a {diameter:g} mm pin hole needs a flexure tab of at least {low + r_tab + wall:.3g} mm "
            f"(module.flexure.tab_mm) to keep checks.min_wall_mm = {min_wall_mm:g} around it, got {tab_mm:g}"))
    offset = flexure_width_mm / 2 - r - max(wall, diameter)
    if offset - r - channel_reach_mm < wall:
        raise DesignError("assembly.pin.diameter_mm", (
            f"a {diameter:g} mm pin hole does not fit beside the tendon channel in a "
            f"{flexure_width_mm:g} mm wide flexure (module.flexure.width_mm)"))
    return PinHoles(pin_diameter_mm=pin_diameter_mm, diameter_mm=diameter, inset_mm=(low + high) / 2,
                    offset_mm=offset, tab_diameter_mm=pin_diameter_mm)


def _label_em(text: str, width_mm: float, height_mm: float, arrow_mm: float, where: str) -> float:
    em = fit_em_mm(text, width_mm, height_mm, arrow_mm)
    if em < MIN_LABEL_EM_MM:
        raise DesignError("assembly.labels.enabled", (
            f"the label {text!r} does not fit {where} legibly ({width_mm:.3g} × {height_mm:.3g} mm "
            f"with strokes of 0.8 mm); give a larger part or labels: {{enabled: false}}"))
    return em


def infill_text(infill_pct: float) -> str:
    """A flexure's infill as its label says it, to 0.1 %: ``35%``, ``35.5%``.

    A label tells the flexures apart (with the joint number); the exact value
    is the plate's and the manifest's. A step of 0.00001 % would otherwise
    print ``35.46291%``, which no 4 mm tab holds legibly.
    """
    return f"{round(infill_pct, 1):g}%"


def flexure_labels(joint: int, infill_pct: float, length_mm: float, tab_mm: float, thickness_mm: float,
                   width_mm: float, pins: PinHoles | None, depth_mm: float) -> tuple[Label, Label]:
    """The joint number on the proximal tab, the infill on the distal one, both reading across the tab.

    Each label's top faces the free length; it sits between the tab's pin
    holes, on the +y face.
    """
    m = LABEL_MARGIN_MM
    across = 2 * (pins.offset_mm - pins.diameter_mm / 2 - m) if pins is not None else width_mm - 2 * m
    along = tab_mm - 2 * m
    y = thickness_mm / 2
    texts = (str(joint), infill_text(infill_pct))
    em = min(_label_em(t, across, along, 0.0, f"a {tab_mm:g} mm flexure tab") for t in texts)
    proximal = Label(texts[0], (tab_mm / 2, y, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), em, depth_mm)
    distal = Label(texts[1], (tab_mm * 1.5 + length_mm, y, 0.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0), em,
                   depth_mm)
    return proximal, distal


def link_label(index: int, length_mm: float, height_mm: float, width_mm: float, depth_mm: float) -> Label:
    """The link's index over a proximal-to-distal arrow, on its +z face."""
    arrow = 0.6 * length_mm
    em = _label_em(str(index), length_mm - 2 * LABEL_MARGIN_MM - 1.0, height_mm - 2 * LABEL_MARGIN_MM - 2.0,
                   arrow, f"a {length_mm:g} × {height_mm:g} mm link side")
    return Label(str(index), (length_mm / 2, 0.0, width_mm / 2), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), em,
                 depth_mm, arrow_mm=arrow)


def base_mount(screw: str, count: int, spacing_mm: float | None, plate_mm: float, length_mm: float,
               height_mm: float, width_mm: float, pocket_depth_mm: float, channel_side: int,
               tendon_offset_mm: float, channel_radius_mm: float, side_room_mm: float,
               pin_reach_x_mm: float, min_wall_mm: float) -> Mount:
    """Screws along x from the base's proximal face into nut traps, the slots away from the tendon.

    ``side_room_mm``: what the base's sides give up (a label's depth);
    ``pin_reach_x_mm``: how far from the distal face the base's pin hole reaches.
    """
    size = SCREWS[screw]
    flats = size.nut_flats_mm + NUT_TRAP_CLEARANCE_MM
    z_max = width_mm / 2 - side_room_mm - min_wall_mm - PIN_WALL_MARGIN_MM - flats / 2
    if spacing_mm is None:
        spacing_mm = math.floor(2 * z_max / 0.5) * 0.5 if count > 1 else 0.0
    positions = (-spacing_mm / 2, spacing_mm / 2) if count > 1 else (0.0,)
    length = screw_length_mm(plate_mm + NUT_SEAT_MM + size.nut_height_mm + SCREW_PAST_NUT_MM)
    depth = length - plate_mm + SCREW_END_ROOM_MM
    corner = flats / math.sqrt(3)
    problems = [
        (count > 1 and spacing_mm / 2 > z_max + 1e-9, "assembly.mount.spacing_mm",
         f"puts the nut traps through the base's sides: at most {2 * z_max:.3g} mm, got {spacing_mm:g}"),
        (count > 1 and spacing_mm < flats + min_wall_mm, "assembly.mount.spacing_mm",
         f"puts the nut traps into each other: at least {flats + min_wall_mm:.3g} mm, got {spacing_mm:g}"),
        (depth + min_wall_mm + PIN_WALL_MARGIN_MM > min(length_mm - pocket_depth_mm, length_mm - pin_reach_x_mm),
         "assembly.mount.screw",
         f"an {screw} × {length:g} screw through a {plate_mm:g} mm plate reaches {depth:.3g} mm into the "
         f"base, past its flexure pocket or pin (module.link.length_mm = {length_mm:g})"),
        (tendon_offset_mm - corner - channel_radius_mm < min_wall_mm + PIN_WALL_MARGIN_MM, "assembly.mount.screw",
         f"an {screw} nut trap leaves less than {min_wall_mm:g} mm to the tendon channel"),
        (size.clearance_hole_mm / 2 + min_wall_mm > height_mm / 2, "assembly.mount.screw",
         f"an {screw} screw hole does not fit a {height_mm:g} mm tall base"),
    ]
    for bad, field, reason in problems:
        if bad:
            raise DesignError(field, reason)
    return Mount(screw=screw, screw_diameter_mm=size.diameter_mm, hole_diameter_mm=size.clearance_hole_mm,
                 hole_depth_mm=depth, nut_flats_mm=size.nut_flats_mm, nut_height_mm=size.nut_height_mm,
                 nut_x_mm=NUT_SEAT_MM, positions_z_mm=positions, slot_side=-channel_side,
                 screw_length_mm=length)


def exit_guide(radius_mm: float, height_mm: float, tendon_offset_mm: float, channel_radius_mm: float,
               min_wall_mm: float) -> ExitGuide | None:
    """The base's rounded exit: as wide as the outer wall allows (it keeps ``min_wall_mm``).

    None (the plain chamfer stays) when the wall leaves under 0.05 mm to round.
    """
    growth = min(radius_mm, height_mm / 2 - tendon_offset_mm - channel_radius_mm - min_wall_mm)
    return ExitGuide(radius_mm, growth) if growth >= 0.05 else None


def termination(knot: bool, size_mm: float, length_mm: float, link_length_mm: float, height_mm: float,
                width_mm: float, tendon_offset_mm: float, pocket_depth_mm: float, bend_radius_mm: float,
                channel_diameter_mm: float, tendon_diameter_mm: float, layer_mm: float,
                min_wall_mm: float) -> tuple[float, float, float, float]:
    """The tip's counterbore (diameter, depth), the offset its channel leaves at and the jog's radius.

    A knot's counterbore is the knot plus KNOT_ROOM_MM across and the knot deep;
    a crimp's is the sleeve plus CRIMP_ROOM_MM, CRIMP_DEPTH_ROOM_MM deeper than
    it. When it does not fit at the tendon's offset with ``min_wall_mm``
    outside it, the tip's channel jogs toward the mid-plane to where it does:
    an S as gentle as the tip allows (its radius at least ``bend_radius_mm``),
    since the tip prints upright and a channel tilted by φ loses ``h sin φ`` of
    its bore to the layers (:func:`fabgen.geometry.bore.tilted_bore_mm`).
    """
    from .bore import BORE_MARGIN_MM, tilted_bore_mm

    field = "assembly.tip.knot_diameter_mm" if knot else "assembly.tip.crimp_diameter_mm"
    diameter = size_mm + (KNOT_ROOM_MM if knot else CRIMP_ROOM_MM)
    depth = size_mm if knot else length_mm + CRIMP_DEPTH_ROOM_MM
    r = diameter / 2
    offset = min(tendon_offset_mm, height_mm / 2 - min_wall_mm - WALL_MARGIN_MM - r)
    if offset < 0 or r + min_wall_mm > width_mm / 2:
        raise DesignError(field, f"a {diameter:g} mm counterbore does not fit the tip "
                                 f"({height_mm:g} × {width_mm:g} mm) with {min_wall_mm:g} mm walls")
    if diameter <= channel_diameter_mm:
        raise DesignError(field, f"a {diameter:g} mm counterbore is no wider than the {channel_diameter_mm:g} mm "
                                 "channel: the termination would pull into it")
    if depth >= link_length_mm - pocket_depth_mm - min_wall_mm:
        where = "assembly.tip.knot_diameter_mm" if knot else "assembly.tip.crimp_length_mm"
        raise DesignError(where, f"a {depth:g} mm deep counterbore leaves the tip no room past its pocket")
    if offset == tendon_offset_mm:
        return diameter, depth, offset, bend_radius_mm
    jog = (pocket_depth_mm, link_length_mm - depth, tendon_offset_mm, offset)

    def fits(radius: float) -> bool:
        try:
            s_curve(*jog, radius, None, MIN_RUN_MM)
        except ValueError:
            return False
        return True

    if not fits(bend_radius_mm):
        raise DesignError("assembly.channel.min_bend_radius_mm",
                          f"the tip's channel cannot jog {tendon_offset_mm - offset:.3g} mm to its counterbore "
                          f"in {jog[1] - jog[0]:.3g} mm at a radius of {bend_radius_mm:g} mm")
    low, high = bend_radius_mm, 1000.0  # the gentlest: the largest radius that still fits
    for _ in range(40):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if fits(middle) else (low, middle)
    # 2 % inside that limit, to 0.01 mm: the manifest's rounded figure must still fit
    low = max(bend_radius_mm, math.floor(0.98 * low * 100) / 100)
    steps = np.diff(s_curve(*jog, low, None, MIN_RUN_MM).points_mm, axis=0)
    tilt = float(np.max(np.abs(np.arctan2(steps[:, 1], steps[:, 0]))))
    bore = tilted_bore_mm(channel_diameter_mm, tilt, layer_mm)
    if bore < tendon_diameter_mm + BORE_MARGIN_MM:
        raise DesignError(field, (
            f"a {diameter:g} mm counterbore sits so near the mid-plane that the tip's channel jogs "
            f"{math.degrees(tilt):.0f}° off the print's vertical to reach it; its layers would leave a "
            f"{bore:.3f} mm bore, under the {tendon_diameter_mm:g} mm tendon and its {BORE_MARGIN_MM:g} mm margin"))
    return diameter, depth, offset, low

"""Checks that the parts go together: pins line up and pass, labels read right, the bore stays clear
as printed, the mount takes its screws and nuts, the tip holds its termination.

Each measures the meshes read back from disk, with the shape records saying
where a feature was meant to be.

- ``tendon.path`` (link): the clear bore along the tendon's route **as
  printed**: the part is rebuilt from its print's layers (in its print
  orientation, :func:`fabgen.geometry.bore.layer_sections`) and a round tendon of
  the tendon's diameter plus :data:`fabgen.geometry.bore.BORE_MARGIN_MM` must pass.
- ``fit.pin`` (joint, coupon): with the flexure's tab where the assembly puts
  it, a pin of the stated diameter passes the link's holes and the tab's; the
  tab's hole is where the link's is (the offset of their centres is reported).
- ``wall.pin`` (link, flexure): the wall around each pin hole.
- ``label.text``, ``label.deboss`` (parts with labels): the label says what the
  manifest says the part is, and the face's deboss is that label's outline.
- ``mount.screws``, ``mount.nuts``, ``wall.mount`` (base), ``tip.termination`` (tip).
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np

from .model import CONTACT_VOLUME_MM3, FIT_TOLERANCE_MM, FingerPart, mm_text

#: the labels' deboss may differ from the label's outline by this share of its area
LABEL_TOLERANCE_FRAC = 0.05
#: the tendon's route is extended this far past the faces it opens on, mm
ROUTE_PAST_FACE_MM = 1.0
#: the layer height a part whose shape records none is judged at (fabgen's ABS profile), mm
DEFAULT_LAYER_MM = 0.2


# ---------------------------------------------------------------- the bore as printed

def _extended_route(part: FingerPart) -> np.ndarray:
    route = np.array(part.record.tendon_route_mm, dtype=float)
    route[0, 0] -= ROUTE_PAST_FACE_MM
    if not part.shape.has_anchor:
        route[-1, 0] += ROUTE_PAST_FACE_MM
    return route


def bore_check(part: FingerPart, tendon_diameter_mm: float) -> tuple:
    """``tendon.path``: the clear bore along the route of the part rebuilt from its print's layers."""
    from ..geometry.bore import BORE_MARGIN_MM, clear_bore_mm, layer_sections, route_in_print, route_region

    s = part.shape
    layer = s.layer_mm or DEFAULT_LAYER_MM
    to_print = np.array(part.record.print_transform)
    route = route_in_print(_extended_route(part), to_print)
    largest = s.channel_diameter_mm + 0.2
    layers = layer_sections(part.solid, to_print, layer, route_region(route, largest + 1.0))
    bore = clear_bore_mm(layers, route, largest)
    required = tendon_diameter_mm + BORE_MARGIN_MM
    return ("tendon.path", bore >= required,
            f"printed in {layer:g} mm layers ({part.record.print_orientation}), the bore along the route is "
            f"{bore:.3f} mm clear",
            f">= {tendon_diameter_mm:g} + {BORE_MARGIN_MM:g} mm (the tendon and a margin)",
            {"clear_bore_mm": bore, "required_mm": required})


# ---------------------------------------------------------------- pins

def _hole_centre(part: FingerPart, x: float, y: float, z: float, apex: str = "") -> tuple[float, float, float]:
    """Offset (x, z) of a hole's centre from (x, z), and its clear diameter, by rays in the x-z plane.

    ``apex``: the axis (``"x"`` or ``"z"``) a teardrop hole points along (+):
    along it only the round side (-) measures the centre, from the radius the
    other axis gives.
    """
    from ..geometry.measure import free_distances_mm

    px, nx, pz, nz = free_distances_mm(part.vertices, part.faces, (x, y, z),
                                       ((1, 0, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -1)))
    if apex == "x":
        radius = (pz + nz) / 2
        return radius - nx, (pz - nz) / 2, pz + nz
    if apex == "z":
        radius = (px + nx) / 2
        return (px - nx) / 2, radius - nz, px + nx
    return (px - nx) / 2, (pz - nz) / 2, min(px + nx, pz + nz)


def _placed(flexure: FingerPart, shift_x: float):
    from ..geometry.measure import moved, planar_pose

    return moved(flexure.solid, planar_pose(shift_x, 0.0, 0.0))


def pin_fit_check(flexure: FingerPart, links: tuple[FingerPart, ...], pockets: tuple[str, ...]) -> tuple:
    """``fit.pin``: at each pocket (``"distal"`` of its link, or ``"proximal"``), a pin passes link and tab."""
    from ..geometry import probes
    from ..geometry.measure import overlap_volume_mm3

    f = flexure.shape
    worst_cut, worst_offset, clear, rows = 0.0, 0.0, math.inf, []
    for link, pocket in zip(links, pockets):
        s = link.shape
        pins = s.pins
        # the tab's end of the free length sits at the pocket's face
        shift = s.length_mm - f.tab_mm if pocket == "distal" else -(f.tab_mm + f.length_mm)
        x = s.length_mm - pins.inset_mm if pocket == "distal" else pins.inset_mm
        # a pin of the stated diameter, to the meshes' tolerance (the tab's hole is line to line with it)
        pin = probes.pin(pins.pin_diameter_mm - 2 * FIT_TOLERANCE_MM, x, pins.offset_mm, s.height_mm)
        cut_link = overlap_volume_mm3(link.solid, pin)
        cut_tab = overlap_volume_mm3(_placed(flexure, shift), pin)
        wall_y = (s.pocket_half_mm[0] + s.height_mm / 2) / 2
        dx_l, dz_l, clear_l = _hole_centre(link, x, wall_y, pins.offset_mm, "z" if s.printed_on_side else "x")
        dx_t, dz_t, clear_t = _hole_centre(flexure, x - shift, 0.0, pins.offset_mm)
        offset = math.hypot(dx_t - dx_l, dz_t - dz_l)
        worst_cut, worst_offset = max(worst_cut, cut_link, cut_tab), max(worst_offset, offset)
        clear = min(clear, clear_l, clear_t)
        rows.append(f"{link.stem} {pocket}: holes {offset:.3f} mm apart, pin cuts {cut_link:.3g}/{cut_tab:.3g} mm³")
    return ("fit.pin", worst_cut <= CONTACT_VOLUME_MM3,
            "; ".join(rows),
            f"a {pins.pin_diameter_mm:g} mm pin passes link and tab (<= {CONTACT_VOLUME_MM3:g} mm³ cut)",
            {"worst_cut_mm3": worst_cut, "worst_offset_mm": worst_offset, "narrowest_hole_mm": clear})


def _walls(part: FingerPart, points, directions) -> float:
    from ..geometry.measure import walls_along_mm

    starts = np.repeat(np.asarray(points, dtype=float), len(directions), axis=0)
    ways = np.tile(np.asarray(directions, dtype=float), (len(points), 1))
    return float(np.min(walls_along_mm(part.vertices, part.faces, starts, ways)))


_IN_PLANE_XZ = ((1, 0, 1e-3), (-1, 0, 1e-3), (1e-3, 0, 1), (1e-3, 0, -1))


def pin_wall_check(part: FingerPart, min_wall_mm: float) -> Iterator[tuple]:
    """``wall.pin``: the walls around each pin hole (a link's in both walls, a flexure's in the tab)."""
    from ..geometry.features import pin_positions_mm
    from ..geometry.shapes import FlexureShape

    s = part.shape
    if s.pins is None:
        return
    p = s.pins
    if isinstance(s, FlexureShape):
        xs = (s.tab_mm - p.inset_mm, s.tab_mm + s.length_mm + p.inset_mm)
        points = [(x, 0.0, z) for x in xs for z in (-p.offset_mm, p.offset_mm)]
    else:
        wall_y = (s.pocket_half_mm[0] + s.height_mm / 2) / 2
        points = [(x, y, p.offset_mm) for x in pin_positions_mm(s) for y in (-wall_y, wall_y)]
    wall = _walls(part, points, _IN_PLANE_XZ)
    yield ("wall.pin", wall >= min_wall_mm, mm_text(wall), f">= {min_wall_mm:g} mm", {"wall_mm": wall})


# ---------------------------------------------------------------- labels

def label_checks(part: FingerPart, expected_texts: tuple[str, ...]) -> Iterator[tuple]:
    """``label.text`` and ``label.deboss`` of a part whose shape carries labels."""
    from ..geometry.shapes import FlexureShape

    s = part.shape
    labels = tuple(s.labels) if isinstance(s, FlexureShape) else ((s.label,) if s.label is not None else ())
    if not labels and not expected_texts:
        return
    texts = tuple(label.text for label in labels)
    yield ("label.text", texts == expected_texts, f"reads {', '.join(texts) or 'nothing'}",
           f"{', '.join(expected_texts)} (the manifest's joint, infill or link index)", {})
    from ..geometry.probes import deboss_error_frac

    worst = max((deboss_error_frac(part.solid, label) for label in labels), default=1.0)
    yield ("label.deboss", worst <= LABEL_TOLERANCE_FRAC,
           f"the deboss differs from the label's outline by {100 * worst:.1f} % of its area",
           f"<= {100 * LABEL_TOLERANCE_FRAC:g} % (each label cut {labels[0].depth_mm if labels else 0:g} mm deep)",
           {"worst_difference_frac": worst})


# ---------------------------------------------------------------- mount and termination

def mount_checks(part: FingerPart, min_wall_mm: float) -> Iterator[tuple]:
    """The base's screws pass, its nuts go into their traps, and the walls around them hold."""
    from ..geometry import probes
    from ..geometry.measure import overlap_volume_mm3

    m = part.shape.mount
    if m is None:
        return
    screws = nuts = 0.0
    travel = m.slot_side * (part.shape.height_mm / 2 + 1.0)
    for z in m.positions_z_mm:
        screw = probes.along_x(m.screw_diameter_mm, -1.0, m.hole_depth_mm - 0.05, 0.0, z)
        screws = max(screws, overlap_volume_mm3(part.solid, screw))
        nut = probes.sliding_nut(m.nut_flats_mm, m.nut_height_mm, m.nut_x_mm + 0.1, z, travel)
        nuts = max(nuts, overlap_volume_mm3(part.solid, nut))
    yield ("mount.screws", screws <= CONTACT_VOLUME_MM3,
           f"an {m.screw} screw in each hole cuts {screws:.3g} mm³",
           f"<= {CONTACT_VOLUME_MM3:g} mm³", {"cut_mm3": screws})
    yield ("mount.nuts", nuts <= CONTACT_VOLUME_MM3,
           f"an {m.screw} nut slid into each trap cuts {nuts:.3g} mm³",
           f"<= {CONTACT_VOLUME_MM3:g} mm³", {"cut_mm3": nuts})
    points = [(m.nut_x_mm / 2, 0.0, z) for z in m.positions_z_mm]
    points += [(m.nut_x_mm + m.trap_height_mm / 2, 0.0, z) for z in m.positions_z_mm]
    wall = _walls(part, points, ((0, 1, 1e-3), (0, -1, 1e-3), (1e-3, 0, 1), (1e-3, 0, -1), (-1, 1e-3, 1e-3)))
    yield ("wall.mount", wall >= min_wall_mm, mm_text(wall), f">= {min_wall_mm:g} mm", {"wall_mm": wall})


def termination_check(part: FingerPart, termination: str, size_mm: float, depth_mm: float) -> tuple:
    """``tip.termination``: the knot (or the crimp's sleeve) seats in the counterbore on the distal face."""
    from ..geometry import probes
    from ..geometry.measure import overlap_volume_mm3

    s = part.shape
    plug = probes.along_x(size_mm, s.length_mm - depth_mm + 0.05, s.length_mm + 1.0, s.exit_y_mm, 0.0)
    cut = overlap_volume_mm3(part.solid, plug)
    return ("tip.termination", cut <= CONTACT_VOLUME_MM3,
            f"a {size_mm:g} mm {termination} seated {depth_mm:g} mm deep cuts {cut:.3g} mm³",
            f"<= {CONTACT_VOLUME_MM3:g} mm³", {"cut_mm3": cut})


# ---------------------------------------------------------------- per part, per joint

def expected_label_texts(part: FingerPart, manifest) -> tuple[str, ...]:
    """What a part's labels must say: a flexure its joint and infill, a link its index (when labelled)."""
    from ..enums import PartRole
    from ..geometry.layout import infill_text
    from ..geometry.shapes import FlexureShape

    s, record = part.shape, part.record
    if record.role is PartRole.COUPON or not (s.labels if isinstance(s, FlexureShape) else s.label):
        return ()
    if record.role is PartRole.FLEXURE:
        joint = manifest.joints[record.module - 1]
        return (str(record.module), infill_text(joint.infill_pct))
    return (str(record.module),)


def part_checks(part: FingerPart, manifest) -> Iterator[tuple]:
    """Every assembly check of one part: pin walls, labels, the base's mount, the tip's termination."""
    from ..enums import PartRole, Termination
    from ..geometry.layout import CRIMP_DEPTH_ROOM_MM, CRIMP_ROOM_MM, KNOT_ROOM_MM

    wall = manifest.checks.min_wall_mm
    yield from pin_wall_check(part, wall)
    yield from label_checks(part, expected_label_texts(part, manifest))
    if part.record.role is PartRole.BASE:
        yield from mount_checks(part, wall)
    if part.record.role is PartRole.TIP:
        s = part.shape
        if manifest.tendon.termination is Termination.KNOT:
            yield termination_check(part, "knot", s.anchor_diameter_mm - KNOT_ROOM_MM, s.anchor_depth_mm)
        else:
            yield termination_check(part, "crimp sleeve", s.anchor_diameter_mm - CRIMP_ROOM_MM,
                                    s.anchor_depth_mm - CRIMP_DEPTH_ROOM_MM)


def coupon_checks(block: FingerPart, tab: FingerPart) -> Iterator[tuple]:
    """The fit-test pair: the tab's fit in the block's pocket, and the pin through both."""
    from .joints import fit_check

    yield fit_check(tab, (block,))
    if block.shape.pins is not None:
        yield pin_fit_check(tab, (block,), ("proximal",))

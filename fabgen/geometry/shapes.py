"""The shapes of a finger's printed parts: frozen records, their checks and their exact measures.

Pure (numpy only, no manifold3d): the manifest reads these records back, so
they import cheaply. :mod:`fabgen.geometry.parts` builds the meshes.

Every part lives in its own local frame (mm): x along the finger (proximal ->
distal), y the bending direction (the straight tendon side is +y), z across
the width. The flexure mid-plane is y = 0, centred on z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np

from fabgen.enums import ChannelKind
from fabgen.errors import GeometryError
from fabgen.geometry.channel import (SEGMENTS, chamfer_extra_mm3, channel_fits, channel_path_mm, channel_section,
                                     polyline_length_mm, polyline_turning_rad, section_area_mm2)
from fabgen.geometry.features import ExitGuide, Label, Mount, PinHoles, feature_problems, link_feature_volume_mm3


#: facets per circle of every round cutter (:mod:`fabgen.geometry.parts` builds with it; the
#: channel's :data:`fabgen.geometry.channel.SEGMENTS`); fixed so that output is deterministic
CIRCULAR_SEGMENTS = SEGMENTS
#: how much wider than the tendon the printed bore must stay clear. A braided 1 mm line varies by
#: about ±5 % (0.05 mm), and on a tuned FDM printer a perimeter's outer edge lands within about
#: 0.05 mm of its sliced contour on each side (0.1 mm on a diameter): 0.15 mm in all. The kinked
#: channel printed upright (1.11 mm clear for a 1 mm line, field facts) fails it; the smooth,
#: layer-stretched teardrop passes with its design clearance to spare.
BORE_MARGIN_MM = 0.15
#: spacing of the route's samples in :func:`fabgen.geometry.bore.clear_bore_mm` (its figure is this much on the safe side)
BORE_SPACING_MM = 0.02
#: the largest ball inside manifold3d's geodesic sphere of :data:`CIRCULAR_SEGMENTS` facets, per unit
#: of its radius (its vertices lie on the sphere); tests/test_geometry.py measures it
GEODESIC_INRADIUS = 0.98686


def channel_bore_radius_mm(channel_diameter_mm: float, kind: ChannelKind) -> float:
    """Radius of the largest round tendon that passes a channel's faceted bore without touching it.

    A straight channel is a cylinder of :data:`CIRCULAR_SEGMENTS` flat sides on
    the circle of ``channel_diameter_mm``: its flats lie ``r cos(pi/N)`` from the
    axis. A crossing channel is a tube of geodesic spheres (hulled in pairs),
    whose facets come to ``r`` x :data:`GEODESIC_INRADIUS`. The ``tendon.path``
    check of ``fabgen validate`` passes a tendon's tube through exactly this bore.
    """
    r = channel_diameter_mm / 2
    if ChannelKind(kind) is ChannelKind.STRAIGHT:
        return r * math.cos(math.pi / CIRCULAR_SEGMENTS)
    return r * GEODESIC_INRADIUS


@dataclass(frozen=True)
class FlexureShape:
    """A TPU flexure plate: x in [0, l + 2 tab], y in [-t/2, t/2], z in [-w/2, w/2].

    Attributes:
        length_mm: Free bending length l.
        tab_mm: Length of each end that sits in a link pocket.
        thickness_mm: Plate thickness t (along y).
        width_mm: Plate width w (along z).
        pins: The cross-pin holes through each tab (at both ±z, so either face may be up).
        labels: Text debossed on the tabs (the joint number, the infill).
    """

    length_mm: float
    tab_mm: float
    thickness_mm: float
    width_mm: float
    pins: PinHoles | None = None
    labels: tuple[Label, ...] = ()

    def __post_init__(self) -> None:
        _require_positive(self, ("length_mm", "tab_mm", "thickness_mm", "width_mm"))

    @property
    def total_length_mm(self) -> float:
        """Length of the plate including both tabs."""
        return self.length_mm + 2 * self.tab_mm


@dataclass(frozen=True)
class LinkShape:
    """An ABS link: a block with flexure pockets, a tendon channel and optionally a tendon anchor.

    The body is x in [0, L], y in [-H/2, H/2], z in [-W/2, W/2]. The tendon
    channel enters the proximal face at y = entry_side * h and leaves the
    distal face (or ends in the anchor pocket) at y = exit_side * h, z = 0.
    Invalid combinations raise GeometryError naming the parameter.

    Attributes:
        length_mm: Body length L (along x).
        height_mm: Body height H (along y).
        width_mm: Body width W (along z).
        flexure_thickness_mm: Thickness t of the flexures held in the pockets.
        flexure_width_mm: Width w of those flexures.
        tab_mm: Flexure tab length; pockets are tab + clearance deep.
        pocket_clearance_mm: Clearance c added to every pocket size.
        tendon_offset_mm: Distance h from the flexure mid-plane to the channel axis.
        channel_diameter_mm: Channel diameter d (tendon diameter plus clearance).
        chamfer_mm: Depth (and radial size) of the 45 degree chamfer at each channel mouth; 0 for none.
        entry_side: +1 or -1, side of the channel at the proximal face.
        exit_side: +1 or -1, side of the channel at the distal face or anchor.
        has_proximal_pocket: Pocket on the proximal face (False for the base link).
        has_distal_pocket: Pocket on the distal face (False for the tip link).
        has_anchor: The channel ends in an anchor pocket opened on the distal face (tip link).
        anchor_diameter_mm: Anchor pocket diameter.
        anchor_depth_mm: Anchor pocket depth.
        thickness_clearance_mm: Pocket clearance per side across the flexure's thickness
            (y; may be negative, an interference fit); None: ``pocket_clearance_mm``.
        depth_clearance_mm: Pocket depth beyond the tab (x); None: ``pocket_clearance_mm``.
            ``pocket_clearance_mm`` is then the clearance per side across the width (z).
        bend_radius_mm: A crossing channel (and the tip's jog to its anchor) is a smooth
            S of arcs of this radius; 0: straight runs joined by a kinked diagonal.
        printed_on_side: Printed lying on its -z face (local z up; a crossing channel
            then runs level, with a teardrop section); else upright on its proximal face.
        layer_mm: The print's layer height, which a level channel's section allows for.
        exit_offset_mm: The tip's channel offset at its anchor (None: ``tendon_offset_mm``).
        pins: A cross-pin hole through both walls of each pocket.
        label: Text (and an arrow) debossed on the +z face.
        mount: The base's bolt pattern and nut traps.
        exit_guide: The base's rounded tendon exit on its proximal face (None: a chamfer).
    """

    length_mm: float
    height_mm: float
    width_mm: float
    flexure_thickness_mm: float
    flexure_width_mm: float
    tab_mm: float
    pocket_clearance_mm: float
    tendon_offset_mm: float
    channel_diameter_mm: float
    chamfer_mm: float
    entry_side: int
    exit_side: int
    has_proximal_pocket: bool
    has_distal_pocket: bool
    has_anchor: bool = False
    anchor_diameter_mm: float = 3.0
    anchor_depth_mm: float = 3.0
    thickness_clearance_mm: float | None = None
    depth_clearance_mm: float | None = None
    bend_radius_mm: float = 0.0
    printed_on_side: bool = False
    layer_mm: float = 0.0
    exit_offset_mm: float | None = None
    pins: PinHoles | None = None
    label: Label | None = None
    mount: Mount | None = None
    exit_guide: ExitGuide | None = None

    def __post_init__(self) -> None:
        problems = link_problems(self)
        if problems:
            raise GeometryError("invalid LinkShape: " + "; ".join(p.message for p in problems))

    @classmethod
    def problems_of(cls, **values) -> tuple[LinkProblem, ...]:
        """Every problem of the link these fields would make, without raising (for a design stage)."""
        shape = object.__new__(cls)
        for f in fields(cls):
            object.__setattr__(shape, f.name, values.get(f.name, f.default))
        return tuple(link_problems(shape))

    @property
    def channel_kind(self) -> ChannelKind:
        """``STRAIGHT`` when the tendon stays on one side, ``CROSSING`` when it crosses the mid-plane."""
        return ChannelKind.STRAIGHT if self.entry_side == self.exit_side else ChannelKind.CROSSING

    @property
    def thickness_fit_mm(self) -> float:
        """Pocket clearance per side across the flexure's thickness (y)."""
        return self.pocket_clearance_mm if self.thickness_clearance_mm is None else self.thickness_clearance_mm

    @property
    def depth_fit_mm(self) -> float:
        """How much deeper a pocket is than the tab (x)."""
        return self.pocket_clearance_mm if self.depth_clearance_mm is None else self.depth_clearance_mm

    @property
    def pocket_depth_mm(self) -> float:
        """Depth a = tab + depth clearance of a pocket; also the straight run of a kinked channel."""
        return self.tab_mm + self.depth_fit_mm

    @property
    def pocket_half_mm(self) -> tuple[float, float]:
        """Half the pocket's size across the thickness (y) and the width (z)."""
        return (self.flexure_thickness_mm / 2 + self.thickness_fit_mm,
                self.flexure_width_mm / 2 + self.pocket_clearance_mm)

    @property
    def exit_y_mm(self) -> float:
        """y of the channel where it leaves the link (the distal face, or the tip's anchor)."""
        offset = self.tendon_offset_mm if self.exit_offset_mm is None else self.exit_offset_mm
        return self.exit_side * offset

    @property
    def pocket_count(self) -> int:
        """Number of flexure pockets (0, 1 or 2)."""
        return int(self.has_proximal_pocket) + int(self.has_distal_pocket)

    @property
    def channel_end_x_mm(self) -> float:
        """Where the channel leaves the body: the distal face, or the anchor pocket bottom."""
        return self.length_mm - (self.anchor_depth_mm if self.has_anchor else 0.0)


# ---------------------------------------------------------------- validation


@dataclass(frozen=True)
class LinkProblem:
    """One reason a link cannot be built: the message, and the parameters that can fix it.

    ``parameters`` are :class:`LinkShape` field names, the one to change first
    first (a design stage maps them to its own fields and searches the value
    that works); empty for a combination no design can ask for.
    """

    message: str
    parameters: tuple[str, ...] = ()


def _positive_problems(shape: object, names: tuple[str, ...],
                       allow_zero: tuple[str, ...] = ()) -> list[LinkProblem]:
    """A problem for every named field that is not finite and > 0 (>= 0 for allow_zero)."""
    problems = []
    for name in names + allow_zero:
        value = getattr(shape, name)
        ok = (isinstance(value, (int, float)) and math.isfinite(value)
              and (value >= 0 if name in allow_zero else value > 0))
        if not ok:
            bound = ">= 0" if name in allow_zero else "> 0"
            problems.append(LinkProblem(
                f"{type(shape).__name__}.{name} must be a finite number {bound}, got {value!r}", (name,)))
    return problems


def _require_positive(shape: object, names: tuple[str, ...], allow_zero: tuple[str, ...] = ()) -> None:
    """Raise GeometryError unless every named field is finite and > 0 (>= 0 for allow_zero)."""
    problems = _positive_problems(shape, names, allow_zero)
    if problems:
        raise GeometryError(problems[0].message)


def _point_segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance in the plane from point p to the segment a-b."""
    pa, ba = np.subtract(p, a), np.subtract(b, a)
    s = float(np.clip(np.dot(pa, ba) / np.dot(ba, ba), 0.0, 1.0))
    return float(np.linalg.norm(pa - s * ba))


def _path_pocket_clearance(s: LinkShape) -> float:
    """Smallest distance from a changing channel's axis to a pocket's inner corners."""
    a, half = s.pocket_depth_mm, s.pocket_half_mm[0]
    corners = [(a, y) for y in (-half, half)] * s.has_proximal_pocket
    corners += [(s.length_mm - a, y) for y in (-half, half)] * s.has_distal_pocket
    path = channel_path_mm(s)
    return min((_point_segment_distance(c, p, q) for c in corners for p, q in zip(path[:-1], path[1:])),
               default=math.inf)


def channel_pocket_wall_mm(s: LinkShape) -> float:
    """The wall between a channel that changes side (its bore) and the pockets' inner corners; inf if none."""
    if s.entry_side * s.tendon_offset_mm == s.exit_y_mm or not channel_fits(s):
        return math.inf
    return _path_pocket_clearance(s) - s.channel_diameter_mm / 2


def link_problems(s: LinkShape) -> list[LinkProblem]:
    """Every reason why the link cannot be built, as messages naming the parameters."""
    sizes = ("length_mm", "height_mm", "width_mm", "flexure_thickness_mm", "flexure_width_mm", "tab_mm",
             "tendon_offset_mm", "channel_diameter_mm")
    bad = _positive_problems(s, sizes + ("anchor_diameter_mm", "anchor_depth_mm") * s.has_anchor,
                             allow_zero=("pocket_clearance_mm", "chamfer_mm"))
    if bad:
        return bad[:1]
    for name in ("entry_side", "exit_side"):
        if getattr(s, name) not in (1, -1):
            return [LinkProblem(f"{name} must be +1 or -1, got {getattr(s, name)!r}")]

    L, H, W, h, a = s.length_mm, s.height_mm, s.width_mm, s.tendon_offset_mm, s.pocket_depth_mm
    r = s.channel_diameter_mm / 2
    mouth = r + s.chamfer_mm
    pocket_y, pocket_z = (2 * half for half in s.pocket_half_mm)
    anchor_r = s.anchor_diameter_mm / 2
    changing = s.entry_side * h != s.exit_y_mm
    crossing = s.channel_kind is ChannelKind.CROSSING
    checks = [
        (s.has_anchor and s.has_distal_pocket, (),
         "has_anchor and has_distal_pocket exclude each other (the tip has no distal pocket)"),
        (s.pocket_count and pocket_y >= H, ("height_mm", "pocket_clearance_mm", "flexure_thickness_mm"),
         f"pocket height flexure_thickness_mm + 2*pocket_clearance_mm = {pocket_y:g} must be < height_mm = {H:g}"),
        (s.pocket_count and pocket_z >= W, ("width_mm", "pocket_clearance_mm", "flexure_width_mm"),
         f"pocket width flexure_width_mm + 2*pocket_clearance_mm = {pocket_z:g} must be < width_mm = {W:g}"),
        (s.pocket_count * a >= L, ("length_mm", "tab_mm", "pocket_clearance_mm"),
         f"length_mm = {L:g} must exceed {s.pocket_count} x pocket depth (tab_mm + pocket_clearance_mm = {a:g})"),
        (h + r >= H / 2, ("height_mm", "tendon_offset_mm", "channel_diameter_mm"),
         f"tendon_offset_mm + channel_diameter_mm/2 = {h + r:g} must be < height_mm/2 = {H / 2:g}"
         " (channel would break through the outer wall)"),
        (h + mouth >= H / 2, ("height_mm", "tendon_offset_mm", "chamfer_mm"),
         f"tendon_offset_mm + channel_diameter_mm/2 + chamfer_mm = {h + mouth:g} must be < height_mm/2 = {H / 2:g}"
         " (chamfer would break through the outer wall)"),
        (mouth >= W / 2, ("width_mm", "chamfer_mm", "channel_diameter_mm"),
         f"channel_diameter_mm/2 + chamfer_mm = {mouth:g} must be < width_mm/2 = {W / 2:g}"),
        (s.pocket_count and h - mouth <= pocket_y / 2, ("tendon_offset_mm", "chamfer_mm", "pocket_clearance_mm"),
         f"tendon_offset_mm - channel_diameter_mm/2 - chamfer_mm = {h - mouth:g} must exceed the pocket"
         f" half-height {pocket_y / 2:g} (channel would cut the flexure pocket)"),
        (crossing and L <= 2 * a, ("length_mm", "tab_mm"),
         f"length_mm = {L:g} must exceed 2*(tab_mm + pocket_clearance_mm) = {2 * a:g} for a crossing channel"),
        (crossing and s.chamfer_mm >= a, ("chamfer_mm", "tab_mm"),
         f"chamfer_mm = {s.chamfer_mm:g} must be < tab_mm + pocket_clearance_mm = {a:g} for a crossing channel"),
        (changing and L > 2 * a and channel_fits(s) and _path_pocket_clearance(s) <= r,
         ("length_mm", "tendon_offset_mm"),
         "the crossing channel would cut a flexure pocket (increase length_mm or tendon_offset_mm)"),
    ]
    if s.has_anchor:
        checks += [
            (anchor_r <= r, ("anchor_diameter_mm", "channel_diameter_mm"),
             f"anchor_diameter_mm = {s.anchor_diameter_mm:g} must exceed channel_diameter_mm = {2 * r:g}"),
            (abs(s.exit_y_mm) + anchor_r >= H / 2, ("height_mm", "anchor_diameter_mm", "tendon_offset_mm"),
             f"exit offset + anchor_diameter_mm/2 = {abs(s.exit_y_mm) + anchor_r:g} must be"
             f" < height_mm/2 = {H / 2:g}"),
            (anchor_r >= W / 2, ("width_mm", "anchor_diameter_mm"),
             f"anchor_diameter_mm = {s.anchor_diameter_mm:g} must be < width_mm = {W:g}"),
            (s.has_proximal_pocket and s.length_mm - s.anchor_depth_mm <= a  # beside the pocket
             and abs(s.exit_y_mm) - anchor_r <= pocket_y / 2, ("tendon_offset_mm", "anchor_diameter_mm"),
             f"exit offset - anchor_diameter_mm/2 = {abs(s.exit_y_mm) - anchor_r:g} must exceed the pocket"
             f" half-height {pocket_y / 2:g}"),
            (crossing and s.anchor_depth_mm + r >= a, ("anchor_depth_mm", "tab_mm"),
             f"anchor_depth_mm + channel_diameter_mm/2 = {s.anchor_depth_mm + r:g} must be"
             f" < tab_mm + pocket_clearance_mm = {a:g} for a crossing channel"),
            (not crossing and s.anchor_depth_mm + s.chamfer_mm >= L, ("length_mm", "anchor_depth_mm", "chamfer_mm"),
             f"anchor_depth_mm + chamfer_mm = {s.anchor_depth_mm + s.chamfer_mm:g} must be < length_mm = {L:g}"),
        ]
    return ([LinkProblem(message, parameters) for failed, parameters, message in checks if failed]
            + [LinkProblem(message, ("bend_radius_mm",) if message.startswith("bend_radius_mm = ") else ())
               for message in feature_problems(s)])


# ---------------------------------------------------------------- measures


def channel_sides(sides: Sequence[int], module: int) -> tuple[int, int]:
    """(entry, exit) side of link ``module``'s channel (0 the base, n the tip) for the joints' ``sides``.

    Link i sits between joints i and i + 1, so its channel enters on joint i's
    side and leaves on joint i + 1's (Remark 3); the base runs on joint 1's
    side throughout and the tip on joint n's.
    """
    n = len(sides)
    return sides[max(module - 1, 0)], sides[min(module, n - 1)]


def tendon_route_mm(s: LinkShape) -> np.ndarray:
    """The tendon's axis through the link at rest, (K, 3) points in the link's frame.

    From the proximal face (x = 0) to the distal face, or to the bottom of the
    tip's anchor pocket (:func:`~fabgen.geometry.features.channel_path_mm`).
    """
    path = channel_path_mm(s)
    route = np.column_stack([path, np.zeros(len(path))])
    route.setflags(write=False)
    return route


def crossing_turning_rad(length_mm: float, offset_mm: float, pocket_depth_mm: float) -> float:
    """The turning a link's channel would have if it crossed the mid-plane (before the routing is
    known): the kinked diagonal's two turns of ``atan(2 h / (L - 2 a))``. The smooth S the link is
    built with (:func:`channel_turning_rad`) turns the same in total at the default bend radius
    (tests/test_channel.py)."""
    return 2.0 * math.atan2(2.0 * offset_mm, length_mm - 2.0 * pocket_depth_mm)


def pocket_play_rad(flexure_thickness_mm: float, tab_mm: float, pocket_clearance_mm: float) -> float:
    """How far a flexure's tab can rock in a pocket ``2 c`` thicker than it, held by nothing (rad):
    :func:`fabgen.geometry.features.slot_rocking_rad` (0 for a zero or interference fit). The
    assembled finger's play, with its pins, is :func:`fabgen.geometry.features.pocket_play_rad`'s."""
    from fabgen.geometry.features import slot_rocking_rad

    return slot_rocking_rad(pocket_clearance_mm, flexure_thickness_mm, tab_mm)


def link_channel_length_mm(s: LinkShape) -> float:
    """Length of the channel axis inside the body (up to the anchor bottom for the tip)."""
    return polyline_length_mm(channel_path_mm(s))


def channel_turning_rad(s: LinkShape) -> float:
    """Total turning of the link's channel: the sum of its heading changes (the capstan's angle)."""
    return polyline_turning_rad(channel_path_mm(s))


def flexure_expected_volume_mm3(s: FlexureShape) -> float:
    """Analytic volume of a flexure plate less its pin holes (its labels are the builder's to subtract)."""
    n = CIRCULAR_SEGMENTS  # the holes circumscribe their circle: a regular n-gon of inradius r has area n r² tan(π/n)
    holes = 4 * n * (s.pins.tab_diameter_mm / 2) ** 2 * math.tan(math.pi / n) * s.thickness_mm \
        if s.pins is not None else 0.0
    return s.total_length_mm * s.thickness_mm * s.width_mm - holes


def link_expected_volume_mm3(s: LinkShape) -> float:
    """Analytic volume: box minus pockets, channel, mouth chamfers, anchor and the assembly features.

    A section swept along a planar path has its area times the path's length
    in volume when the section is symmetric across the path (Pappus), so the
    crossing channel needs no bend correction. Labels are the builder's to
    subtract (their area comes from the font's outlines).
    """
    r, stretch, flank = channel_section(s)
    pocket = s.pocket_depth_mm * 4 * s.pocket_half_mm[0] * s.pocket_half_mm[1]
    chamfer = chamfer_extra_mm3(r, s.chamfer_mm, stretch, flank)
    mouths = (0 if s.has_anchor else 1) + (0 if s.exit_guide is not None else 1)
    anchor = math.pi * (s.anchor_diameter_mm / 2) ** 2 * s.anchor_depth_mm if s.has_anchor else 0.0
    body = s.length_mm * s.height_mm * s.width_mm
    channel = section_area_mm2(r, stretch, flank) * link_channel_length_mm(s)
    return (body - s.pocket_count * pocket - channel - mouths * chamfer - anchor
            - link_feature_volume_mm3(s))

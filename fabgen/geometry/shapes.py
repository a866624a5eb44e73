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


#: facets per circle of every round cutter (:mod:`fabgen.geometry.parts` builds with it); fixed so
#: that output is deterministic
CIRCULAR_SEGMENTS = 32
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
    """

    length_mm: float
    tab_mm: float
    thickness_mm: float
    width_mm: float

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
    def pocket_depth_mm(self) -> float:
        """Depth a = tab + clearance of a pocket; also the straight run of a crossing channel."""
        return self.tab_mm + self.pocket_clearance_mm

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


def _diagonal_pocket_clearance(s: LinkShape) -> float:
    """Smallest distance from the diagonal of a crossing channel to a pocket's inner corners."""
    a, half = s.pocket_depth_mm, s.flexure_thickness_mm / 2 + s.pocket_clearance_mm
    start, end = (a, s.entry_side * s.tendon_offset_mm), (s.length_mm - a, s.exit_side * s.tendon_offset_mm)
    corners = [(a, y) for y in (-half, half)] * s.has_proximal_pocket
    corners += [(s.length_mm - a, y) for y in (-half, half)] * s.has_distal_pocket
    return min((_point_segment_distance(c, start, end) for c in corners), default=math.inf)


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
    pocket_y = s.flexure_thickness_mm + 2 * s.pocket_clearance_mm
    pocket_z = s.flexure_width_mm + 2 * s.pocket_clearance_mm
    anchor_r = s.anchor_diameter_mm / 2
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
        (crossing and L > 2 * a and _diagonal_pocket_clearance(s) <= r, ("length_mm", "tendon_offset_mm"),
         "the crossing channel would cut a flexure pocket (increase length_mm or tendon_offset_mm)"),
    ]
    if s.has_anchor:
        checks += [
            (anchor_r <= r, ("anchor_diameter_mm", "channel_diameter_mm"),
             f"anchor_diameter_mm = {s.anchor_diameter_mm:g} must exceed channel_diameter_mm = {2 * r:g}"),
            (h + anchor_r >= H / 2, ("height_mm", "anchor_diameter_mm", "tendon_offset_mm"),
             f"tendon_offset_mm + anchor_diameter_mm/2 = {h + anchor_r:g} must be < height_mm/2 = {H / 2:g}"),
            (anchor_r >= W / 2, ("width_mm", "anchor_diameter_mm"),
             f"anchor_diameter_mm = {s.anchor_diameter_mm:g} must be < width_mm = {W:g}"),
            (s.has_proximal_pocket and h - anchor_r <= pocket_y / 2, ("tendon_offset_mm", "anchor_diameter_mm"),
             f"tendon_offset_mm - anchor_diameter_mm/2 = {h - anchor_r:g} must exceed the pocket"
             f" half-height {pocket_y / 2:g}"),
            (crossing and s.anchor_depth_mm + r >= a, ("anchor_depth_mm", "tab_mm"),
             f"anchor_depth_mm + channel_diameter_mm/2 = {s.anchor_depth_mm + r:g} must be"
             f" < tab_mm + pocket_clearance_mm = {a:g} for a crossing channel"),
            (not crossing and s.anchor_depth_mm + s.chamfer_mm >= L, ("length_mm", "anchor_depth_mm", "chamfer_mm"),
             f"anchor_depth_mm + chamfer_mm = {s.anchor_depth_mm + s.chamfer_mm:g} must be < length_mm = {L:g}"),
        ]
    return [LinkProblem(message, parameters) for failed, parameters, message in checks if failed]


# ---------------------------------------------------------------- measures


def channel_sides(sides: Sequence[int], module: int) -> tuple[int, int]:
    """(entry, exit) side of link ``module``'s channel (0 the base, n the tip) for the joints' ``sides``.

    Link i sits between joints i and i + 1, so its channel enters on joint i's
    side and leaves on joint i + 1's (Remark 3); the base runs on joint 1's
    side throughout and the tip on joint n's.
    """
    n = len(sides)
    return sides[max(module - 1, 0)], sides[min(module, n - 1)]


def _route_points(length_mm: float, end_mm: float, pocket_depth_mm: float, y0: float, y1: float):
    """The channel axis in the link's x-y plane: straight, or across between the pockets."""
    if y0 == y1:
        return [(0.0, y0), (end_mm, y0)]
    a = pocket_depth_mm
    return [(0.0, y0), (a, y0), (length_mm - a, y1), (end_mm, y1)]


def tendon_route_mm(s: LinkShape) -> np.ndarray:
    """The tendon's axis through the link at rest, (K, 3) points in the link's frame.

    From the proximal face (x = 0) to the distal face, or to the bottom of the
    tip's anchor pocket; a crossing route crosses between the pockets.
    """
    points = _route_points(s.length_mm, s.channel_end_x_mm, s.pocket_depth_mm,
                           s.entry_side * s.tendon_offset_mm, s.exit_side * s.tendon_offset_mm)
    route = np.array([(x, y, 0.0) for x, y in points])
    route.setflags(write=False)
    return route


def route_turning_rad(route_mm) -> float:
    """Total turning of a polyline: the sum of the angles between its consecutive segments."""
    steps = np.diff(np.asarray(route_mm, dtype=float), axis=0)
    steps = steps[np.linalg.norm(steps, axis=1) > 0]
    unit = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    cosines = np.clip(np.sum(unit[:-1] * unit[1:], axis=1), -1.0, 1.0)
    return float(np.sum(np.arccos(cosines)))


def channel_turning_rad(s: LinkShape) -> float:
    """beta of the capstan model: the total turning of the link's channel centre line (rad).

    0 for a straight channel; a crossing channel's two kinks each turn the tendon
    by ``atan(2 h / (L - 2 a))`` (``a`` the pocket depth).
    """
    return route_turning_rad(tendon_route_mm(s))


def crossing_turning_rad(length_mm: float, offset_mm: float, pocket_depth_mm: float) -> float:
    """The turning a link's channel would have if it crossed the mid-plane (before the routing is
    known; :func:`channel_turning_rad` of such a link, whose channel ends at its distal face)."""
    points = _route_points(length_mm, length_mm, pocket_depth_mm, offset_mm, -offset_mm)
    return route_turning_rad([(x, y, 0.0) for x, y in points])


def pocket_play_rad(flexure_thickness_mm: float, tab_mm: float, pocket_clearance_mm: float) -> float:
    """How far a flexure's tab can rock in a link's pocket (rad): the one place the play is computed.

    The tab (thickness ``t``, length ``tab``) sits in a pocket ``2 c`` taller than
    it; it turns until its diagonal corners touch the pocket's walls:
    ``tab sin(theta) + t cos(theta) = t + 2 c``, about ``2 c / tab`` (0.077 rad on
    the template: 0.15 mm clearance, 4 mm tab, 2.5 mm flexure). This is the play the
    fit of today's pockets leaves (a :class:`LinkShape`'s ``flexure_thickness_mm``,
    ``tab_mm`` and ``pocket_clearance_mm``); a flexure has a tab in two pockets.
    """
    t, tab, c = flexure_thickness_mm, tab_mm, pocket_clearance_mm
    return float(math.asin(min((t + 2 * c) / math.hypot(tab, t), 1.0)) - math.atan2(t, tab))


def link_channel_length_mm(s: LinkShape) -> float:
    """Length of the channel axis inside the body (up to the anchor bottom for the tip)."""
    if s.channel_kind is ChannelKind.STRAIGHT:
        return s.channel_end_x_mm
    a = s.pocket_depth_mm
    diagonal = math.hypot(s.length_mm - 2 * a, 2 * s.tendon_offset_mm)
    return a + diagonal + (s.channel_end_x_mm - (s.length_mm - a))


def link_expected_volume_mm3(s: LinkShape) -> float:
    """Analytic volume: box minus pockets, channel, mouth chamfers and anchor (exact circles).

    A ball swept along a polyline has volume pi r^2 times the path length
    (the gap outside a bend equals the overlap inside it), so the crossing
    channel needs no bend correction.
    """
    r, k = s.channel_diameter_mm / 2, s.chamfer_mm
    pocket = s.pocket_depth_mm * (s.flexure_thickness_mm + 2 * s.pocket_clearance_mm) * (
        s.flexure_width_mm + 2 * s.pocket_clearance_mm)
    cone_extra = math.pi * k / 3 * ((r + k) ** 2 + (r + k) * r + r * r) - math.pi * r * r * k
    mouths = 1 if s.has_anchor else 2
    anchor = math.pi * (s.anchor_diameter_mm / 2) ** 2 * s.anchor_depth_mm if s.has_anchor else 0.0
    body = s.length_mm * s.height_mm * s.width_mm
    return body - s.pocket_count * pocket - math.pi * r * r * link_channel_length_mm(s) - mouths * cone_extra - anchor



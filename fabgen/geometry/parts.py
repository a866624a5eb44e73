"""Builders for the printable parts of a finger: TPU flexures and ABS links.

Every part is built in its own local frame (mm): x along the finger
(proximal -> distal), y the bending direction (the straight tendon side is
+y), z across the width. The flexure mid-plane is y = 0, centred on z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from manifold3d import Error, Manifold, OpType

from fabgen.errors import GeometryError
from fabgen.geometry.mesh import Part, canonical_order, check_part, make_part

CIRCULAR_SEGMENTS = 32
"""Facets per circle; fixed so that output is deterministic."""

OVERSHOOT_MM = 0.5
"""How far every cutter reaches past the face it opens on, so no cut is coplanar with a face."""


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
        problems = _link_problems(self)
        if problems:
            raise GeometryError("invalid LinkShape: " + "; ".join(problems))

    @property
    def channel_kind(self) -> str:
        """``"straight"`` when the tendon stays on one side, ``"switched"`` when it crosses."""
        return "straight" if self.entry_side == self.exit_side else "switched"

    @property
    def pocket_depth_mm(self) -> float:
        """Depth a = tab + clearance of a pocket; also the straight run of a switched channel."""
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


def _require_positive(shape: object, names: tuple[str, ...], allow_zero: tuple[str, ...] = ()) -> None:
    """Raise GeometryError unless every named field is finite and > 0 (>= 0 for allow_zero)."""
    for name in names + allow_zero:
        value = getattr(shape, name)
        ok = (isinstance(value, (int, float)) and math.isfinite(value)
              and (value >= 0 if name in allow_zero else value > 0))
        if not ok:
            bound = ">= 0" if name in allow_zero else "> 0"
            raise GeometryError(f"{type(shape).__name__}.{name} must be a finite number {bound}, got {value!r}")


def _point_segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance in the plane from point p to the segment a-b."""
    pa, ba = np.subtract(p, a), np.subtract(b, a)
    s = float(np.clip(np.dot(pa, ba) / np.dot(ba, ba), 0.0, 1.0))
    return float(np.linalg.norm(pa - s * ba))


def _diagonal_pocket_clearance(s: LinkShape) -> float:
    """Smallest distance from the diagonal of a switched channel to a pocket's inner corners."""
    a, half = s.pocket_depth_mm, s.flexure_thickness_mm / 2 + s.pocket_clearance_mm
    start, end = (a, s.entry_side * s.tendon_offset_mm), (s.length_mm - a, s.exit_side * s.tendon_offset_mm)
    corners = [(a, y) for y in (-half, half)] * s.has_proximal_pocket
    corners += [(s.length_mm - a, y) for y in (-half, half)] * s.has_distal_pocket
    return min((_point_segment_distance(c, start, end) for c in corners), default=math.inf)


def _link_problems(s: LinkShape) -> list[str]:
    """Every reason why the link cannot be built, as messages naming the parameters."""
    sizes = ("length_mm", "height_mm", "width_mm", "flexure_thickness_mm", "flexure_width_mm", "tab_mm",
             "tendon_offset_mm", "channel_diameter_mm")
    _require_positive(s, sizes + ("anchor_diameter_mm", "anchor_depth_mm") * s.has_anchor,
                      allow_zero=("pocket_clearance_mm", "chamfer_mm"))
    for name in ("entry_side", "exit_side"):
        if getattr(s, name) not in (1, -1):
            return [f"{name} must be +1 or -1, got {getattr(s, name)!r}"]

    L, H, W, h, a = s.length_mm, s.height_mm, s.width_mm, s.tendon_offset_mm, s.pocket_depth_mm
    r = s.channel_diameter_mm / 2
    mouth = r + s.chamfer_mm
    pocket_y = s.flexure_thickness_mm + 2 * s.pocket_clearance_mm
    pocket_z = s.flexure_width_mm + 2 * s.pocket_clearance_mm
    anchor_r = s.anchor_diameter_mm / 2
    switched = s.channel_kind == "switched"
    checks = [
        (s.has_anchor and s.has_distal_pocket,
         "has_anchor and has_distal_pocket exclude each other (the tip has no distal pocket)"),
        (s.pocket_count and pocket_y >= H,
         f"pocket height flexure_thickness_mm + 2*pocket_clearance_mm = {pocket_y:g} must be < height_mm = {H:g}"),
        (s.pocket_count and pocket_z >= W,
         f"pocket width flexure_width_mm + 2*pocket_clearance_mm = {pocket_z:g} must be < width_mm = {W:g}"),
        (s.pocket_count * a >= L,
         f"length_mm = {L:g} must exceed {s.pocket_count} x pocket depth (tab_mm + pocket_clearance_mm = {a:g})"),
        (h + r >= H / 2,
         f"tendon_offset_mm + channel_diameter_mm/2 = {h + r:g} must be < height_mm/2 = {H / 2:g}"
         " (channel would break through the outer wall)"),
        (h + mouth >= H / 2,
         f"tendon_offset_mm + channel_diameter_mm/2 + chamfer_mm = {h + mouth:g} must be < height_mm/2 = {H / 2:g}"
         " (chamfer would break through the outer wall)"),
        (mouth >= W / 2,
         f"channel_diameter_mm/2 + chamfer_mm = {mouth:g} must be < width_mm/2 = {W / 2:g}"),
        (s.pocket_count and h - mouth <= pocket_y / 2,
         f"tendon_offset_mm - channel_diameter_mm/2 - chamfer_mm = {h - mouth:g} must exceed the pocket"
         f" half-height {pocket_y / 2:g} (channel would cut the flexure pocket)"),
        (switched and L <= 2 * a,
         f"length_mm = {L:g} must exceed 2*(tab_mm + pocket_clearance_mm) = {2 * a:g} for a switched channel"),
        (switched and s.chamfer_mm >= a,
         f"chamfer_mm = {s.chamfer_mm:g} must be < tab_mm + pocket_clearance_mm = {a:g} for a switched channel"),
        (switched and L > 2 * a and _diagonal_pocket_clearance(s) <= r,
         "the switched channel's crossing would cut a flexure pocket (increase length_mm or tendon_offset_mm)"),
    ]
    if s.has_anchor:
        checks += [
            (anchor_r <= r,
             f"anchor_diameter_mm = {s.anchor_diameter_mm:g} must exceed channel_diameter_mm = {2 * r:g}"),
            (h + anchor_r >= H / 2,
             f"tendon_offset_mm + anchor_diameter_mm/2 = {h + anchor_r:g} must be < height_mm/2 = {H / 2:g}"),
            (anchor_r >= W / 2,
             f"anchor_diameter_mm = {s.anchor_diameter_mm:g} must be < width_mm = {W:g}"),
            (s.has_proximal_pocket and h - anchor_r <= pocket_y / 2,
             f"tendon_offset_mm - anchor_diameter_mm/2 = {h - anchor_r:g} must exceed the pocket"
             f" half-height {pocket_y / 2:g}"),
            (switched and s.anchor_depth_mm + r >= a,
             f"anchor_depth_mm + channel_diameter_mm/2 = {s.anchor_depth_mm + r:g} must be"
             f" < tab_mm + pocket_clearance_mm = {a:g} for a switched channel"),
            (not switched and s.anchor_depth_mm + s.chamfer_mm >= L,
             f"anchor_depth_mm + chamfer_mm = {s.anchor_depth_mm + s.chamfer_mm:g} must be < length_mm = {L:g}"),
        ]
    return [message for bad, message in checks if bad]


# ---------------------------------------------------------------- primitives


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Manifold:
    """Axis-aligned box between two corners."""
    return Manifold.cube(tuple(b - a for a, b in zip(lo, hi))).translate(lo)


def _x_cylinder(x0: float, x1: float, y: float, r0: float, r1: float | None = None) -> Manifold:
    """Cylinder (or cone) along +x from x0 to x1 on the axis (y, z=0); radius r0 at x0, r1 at x1."""
    cylinder = Manifold.cylinder(x1 - x0, r0, r0 if r1 is None else r1, circular_segments=CIRCULAR_SEGMENTS)
    return cylinder.rotate((0.0, 90.0, 0.0)).translate((x0, y, 0.0))


def _tube(points: list[tuple[float, float]], radius: float) -> Manifold:
    """Round tube along a polyline in the z = 0 plane: a union of capsules (hulls of two spheres)."""
    ball = Manifold.sphere(radius, CIRCULAR_SEGMENTS)
    balls = [ball.translate((x, y, 0.0)) for x, y in points]
    capsules = [Manifold.batch_hull([p, q]) for p, q in zip(balls, balls[1:])]
    return Manifold.batch_boolean(capsules, OpType.Add)


# ---------------------------------------------------------------- link features


def _pockets(s: LinkShape) -> list[Manifold]:
    """Blind flexure slots, open to the proximal and/or distal face."""
    a, e = s.pocket_depth_mm, OVERSHOOT_MM
    half_y = s.flexure_thickness_mm / 2 + s.pocket_clearance_mm
    half_z = s.flexure_width_mm / 2 + s.pocket_clearance_mm
    spans = [(-e, a)] * s.has_proximal_pocket + [(s.length_mm - a, s.length_mm + e)] * s.has_distal_pocket
    return [_box((x0, -half_y, -half_z), (x1, half_y, half_z)) for x0, x1 in spans]


def _channel_path(s: LinkShape) -> list[tuple[float, float]]:
    """Polyline (x, y) of the channel axis of a switched link, reaching past its open ends."""
    y0, y1 = s.entry_side * s.tendon_offset_mm, s.exit_side * s.tendon_offset_mm
    a = s.pocket_depth_mm
    return [(-OVERSHOOT_MM, y0), (a, y0), (s.length_mm - a, y1), (_channel_far_x(s), y1)]


def _channel_far_x(s: LinkShape) -> float:
    """x where the channel cutter stops: past the distal face, or half-way into the anchor pocket."""
    return s.length_mm - s.anchor_depth_mm / 2 if s.has_anchor else s.length_mm + OVERSHOOT_MM


def _channel(s: LinkShape) -> Manifold:
    """The tendon channel cutter: a straight cylinder, or a smooth tube that crosses sides."""
    r = s.channel_diameter_mm / 2
    if s.channel_kind == "straight":
        return _x_cylinder(-OVERSHOOT_MM, _channel_far_x(s), s.entry_side * s.tendon_offset_mm, r)
    return _tube(_channel_path(s), r)


def _mouth_chamfers(s: LinkShape) -> list[Manifold]:
    """45 degree cones where the channel meets an outer face (not inside the anchor pocket).

    Each cone reaches OVERSHOOT_MM outside the face and tapers a little below
    the channel radius inside it, so it cuts the channel wall transversally.
    """
    if s.chamfer_mm == 0:
        return []
    r, k, e = s.channel_diameter_mm / 2, s.chamfer_mm, OVERSHOOT_MM
    dip = r / 4
    wide, narrow = r + k + e, r - dip
    cones = [_x_cylinder(-e, k + dip, s.entry_side * s.tendon_offset_mm, wide, narrow)]
    if not s.has_anchor:
        x_face = s.length_mm
        cones.append(_x_cylinder(x_face - k - dip, x_face + e, s.exit_side * s.tendon_offset_mm, narrow, wide))
    return cones


def _anchor(s: LinkShape) -> list[Manifold]:
    """Cylindrical knot/crimp pocket coaxial with the channel exit, open on the distal face."""
    if not s.has_anchor:
        return []
    x0 = s.length_mm - s.anchor_depth_mm
    return [_x_cylinder(x0, s.length_mm + OVERSHOOT_MM, s.exit_side * s.tendon_offset_mm, s.anchor_diameter_mm / 2)]


def tendon_route_mm(s: LinkShape) -> np.ndarray:
    """The tendon's axis through the link at rest, (K, 3) points in the link's frame.

    From the proximal face (x = 0) to the distal face, or to the bottom of the
    tip's anchor pocket; a switched route crosses between the pockets.
    """
    y0, y1 = s.entry_side * s.tendon_offset_mm, s.exit_side * s.tendon_offset_mm
    end = s.channel_end_x_mm
    if s.channel_kind == "straight":
        points = [(0.0, y0), (end, y0)]
    else:
        a = s.pocket_depth_mm
        points = [(0.0, y0), (a, y0), (s.length_mm - a, y1), (end, y1)]
    route = np.array([(x, y, 0.0) for x, y in points])
    route.setflags(write=False)
    return route


def link_channel_length_mm(s: LinkShape) -> float:
    """Length of the channel axis inside the body (up to the anchor bottom for the tip)."""
    if s.channel_kind == "straight":
        return s.channel_end_x_mm
    a = s.pocket_depth_mm
    diagonal = math.hypot(s.length_mm - 2 * a, 2 * s.tendon_offset_mm)
    return a + diagonal + (s.channel_end_x_mm - (s.length_mm - a))


def link_expected_volume_mm3(s: LinkShape) -> float:
    """Analytic volume: box minus pockets, channel, mouth chamfers and anchor (exact circles).

    A ball swept along a polyline has volume pi r^2 times the path length
    (the gap outside a bend equals the overlap inside it), so the switched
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


# ---------------------------------------------------------------- builders


def _to_part(solid: Manifold, name: str, expected_volume_mm3: float) -> Part:
    """Check manifold3d's status, extract a canonical float64 mesh and validate it."""
    status = solid.status()
    if status != Error.NoError:
        raise GeometryError(f"part {name!r}: manifold3d reported {status.name}")
    if solid.is_empty():
        raise GeometryError(f"part {name!r}: the boolean result is empty")
    mesh = solid.to_mesh64()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    part = make_part(name, *canonical_order(vertices, faces), expected_volume_mm3)
    check_part(part)
    return part


def build_flexure(shape: FlexureShape, name: str) -> Part:
    """Build the flexure plate as a checked Part."""
    t, w = shape.thickness_mm, shape.width_mm
    solid = _box((0.0, -t / 2, -w / 2), (shape.total_length_mm, t / 2, w / 2))
    return _to_part(solid, name, shape.total_length_mm * t * w)


def build_link(shape: LinkShape, name: str) -> Part:
    """Build a link (body minus pockets, channel, chamfers and anchor) as a checked Part."""
    L, H, W = shape.length_mm, shape.height_mm, shape.width_mm
    body = _box((0.0, -H / 2, -W / 2), (L, H / 2, W / 2))
    cutters = _pockets(shape) + [_channel(shape)] + _mouth_chamfers(shape) + _anchor(shape)
    solid = Manifold.batch_boolean([body, *cutters], OpType.Subtract)
    return _to_part(solid, name, link_expected_volume_mm3(shape))

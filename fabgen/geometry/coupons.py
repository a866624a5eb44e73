"""manifold3d builders for the calibration coupons: clamp block, labelled flexure, lever link, friction block.

A stiffness coupon is the design's real module, held as a cantilever: the
flexure's clamp-side tab sits in a **clamp block** whose pocket is the base
link's (same depth ``tab + clearance``, same section), and its other tab in a
**lever link** whose pocket is a link's. The lever carries holes (along z) at
stated distances from its face, where masses hang, and both blocks carry a
**marker pad** on their +z face, in one plane, where the printed ArUco markers
go. The **friction block** is the design's straight and switched links side
by side (built by :func:`~fabgen.geometry.parts.build_link`, so it has the
design's own channels) with a capstan drum on its distal face.

Frames as in :mod:`fabgen.geometry.shapes`: x along the coupon (clamp ->
lever), y the bending direction (the flexure's thickness), z across. The
clamp's pocket opens on its distal face ``x = length_mm``; the lever's on its
proximal face ``x = 0``, which is where the flexure's free length ends.

**Labels** are seven-segment digits debossed on a face (the flexure's
clamp-side tab, the clamp's top face), strokes at least 0.7 mm: a stand-in
until the assembly issue's font-outline labels land.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from manifold3d import Manifold, OpType

from fabgen.errors import GeometryError
from fabgen.geometry.mesh import Part
from fabgen.geometry.parts import (CIRCULAR_SEGMENTS, OVERSHOOT_MM, _box, _to_part, _x_cylinder,
                                   build_link)
from fabgen.geometry.shapes import FlexureShape, LinkShape, _require_positive

PAD_OVERLAP_MM = 0.5
"""How far a pad, arm or drum reaches into the body it is joined to (no coplanar union)."""

_SEGMENTS = {"0": "abcdef", "1": "bc", "2": "abdeg", "3": "abcdg", "4": "bcfg", "5": "acdfg",
             "6": "acdefg", "7": "abc", "8": "abcdefg", "9": "abcdfg", "-": "g", " ": ""}
LABEL_CHARACTERS = "".join(_SEGMENTS)


@dataclass(frozen=True)
class Label:
    """Seven-segment text debossed into a face.

    ``origin`` is the bottom-left corner of the text on the face; the text runs
    along ``along`` (a unit axis), characters stand along ``up``, and the cut
    goes ``depth_mm`` into the face against ``normal``.
    """

    text: str
    origin: tuple[float, float, float]
    along: tuple[float, float, float]
    up: tuple[float, float, float]
    normal: tuple[float, float, float]
    height_mm: float
    stroke_mm: float = 0.7
    depth_mm: float = 0.5

    def __post_init__(self) -> None:
        bad = [c for c in self.text if c not in _SEGMENTS]
        if bad:
            raise GeometryError(f"label {self.text!r}: character {bad[0]!r} is not one of "
                                f"{LABEL_CHARACTERS!r}")
        if self.height_mm < 3 * self.stroke_mm + 0.4:
            raise GeometryError(f"label {self.text!r}: {self.height_mm:g} mm is too low for "
                                f"{self.stroke_mm:g} mm strokes")

    @property
    def cell_mm(self) -> float:
        return 0.6 * self.height_mm

    @property
    def width_mm(self) -> float:
        """Length of the text along the face."""
        n = len(self.text)
        return n * self.cell_mm + (n - 1) * self.stroke_mm

    def rectangles(self) -> list[tuple[float, float, float, float]]:
        """The strokes as ``(u0, u1, v0, v1)`` rectangles in the face's text coordinates."""
        h, s, w = self.height_mm, self.stroke_mm, self.cell_mm
        shapes = {"a": (0, w, h - s, h), "b": (w - s, w, h / 2, h), "c": (w - s, w, 0, h / 2),
                  "d": (0, w, 0, s), "e": (0, s, 0, h / 2), "f": (0, s, h / 2, h),
                  "g": (0, w, (h - s) / 2, (h + s) / 2)}
        out = []
        for i, char in enumerate(self.text):
            u = i * (w + s)
            out += [(u + u0, u + u1, v0, v1) for u0, u1, v0, v1 in
                    (shapes[segment] for segment in _SEGMENTS[char])]
        return out

    def area_mm2(self) -> float:
        """Exact area of the union of the strokes (coordinate compression)."""
        rects = self.rectangles()
        if not rects:
            return 0.0
        us = sorted({u for r in rects for u in r[:2]})
        vs = sorted({v for r in rects for v in r[2:]})
        area = 0.0
        for u0, u1 in zip(us, us[1:]):
            for v0, v1 in zip(vs, vs[1:]):
                um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
                if any(a <= um <= b and c <= vm <= d for a, b, c, d in rects):
                    area += (u1 - u0) * (v1 - v0)
        return area

    def cutters(self) -> list[Manifold]:
        """One box per stroke, from ``depth_mm`` below the face to OVERSHOOT_MM above it."""
        o, u, v, n = (np.asarray(x, dtype=float) for x in (self.origin, self.along, self.up, self.normal))
        boxes = []
        for u0, u1, v0, v1 in self.rectangles():
            corners = [o + a * u + b * v + c * n for a in (u0, u1) for b in (v0, v1)
                       for c in (-self.depth_mm, OVERSHOOT_MM)]
            boxes.append(_box(tuple(np.min(corners, axis=0)), tuple(np.max(corners, axis=0))))
        return boxes


@dataclass(frozen=True)
class PocketSection:
    """A flexure pocket as the design's links cut it: ``tab + clearance`` deep, clearance all round."""

    flexure_thickness_mm: float
    flexure_width_mm: float
    tab_mm: float
    clearance_mm: float

    @property
    def depth_mm(self) -> float:
        return self.tab_mm + self.clearance_mm

    @property
    def half_y_mm(self) -> float:
        return self.flexure_thickness_mm / 2 + self.clearance_mm

    @property
    def half_z_mm(self) -> float:
        return self.flexure_width_mm / 2 + self.clearance_mm

    @property
    def volume_mm3(self) -> float:
        return self.depth_mm * 4 * self.half_y_mm * self.half_z_mm

    def cutter(self, x0: float, x1: float) -> Manifold:
        return _box((x0, -self.half_y_mm, -self.half_z_mm), (x1, self.half_y_mm, self.half_z_mm))


@dataclass(frozen=True)
class ClampShape:
    """The clamp block: x in [0, L], y in ±H/2, z in ±W/2; the pocket opens on x = L, the pad at its end."""

    length_mm: float
    height_mm: float
    width_mm: float
    pocket: PocketSection
    pad_mm: float
    pad_thickness_mm: float
    label: str = ""

    def __post_init__(self) -> None:
        _require_positive(self, ("length_mm", "height_mm", "width_mm", "pad_mm", "pad_thickness_mm"))
        if self.pocket.depth_mm + 1.0 >= self.length_mm or self.pad_mm > self.length_mm:
            raise GeometryError("ClampShape.length_mm must leave a wall behind the pocket and hold the pad")

    def label_at(self) -> Label | None:
        """On the top face (+y), from the proximal end, characters standing toward -z."""
        if not self.label:
            return None
        height = min(5.0, self.width_mm - 4.0)
        return Label(self.label, (2.0, self.height_mm / 2, self.width_mm / 2 - 2.0),
                     (1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0), height)


HEAD_HOLE_WALL_MM = 1.2
"""Wall between the lever's head hole and its flexure pocket."""


@dataclass(frozen=True)
class LeverShape:
    """The lever link: a head with the pocket on x = 0, an arm along +x with mass holes, the pad.

    ``holes_mm`` are the arm's holes' distances from the lever's face (x = 0),
    on the mid-plane y = 0; the arm is centred on y = 0 and z = 0. The head
    has one more hole above its pocket (:attr:`head_hole_mm`), closest to the
    flexure, for the heaviest masses a soft coupon takes: above, so that a
    mass hanging from it keeps a positive moment about the flexure's end at
    every angle below 90 degrees (the coupon model needs it). The pad spans
    ``pad_y_mm`` to ``pad_y_mm + pad_mm`` in y, below the head hole.
    """

    head_length_mm: float
    height_mm: float
    width_mm: float
    pocket: PocketSection
    length_mm: float
    arm_height_mm: float
    arm_width_mm: float
    hole_diameter_mm: float
    holes_mm: tuple[float, ...]
    pad_mm: float
    pad_thickness_mm: float
    pad_y_mm: float

    def __post_init__(self) -> None:
        _require_positive(self, ("head_length_mm", "height_mm", "width_mm", "length_mm", "arm_height_mm",
                                 "arm_width_mm", "hole_diameter_mm", "pad_mm", "pad_thickness_mm"))
        r = self.hole_diameter_mm / 2
        x, y = self.head_hole_mm
        checks = [
            (self.pocket.depth_mm + 1.0 >= self.head_length_mm, "head_length_mm must leave a wall behind the pocket"),
            (self.arm_height_mm < 2 * r + 2.0 or self.arm_height_mm > self.height_mm,
             "arm_height_mm must hold the holes and fit the head"),
            (not self.holes_mm or min(self.holes_mm) < self.head_length_mm + r + 1.0
             or max(self.holes_mm) > self.length_mm - r - 1.0, "holes_mm must lie on the arm, 1 mm from its ends"),
            (y + r > self.height_mm / 2 - 1.0, "height_mm leaves no room for the head hole above the pocket"),
            (self.pad_y_mm + self.pad_mm > y - r - 0.5, "pad_y_mm + pad_mm must stay below the head hole"),
        ]
        problems = [message for bad, message in checks if bad]
        if problems:
            raise GeometryError("invalid LeverShape: " + "; ".join(problems))

    @property
    def head_hole_mm(self) -> tuple[float, float]:
        """(x, y) of the hole above the pocket: mid-depth, a wall above the pocket."""
        r = self.hole_diameter_mm / 2
        return self.pocket.depth_mm / 2, self.pocket.half_y_mm + HEAD_HOLE_WALL_MM + r

    @property
    def all_holes_mm(self) -> tuple[tuple[float, float], ...]:
        """Every hole's (along, across) in the lever's frame, nearest the flexure first."""
        return (self.head_hole_mm,) + tuple((d, 0.0) for d in self.holes_mm)


def _z_cylinder(x: float, y: float, radius: float, half_length: float) -> Manifold:
    cylinder = Manifold.cylinder(2 * half_length, radius, radius, circular_segments=CIRCULAR_SEGMENTS)
    return cylinder.translate((x, y, -half_length))


def _polygon_area(radius: float) -> float:
    """Area of the CIRCULAR_SEGMENTS-gon manifold3d makes for a circle of ``radius``."""
    n = CIRCULAR_SEGMENTS
    return 0.5 * n * radius * radius * math.sin(2 * math.pi / n)


def build_clamp(shape: ClampShape, name: str) -> Part:
    """The clamp block as a checked Part."""
    L, H, W, p = shape.length_mm, shape.height_mm, shape.width_mm, shape.pocket
    body = _box((0.0, -H / 2, -W / 2), (L, H / 2, W / 2))
    half_pad = shape.pad_mm / 2
    pad = _box((L - shape.pad_mm, -half_pad, W / 2 - PAD_OVERLAP_MM), (L, half_pad, W / 2 + shape.pad_thickness_mm))
    label = shape.label_at()
    cutters = [p.cutter(L - p.depth_mm, L + OVERSHOOT_MM)] + (label.cutters() if label else [])
    solid = Manifold.batch_boolean([Manifold.batch_boolean([body, pad], OpType.Add), *cutters], OpType.Subtract)
    pad_outside = shape.pad_mm * (2 * min(half_pad, H / 2) * shape.pad_thickness_mm) \
        + shape.pad_mm * max(0.0, shape.pad_mm - H) * (shape.pad_thickness_mm + PAD_OVERLAP_MM)
    expected = L * H * W - p.volume_mm3 + pad_outside - (label.area_mm2() * label.depth_mm if label else 0.0)
    return _to_part(solid, name, expected)


def build_lever(shape: LeverShape, name: str) -> Part:
    """The lever link as a checked Part."""
    s, p = shape, shape.pocket
    H, W, hl = s.height_mm, s.width_mm, s.head_length_mm
    head = _box((0.0, -H / 2, -W / 2), (hl, H / 2, W / 2))
    ah, aw = s.arm_height_mm / 2, s.arm_width_mm / 2
    arm = _box((hl - PAD_OVERLAP_MM, -ah, -aw), (s.length_mm, ah, aw))
    y0, y1 = s.pad_y_mm, s.pad_y_mm + s.pad_mm
    pad = _box((0.0, y0, W / 2 - PAD_OVERLAP_MM), (s.pad_mm, y1, W / 2 + s.pad_thickness_mm))
    r = s.hole_diameter_mm / 2
    hx, hy = s.head_hole_mm
    holes = [_z_cylinder(d, 0.0, r, aw + OVERSHOOT_MM) for d in s.holes_mm]
    holes.append(_z_cylinder(hx, hy, r, W / 2 + OVERSHOOT_MM))
    solid = Manifold.batch_boolean([Manifold.batch_boolean([head, arm, pad], OpType.Add),
                                    p.cutter(-OVERSHOOT_MM, p.depth_mm), *holes], OpType.Subtract)
    pad_in_head = min(s.pad_mm, hl) * max(0.0, min(y1, H / 2) - max(y0, -H / 2)) * PAD_OVERLAP_MM
    expected = (hl * H * W - p.volume_mm3 + (s.length_mm - hl) * 4 * ah * aw
                + s.pad_mm * s.pad_mm * (s.pad_thickness_mm + PAD_OVERLAP_MM) - pad_in_head
                - len(s.holes_mm) * _polygon_area(r) * 2 * aw - _polygon_area(r) * W)
    return _to_part(solid, name, expected)


def flexure_label(shape: FlexureShape, text: str) -> Label | None:
    """The label on the flexure's clamp-side tab (x in [0, tab], top face +y), along its width.

    None when it does not fit: a tab under about 3 mm, a plate too narrow or too thin for 0.5 mm deep
    strokes.
    """
    height = min(shape.tab_mm - 0.8, 4.0)
    stroke = max(0.7, height / 5)
    if height < 3 * stroke + 0.4:
        return None
    probe = Label(text, (0, 0, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0), height, stroke)
    if probe.width_mm > shape.width_mm - 1.0 or probe.depth_mm > shape.thickness_mm / 3:
        return None
    x0 = (shape.tab_mm - height) / 2
    return Label(text, (x0, shape.thickness_mm / 2, -probe.width_mm / 2), (0.0, 0.0, 1.0),
                 (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), height, stroke)


def build_coupon_flexure(shape: FlexureShape, label: str, name: str) -> Part:
    """A flexure plate (:func:`~fabgen.geometry.parts.build_flexure`) with its label on a tab, if it fits."""
    t, w = shape.thickness_mm, shape.width_mm
    body = _box((0.0, -t / 2, -w / 2), (shape.total_length_mm, t / 2, w / 2))
    mark = flexure_label(shape, label)
    if mark is None:
        return _to_part(body, name, shape.total_length_mm * t * w)
    solid = Manifold.batch_boolean([body, *mark.cutters()], OpType.Subtract)
    return _to_part(solid, name, shape.total_length_mm * t * w - mark.area_mm2() * mark.depth_mm)


@dataclass(frozen=True)
class FrictionBlockShape:
    """The design's straight and switched links side by side along z, and a capstan drum on x = L.

    The straight link is centred at z = -(W/2 - overlap/2), the switched one at
    +(W/2 - overlap/2); the drum is a cylinder along +x on (y, z) = (0, 0),
    ending in a 45 degree flange that keeps the tendon on it.
    """

    straight: LinkShape
    switched: LinkShape
    drum_radius_mm: float
    drum_length_mm: float

    def __post_init__(self) -> None:
        _require_positive(self, ("drum_radius_mm", "drum_length_mm"))
        if (self.straight.length_mm, self.straight.height_mm, self.straight.width_mm) != \
                (self.switched.length_mm, self.switched.height_mm, self.switched.width_mm):
            raise GeometryError("FrictionBlockShape: the two links must have the same body")

    @property
    def z_offset_mm(self) -> float:
        return self.straight.width_mm / 2 - PAD_OVERLAP_MM / 2

    @property
    def flange_mm(self) -> float:
        return 2.0


def build_friction_block(shape: FrictionBlockShape, name: str) -> Part:
    """The friction block as one checked Part: both links united, the drum and its flange added."""
    from fabgen.geometry.measure import to_manifold

    links = [build_link(shape.straight, f"{name}-straight"), build_link(shape.switched, f"{name}-switched")]
    solids = [to_manifold(part.vertices_mm, part.faces).translate((0.0, 0.0, side * shape.z_offset_mm))
              for part, side in zip(links, (-1.0, 1.0))]
    L, R, f = shape.straight.length_mm, shape.drum_radius_mm, shape.flange_mm
    x_end = L + shape.drum_length_mm
    drum = _x_cylinder(L - PAD_OVERLAP_MM, x_end, 0.0, R)
    flange = [_x_cylinder(x_end - 1e-3, x_end + f, 0.0, R, R + f),
              _x_cylinder(x_end + f - 1e-3, x_end + f + 1.0, 0.0, R + f)]
    solid = Manifold.batch_boolean([*solids, drum, *flange], OpType.Add)
    body = shape.straight
    overlap = body.length_mm * body.height_mm * PAD_OVERLAP_MM
    a0, a1 = _polygon_area(R), _polygon_area(R + f)
    drum_volume = a0 * shape.drum_length_mm + f / 3 * (a0 + a1 + math.sqrt(a0 * a1)) + a1 * 1.0
    expected = sum(part.volume_mm3 for part in links) - overlap + drum_volume
    return _to_part(solid, name, expected)


def route_turning_rad(route_mm) -> float:
    """Total turning of a polyline (the capstan wrap a tendon along it has): sum of |bend| angles."""
    points = np.asarray(route_mm, dtype=float)
    steps = np.diff(points, axis=0)
    steps = steps[np.linalg.norm(steps, axis=1) > 1e-12]
    units = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    cosines = np.clip(np.sum(units[1:] * units[:-1], axis=1), -1.0, 1.0)
    return float(np.sum(np.arccos(cosines)))


def mass_properties(part: Part) -> tuple[float, np.ndarray]:
    """Volume (mm³) and centroid (mm) of a closed mesh (divergence theorem over its tetrahedra)."""
    v = part.vertices_mm[part.faces]
    volumes = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])) / 6.0
    total = float(volumes.sum())
    centroid = (volumes[:, None] * v.sum(axis=1)).sum(axis=0) / (4.0 * total)
    return total, centroid

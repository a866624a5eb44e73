"""manifold3d builders for the printable parts of a finger: TPU flexures and ABS links.

The shapes (:class:`~fabgen.geometry.shapes.FlexureShape`,
:class:`~fabgen.geometry.shapes.LinkShape`) and their frame are in
:mod:`fabgen.geometry.shapes`; this module turns them into checked meshes.
"""

from __future__ import annotations

import numpy as np
from manifold3d import Error, Manifold, OpType

from fabgen.enums import ChannelKind
from fabgen.errors import GeometryError
from fabgen.geometry.mesh import Part, canonical_order, check_part, make_part
from fabgen.geometry.shapes import CIRCULAR_SEGMENTS, FlexureShape, LinkShape, link_expected_volume_mm3

OVERSHOOT_MM = 0.5
"""How far every cutter reaches past the face it opens on, so no cut is coplanar with a face."""


# ---------------------------------------------------------------- primitives


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Manifold:
    """Axis-aligned box between two corners."""
    return Manifold.cube(tuple(b - a for a, b in zip(lo, hi))).translate(lo)


def _x_cylinder(x0: float, x1: float, y: float, r0: float, r1: float | None = None) -> Manifold:
    """Cylinder (or cone) along +x from x0 to x1 on the axis (y, z=0); radius r0 at x0, r1 at x1."""
    cylinder = Manifold.cylinder(x1 - x0, r0, r0 if r1 is None else r1, circular_segments=CIRCULAR_SEGMENTS)
    return cylinder.rotate((0.0, 90.0, 0.0)).translate((x0, y, 0.0))


def tube(points, radius: float, segments: int = CIRCULAR_SEGMENTS) -> Manifold:
    """Round tube along a polyline: a union of capsules (hulls of two spheres).

    ``points`` are (x, y) in the z = 0 plane or (x, y, z). The channel cutter
    and the tendon that validate passes through it are both this tube.
    """
    ball = Manifold.sphere(radius, segments)
    balls = [ball.translate((float(p[0]), float(p[1]), float(p[2]) if len(p) > 2 else 0.0))
             for p in points]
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
    """Polyline (x, y) of the channel axis of a crossing link, reaching past its open ends."""
    y0, y1 = s.entry_side * s.tendon_offset_mm, s.exit_side * s.tendon_offset_mm
    a = s.pocket_depth_mm
    return [(-OVERSHOOT_MM, y0), (a, y0), (s.length_mm - a, y1), (_channel_far_x(s), y1)]


def _channel_far_x(s: LinkShape) -> float:
    """x where the channel cutter stops: past the distal face, or half-way into the anchor pocket."""
    return s.length_mm - s.anchor_depth_mm / 2 if s.has_anchor else s.length_mm + OVERSHOOT_MM


def _channel(s: LinkShape) -> Manifold:
    """The tendon channel cutter: a straight cylinder, or a smooth tube that crosses sides."""
    r = s.channel_diameter_mm / 2
    if s.channel_kind is ChannelKind.STRAIGHT:
        return _x_cylinder(-OVERSHOOT_MM, _channel_far_x(s), s.entry_side * s.tendon_offset_mm, r)
    return tube(_channel_path(s), r)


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

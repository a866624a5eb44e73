"""manifold3d builders for the printable parts of a finger: TPU flexures and ABS links.

The shapes (:class:`~fabgen.geometry.shapes.FlexureShape`,
:class:`~fabgen.geometry.shapes.LinkShape`) and their frame are in
:mod:`fabgen.geometry.shapes`; this module turns them into checked meshes.
"""

from __future__ import annotations

import numpy as np
from manifold3d import CrossSection, Error, FillRule, Manifold, OpType

from fabgen.errors import GeometryError
from fabgen.geometry.channel import channel_path_mm, channel_section, section_polygon, trumpet_profile_mm
from fabgen.geometry.features import PIN_FLANK_DEG, Label, pin_positions_mm
from fabgen.geometry.mesh import Part, canonical_order, check_part, make_part
from fabgen.geometry.shapes import (CIRCULAR_SEGMENTS, FlexureShape, LinkShape, flexure_expected_volume_mm3,
                                    link_expected_volume_mm3)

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
    half_y, half_z = s.pocket_half_mm
    spans = [(-e, a)] * s.has_proximal_pocket + [(s.length_mm - a, s.length_mm + e)] * s.has_distal_pocket
    return [_box((x0, -half_y, -half_z), (x1, half_y, half_z)) for x0, x1 in spans]


def _channel_far_x(s: LinkShape) -> float:
    """x where the channel cutter stops: past the distal face, or half-way into the anchor pocket."""
    return s.length_mm - s.anchor_depth_mm / 2 if s.has_anchor else s.length_mm + OVERSHOOT_MM


def _extended_path(s: LinkShape) -> np.ndarray:
    """The channel's axis reaching OVERSHOOT_MM before the proximal face and past its far end."""
    path = np.array(channel_path_mm(s), dtype=float)
    path[0, 0] = -OVERSHOOT_MM
    path[-1, 0] = _channel_far_x(s)
    return path


def _frames(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents and in-plane normals at each vertex of a planar path (bisectors at bends)."""
    steps = np.diff(path, axis=0)
    steps /= np.linalg.norm(steps, axis=1, keepdims=True)
    tangents = np.vstack([steps[:1], steps[:-1] + steps[1:], steps[-1:]])
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    return tangents, np.stack([-tangents[:, 1], tangents[:, 0]], axis=1)


def swept(path: np.ndarray, section: np.ndarray) -> Manifold:
    """A section (u, v) swept along a planar path (x, y): u along the in-plane normal, v along z.

    Made as one mesh (rings of the section at every vertex, joined by
    quadrilaterals, closed by fans): a union of per-segment hulls costs 15 times
    as long (0.3 s for one crossing link, measured) and leaves seams. Valid
    while the path's bend radius exceeds the section's half-width.
    """
    from manifold3d import Mesh64

    _, normals = _frames(path)
    section = _ccw(section)
    m, k = len(section), len(path)
    rings = [np.column_stack([p + section[:, :1] * n, section[:, 1]]) for p, n in zip(path, normals)]
    vertices = np.vstack(rings)
    i = np.arange(m)
    j = (i + 1) % m
    sides = []
    for ring in range(k - 1):
        a, b = ring * m, (ring + 1) * m
        sides += [np.stack([a + i, b + j, a + j], axis=1), np.stack([a + i, b + i, b + j], axis=1)]
    fan = np.stack([np.zeros(m - 2, dtype=int), np.arange(2, m), np.arange(1, m - 1)], axis=1)
    faces = np.vstack(sides + [fan[:, ::-1], (k - 1) * m + fan])
    solid = Manifold(Mesh64(vert_properties=vertices, tri_verts=faces.astype(np.uint64)))
    if solid.status() != Error.NoError or solid.volume() <= 0:
        faces = faces[:, ::-1]
        solid = Manifold(Mesh64(vert_properties=vertices, tri_verts=faces.astype(np.uint64)))
    return solid


def _channel(s: LinkShape) -> Manifold:
    """The tendon channel cutter: a straight cylinder, or a section swept along its smooth path.

    A kinked channel (``bend_radius_mm`` 0) keeps its ball tube, whose capsules
    fill the corners a swept section would leave open.
    """
    r, stretch, flank = channel_section(s)
    path = _extended_path(s)
    if len(path) == 2:
        return _x_cylinder(float(path[0, 0]), float(path[1, 0]), float(path[0, 1]), r)
    if s.bend_radius_mm <= 0:
        return tube(path, r)
    return swept(path, section_polygon(r, stretch, flank))


#: a level channel's mouth chamfer is turned this much about the channel's axis, so that its facets
#: cross the bore's instead of meeting them along their edges (which leaves zero-area faces)
CHAMFER_TWIST_DEG = 1.0


def _frustum(x_wide: float, x_narrow: float, y: float, wide: float, narrow: float, stretch: float,
             flank: float) -> Manifold:
    """The hull of two teardrop sections across x (apex +z): a level channel's 45 degree mouth chamfer."""
    a, b = section_polygon(wide, stretch, flank), section_polygon(narrow, stretch, flank)
    points = [np.column_stack([np.full(len(p), x), p[:, 0], p[:, 1]]) for x, p in ((x_wide, a), (x_narrow, b))]
    return Manifold.hull_points(np.vstack(points)).rotate((CHAMFER_TWIST_DEG, 0.0, 0.0)).translate((0.0, y, 0.0))


def _mouth_chamfers(s: LinkShape) -> list[Manifold]:
    """45 degree chamfers where the channel meets an outer face (not inside the anchor pocket).

    Each reaches OVERSHOOT_MM outside the face and tapers a little below the
    channel's radius inside it, so it cuts the channel wall transversally. A
    level channel's chamfers are teardrops like it; the base's proximal mouth
    has its rounded exit instead (:func:`_exit_guide`).
    """
    if s.chamfer_mm == 0:
        return []
    r, stretch, flank = channel_section(s)
    k, e = s.chamfer_mm, OVERSHOOT_MM
    dip = r / 4
    wide, narrow = r + k + e, r - dip
    mouths = [(-e, k + dip, s.entry_side * s.tendon_offset_mm)] * (s.exit_guide is None)
    if not s.has_anchor:
        mouths.append((s.length_mm + e, s.length_mm - k - dip, s.exit_y_mm))
    if flank:
        return [_frustum(x_face, x_in, y, wide, narrow, stretch, flank) for x_face, x_in, y in mouths]
    return [_x_cylinder(min(x_face, x_in), max(x_face, x_in), y, *((wide, narrow) if x_face < x_in else (narrow, wide)))
            for x_face, x_in, y in mouths]


def _anchor(s: LinkShape) -> list[Manifold]:
    """The tip's termination pocket (a counterbore for a knot, or a crimp's sleeve), open on the distal face."""
    if not s.has_anchor:
        return []
    x0 = s.length_mm - s.anchor_depth_mm
    return [_x_cylinder(x0, s.length_mm + OVERSHOOT_MM, s.exit_y_mm, s.anchor_diameter_mm / 2)]


def _ccw(points: np.ndarray) -> np.ndarray:
    """A polygon counter-clockwise (manifold3d fills positive winding)."""
    x, y = points[:, 0], points[:, 1]
    return points if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0 else points[::-1]


def _prism(polygon: np.ndarray, length: float, frame: np.ndarray) -> Manifold:
    """A polygon in a plane (u, v) extruded ``length`` along w, placed by a proper 3 x 4 ``frame``."""
    return Manifold.extrude(CrossSection([_ccw(polygon)], FillRule.Positive), length).transform(frame)


def _pins(s: LinkShape) -> list[Manifold]:
    """A cross-pin hole along y through both walls of each pocket, a teardrop pointing up in print."""
    if s.pins is None:
        return []
    # circumscribed like the flexure's holes: a pin of the hole's own diameter passes
    u, v = section_polygon(s.pins.diameter_mm / 2 / np.cos(np.pi / CIRCULAR_SEGMENTS), 0.0, PIN_FLANK_DEG).T
    x, z = (u, v) if s.printed_on_side else (v, u)  # up in print: +z on its side, +x upright
    H, e = s.height_mm, OVERSHOOT_MM
    # the plane (x, -z) extruded along w -> y = w - H/2 - e: a proper rotation
    frame = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, -H / 2 - e], [0.0, -1.0, 0.0, 0.0]])
    prism = _prism(np.column_stack([x, -z]), H + 2 * e, frame)
    return [prism.translate((px, 0.0, s.pins.offset_mm)) for px in pin_positions_mm(s)]


def _mount(s: LinkShape) -> list[Manifold]:
    """The base's screw holes (along x from the proximal face) and nut traps with their slots."""
    m = s.mount
    if m is None:
        return []
    e, cutters = OVERSHOOT_MM, []
    far_y = m.slot_side * (s.height_mm / 2 + e)
    for z in m.positions_z_mm:
        hole = Manifold.cylinder(m.hole_depth_mm + e, m.hole_diameter_mm / 2, circular_segments=CIRCULAR_SEGMENTS)
        cutters.append(hole.rotate((0.0, 90.0, 0.0)).translate((-e, 0.0, z)))
        # the trap (hexagon) and its slot to the face, one polygon in the plane (y, z), extruded along x
        d, big, flats = m.slot_side, m.trap_flats_mm / np.sqrt(3), m.trap_flats_mm / 2
        trap = np.array([(-d * big, 0.0), (-d * big / 2, flats), (far_y, flats), (far_y, -flats),
                         (-d * big / 2, -flats)])
        frame = np.array([[0.0, 0.0, 1.0, m.nut_x_mm], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, z]])
        cutters.append(_prism(trap, m.trap_height_mm, frame))
    return cutters


#: how far short of the bore the rounded exit's cutter stops, mm (:func:`_exit_guide`)
TANGENT_GAP_MM = 0.01


def _exit_guide(s: LinkShape) -> list[Manifold]:
    """The base's rounded tendon exit: the arc profile revolved about the channel's axis."""
    guide = s.exit_guide
    if guide is None:
        return []
    r, e = s.channel_diameter_mm / 2, OVERSHOOT_MM
    profile = trumpet_profile_mm(r, guide.radius_mm, guide.growth_mm)
    # the arc meets the bore tangentially: stop it TANGENT_GAP_MM short of the bore and close the cutter
    # with a cone that crosses the bore's wall, so the two cutters never share a surface (their
    # tangent ring left zero-area faces on a large base)
    profile = profile[: max(2, int(np.count_nonzero(profile[:, 1] >= r + TANGENT_GAP_MM)))]
    depth = float(profile[-1, 0])
    outline = [(0.0, -e), (r + guide.growth_mm + e, -e)] + [(rho, x) for x, rho in profile]
    outline += [(r - r / 4, depth + r), (0.0, depth + r)]
    solid = CrossSection([np.array(outline)], FillRule.Positive).revolve(CIRCULAR_SEGMENTS)
    return [solid.rotate((0.0, 90.0, 0.0)).translate((0.0, s.entry_side * s.tendon_offset_mm, 0.0))]


def _labels(labels) -> list[Manifold]:
    """Each label's text (and arrow) extruded from its cached section, depth_mm into its face."""
    from fabgen.geometry.text import label_section

    cutters = []
    for label in labels:
        section = label_section(label.text, label.em_mm, label.arrow_mm)
        prism = Manifold.extrude(section, label.depth_mm + OVERSHOOT_MM)
        normal = label.normal
        origin = np.asarray(label.centre_mm) - label.depth_mm * normal
        frame = np.column_stack([label.right, label.up, normal, origin])
        cutters.append(prism.transform(frame))
    return cutters


def label_area_mm2(label: Label) -> float:
    """Area of a label's section (its text and arrow), from the cached outlines."""
    from fabgen.geometry.text import label_section

    return float(label_section(label.text, label.em_mm, label.arrow_mm).area())


def label_cut(label: Label) -> tuple[float, np.ndarray]:
    """The volume (mm³) a label removes from its face and that volume's centroid (mm, the part's
    frame): its section's area and centroid, ``depth_mm`` deep, centred ``depth_mm / 2`` under the face."""
    from fabgen.geometry.fill import area_and_moment
    from fabgen.geometry.text import label_section

    area, (mx, my) = area_and_moment(label_section(label.text, label.em_mm, label.arrow_mm))
    in_face = (np.asarray(label.right) * mx + np.asarray(label.up) * my) / area if area > 0 else 0.0
    centroid = np.asarray(label.centre_mm, dtype=float) - 0.5 * label.depth_mm * label.normal + in_face
    return area * label.depth_mm, centroid


def _flexure_pins(s: FlexureShape) -> list[Manifold]:
    """Round pin holes through each tab (vertical in print), at both ±offset."""
    if s.pins is None:
        return []
    t, e, p = s.thickness_mm, OVERSHOOT_MM, s.pins
    # circumscribed: the facets lie on the pin's circle, so the line-to-line hole takes the pin
    radius = p.tab_diameter_mm / 2 / np.cos(np.pi / CIRCULAR_SEGMENTS)
    hole = Manifold.cylinder(t + 2 * e, radius, circular_segments=CIRCULAR_SEGMENTS)
    along_y = hole.rotate((-90.0, 0.0, 0.0)).translate((0.0, -t / 2 - e, 0.0))
    xs = (s.tab_mm - p.inset_mm, s.tab_mm + s.length_mm + p.inset_mm)
    return [along_y.translate((x, 0.0, z)) for x in xs for z in (-p.offset_mm, p.offset_mm)]


# ---------------------------------------------------------------- builders


#: a face is a sliver when its least altitude is below this share of the part's reach (its largest
#: |coordinate| plus its diagonal, which bounds its coordinates in any print placement): an STL
#: (float32) rounds each coordinate by up to 2^-24 of it, so rounding shifts an altitude by less
#: than 3.5 x 2^-24 of the reach, under this bound, and no face thicker than it can lose its area
#: in the file (the property run found needles 1.3e-7 mm thin, at 30 mm, that did)
SLIVER_REACH_FRAC = 2.0**-22


#: the farthest a surface may move to simplify slivers away, mm
SLIVER_SIMPLIFY_MAX_MM = 1e-3


def sliver_tolerance_mm(vertices: np.ndarray) -> float:
    """The least altitude a face of this mesh keeps (:data:`SLIVER_REACH_FRAC` of its reach), mm."""
    reach = float(np.max(np.abs(vertices))) + float(np.linalg.norm(np.ptp(vertices, axis=0)))
    return SLIVER_REACH_FRAC * reach


def _arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    mesh = solid.to_mesh64()
    return np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3], np.asarray(mesh.tri_verts, dtype=np.int64)


def _has_slivers(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether any face's least altitude (twice its area over its longest edge) is below
    :func:`sliver_tolerance_mm`."""
    from fabgen.geometry.mesh import face_areas

    corners = vertices[faces]
    longest = np.max(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2), axis=1)
    return bool(np.any(2.0 * face_areas(vertices, faces) < sliver_tolerance_mm(vertices) * longest))


def _check_float32(vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    """A thin face that no simplification removes (a needle manifold3d keeps on a sharp edge) is
    let through when float32 keeps its area (the bound above is sufficient, not necessary)."""
    from fabgen.geometry.mesh import mesh_topology

    if not _has_slivers(vertices, faces):
        return
    if mesh_topology(vertices.astype(np.float32).astype(np.float64), faces).degenerate_faces:
        raise GeometryError(f"part {name!r}: faces thinner than {sliver_tolerance_mm(vertices):.2g} mm "
                            "remain after simplification and vanish in float32 (an STL)")


def _to_part(solid: Manifold, name: str, expected_volume_mm3: float) -> Part:
    """Check manifold3d's status, extract a canonical float64 mesh and validate it."""
    status = solid.status()
    if status != Error.NoError:
        raise GeometryError(f"part {name!r}: manifold3d reported {status.name}")
    if solid.is_empty():
        raise GeometryError(f"part {name!r}: the boolean result is empty")
    vertices, faces = _arrays(solid)
    if _has_slivers(vertices, faces):
        # a boolean's surfaces met almost along an edge and left a needle or a cap: manifold3d's
        # simplification collapses and swaps them away, moving no surface by more than that tolerance
        # (about 0.02 µm for a 40 mm part); a sliver that outlives it is tried at up to 1 µm,
        # still nothing a nozzle sees, before the part is refused
        tolerance = sliver_tolerance_mm(vertices)
        while True:
            vertices, faces = _arrays(solid.simplify(tolerance))
            if not _has_slivers(vertices, faces) or tolerance >= SLIVER_SIMPLIFY_MAX_MM:
                break
            tolerance = min(4 * tolerance, SLIVER_SIMPLIFY_MAX_MM)
        _check_float32(vertices, faces, name)
    part = make_part(name, *canonical_order(vertices, faces), expected_volume_mm3)
    check_part(part)
    return part


def build_flexure(shape: FlexureShape, name: str) -> Part:
    """Build the flexure plate (its pin holes and labels cut) as a checked Part."""
    t, w = shape.thickness_mm, shape.width_mm
    solid = _box((0.0, -t / 2, -w / 2), (shape.total_length_mm, t / 2, w / 2))
    cutters = _flexure_pins(shape) + _labels(shape.labels)
    if cutters:
        solid = Manifold.batch_boolean([solid, *cutters], OpType.Subtract)
    labels = sum(label_area_mm2(label) * label.depth_mm for label in shape.labels)
    return _to_part(solid, name, flexure_expected_volume_mm3(shape) - labels)


def build_link(shape: LinkShape, name: str) -> Part:
    """Build a link (body minus pockets, channel, chamfers, anchor and assembly features) as a checked Part."""
    L, H, W = shape.length_mm, shape.height_mm, shape.width_mm
    body = _box((0.0, -H / 2, -W / 2), (L, H / 2, W / 2))
    labels = (shape.label,) if shape.label is not None else ()
    cutters = (_pockets(shape) + [_channel(shape)] + _mouth_chamfers(shape) + _anchor(shape) + _pins(shape)
               + _mount(shape) + _exit_guide(shape) + _labels(labels))
    solid = Manifold.batch_boolean([body, *cutters], OpType.Subtract)
    label_volume = sum(label_area_mm2(label) * label.depth_mm for label in labels)
    return _to_part(solid, name, link_expected_volume_mm3(shape) - label_volume)

"""The assembly sheet and scene of a finger, drawn from its manifest and its parts' meshes.

:func:`assembly_sheet` makes ``assembly.html`` (every build): the bill of
materials and the numbered steps of the manifest, each with a drawing made
from the meshes (:mod:`fabgen.geometry.views`: sections and projected
outlines, placed by the finger's kinematic chain, exploded along the finger
where parts go together). :func:`assembly_scene` makes ``assembly.glb``
(with the report): the assembled finger at rest and at full force.
"""

from __future__ import annotations

import math

import numpy as np

from .enums import PartRole, Side
from .export.assembly_html import Drawing, Note, Shape2D, Sheet, Step, export_assembly_html
from .manifest import FingerManifest, PartRecord, coupon_parts

GAP_MM = 8.0  # between the parts of an exploded view


def _moved(polygons, x: float, y: float, theta: float = 0.0) -> tuple[np.ndarray, ...]:
    c, s = math.cos(theta), math.sin(theta)
    rotation = np.array([[c, -s], [s, c]])
    return tuple(np.asarray(p)[:, :2] @ rotation.T + np.array([x, y]) for p in polygons)


class _Views:
    """Each part's views, made once: its z = 0 cutaway, top outline and labelled face."""

    def __init__(self, manifest: FingerManifest, meshes: dict):
        from .geometry import views
        from .geometry.measure import to_manifold

        self.views, self.to_manifold, self.meshes, self.cache, self.solids = views, to_manifold, meshes, {}, {}
        self.parts = {p.stem: p for p in manifest.parts}

    def solid(self, stem: str):
        """The part's mesh as a manifold3d solid, made once: every view turns it."""
        if stem not in self.solids:
            self.solids[stem] = self.to_manifold(*self.meshes[stem])
        return self.solids[stem]

    def _get(self, stem: str, kind: str):
        key = (stem, kind)
        if key not in self.cache:
            v = self.solid(stem)
            s = self.parts[stem].shape
            frames = self.views.FRAMES
            if kind == "cut":
                self.cache[key] = self.views.section(v, frames["side"], 0.0)
            elif kind == "top":
                self.cache[key] = self.views.outline(v, frames["top"])
            elif kind == "side":
                self.cache[key] = self.views.outline(v, frames["side"])
            elif kind == "face":  # the labelled face, cut half the label's depth in
                if hasattr(s, "labels"):
                    depth = s.labels[0].depth_mm if s.labels else 0.0
                    self.cache[key] = self.views.section(v, frames["top"], s.thickness_mm / 2 - depth / 2)
                else:
                    depth = s.label.depth_mm if s.label is not None else 0.0
                    self.cache[key] = self.views.section(v, frames["side"], s.width_mm / 2 - depth / 2)
            elif kind == "front":  # the proximal face, cut just inside it: blind holes show too
                self.cache[key] = self.views.section(v, frames["front"], -0.5)
        return self.cache[key]

    def cut(self, stem: str):
        return self._get(stem, "cut")

    def top(self, stem: str):
        return self._get(stem, "top")

    def side(self, stem: str):
        return self._get(stem, "side")

    def face(self, stem: str):
        return self._get(stem, "face")

    def front(self, stem: str):
        return self._get(stem, "front")


def _css(part: PartRecord) -> str:
    if part.role in (PartRole.FLEXURE,) or part.material.value == "TPU":
        return "tpu"
    return "crossing" if part.channel is not None and part.channel.value == "crossing" else "abs"


def _poses(manifest: FingerManifest, angle_rad) -> tuple[list, list]:
    """Per link (base first) and per flexure, the pose (x, y, θ) of its local frame in the finger frame."""
    from .mechanics.chain import Chain

    links, flexures = manifest.link_parts, manifest.flexure_parts
    chain = Chain.of([f.shape.length_mm for f in flexures], 0.0, [k.shape.length_mm for k in links[1:]])
    points, heading = chain.poses_mm(np.asarray(angle_rad, dtype=float)[None, :])
    points, heading = points[0], heading[0]
    link_poses = [(-links[0].shape.length_mm, 0.0, 0.0)]
    link_poses += [(points[2 * k - 1][0], points[2 * k - 1][1], heading[2 * k - 1]) for k in range(1, len(links))]
    flex_poses = []
    for j, f in enumerate(flexures, start=1):
        p, t = points[2 * j - 2], heading[2 * j - 2]
        flex_poses.append((p[0] - f.shape.tab_mm * math.cos(t), p[1] - f.shape.tab_mm * math.sin(t), t))
    return link_poses, flex_poses


def _route(part: PartRecord, pose) -> np.ndarray:
    return _moved([np.array(part.tendon_route_mm)[:, :2]], *pose)[0]


def _arrow(x0: float, y0: float, x1: float, y1: float, size: float = 2.5) -> Shape2D:
    d = np.array([x1 - x0, y1 - y0])
    d /= np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    tip = np.array([x1, y1])
    head = np.array([tip, tip - size * d + 0.5 * size * n, tip - size * d - 0.5 * size * n])
    return Shape2D((np.array([[x0, y0], tip - size * d]), head), "guide", closed=False)


# ---------------------------------------------------------------- the drawings

def _joint_frames(manifest, link_poses) -> list:
    """Per joint, the frame of its proximal link's distal face (where its flexure's free length starts)."""
    frames = [(0.0, 0.0, 0.0)]
    for part, (x, y, t) in zip(manifest.link_parts[1:-1], link_poses[1:-1]):
        frames.append((x + part.shape.length_mm * math.cos(t), y + part.shape.length_mm * math.sin(t), t))
    return frames


def _bent(polygons, length_mm: float, tab_mm: float, angle_rad: float) -> list[np.ndarray]:
    """A flexure's section polygons (its frame, x = 0 at its proximal end) bent like the flexure."""
    out = []
    for p in polygons:
        p = np.asarray(p, dtype=float)
        s = p[:, 0] - tab_mm
        along = np.clip(s, 0.0, length_mm)
        heading = angle_rad * along / length_mm
        arc_x, arc_y = along * np.sinc(heading / np.pi), along * 0.5 * heading * np.sinc(heading / (2 * np.pi)) ** 2
        beyond, c, sn = s - along, np.cos(heading), np.sin(heading)
        out.append(np.column_stack([arc_x + beyond * c - p[:, 1] * sn, arc_y + beyond * sn + p[:, 1] * c]))
    return out


def _assembled(manifest, views: _Views, angle_rad, kind: str = "cut") -> tuple[list, list]:
    """Shapes of the assembled finger at joint angles ``angle_rad``, and its tendon's route.

    ``kind``: ``"cut"`` through its middle (z = 0), or ``"side"``: its outline seen from +z.
    """
    link_poses, _ = _poses(manifest, angle_rad)
    shapes, route = [], []
    view = views.cut if kind == "cut" else views.side
    for part, frame, q in zip(manifest.flexure_parts, _joint_frames(manifest, link_poses), angle_rad):
        bent = _bent(view(part.stem), part.shape.length_mm, part.shape.tab_mm, float(q))
        shapes.append(Shape2D(_moved(bent, *frame), "tpu"))
    for part, pose in zip(manifest.link_parts, link_poses):
        shapes.append(Shape2D(_moved(view(part.stem), *pose), _css(part)))
        route.append(_route(part, pose))
    return shapes, route


def _tendon(route: list) -> Shape2D:
    return Shape2D((np.vstack(route),), "tendon", closed=False)


def coupon_drawing(manifest, views: _Views) -> Drawing:
    block, tab = coupon_parts(manifest)
    top_tab = views.face(tab.stem) if tab.shape.labels else views.top(tab.stem)
    length = tab.shape.total_length_mm
    shapes = [Shape2D(_moved(top_tab, -length - GAP_MM, 0.0), "tpu"),
              Shape2D(_moved(views.top(block.stem), 0.0, 0.0), "abs"),
              _arrow(-GAP_MM + 1.0, 14.0, -1.0, 14.0)]
    pins = block.shape.pins
    notes = [Note(-length / 2 - GAP_MM, -15.0, "TPU tab (top)", "small"),
             Note(block.shape.length_mm / 2, -15.0, "ABS pocket (top)", "small"),
             Note(-GAP_MM / 2, 16.0, "push in", "blue small")]
    if pins is not None:
        shapes.append(Shape2D((_circle(pins.inset_mm, -pins.offset_mm, pins.pin_diameter_mm / 2),), "pin"))
        notes.append(Note(pins.inset_mm, -pins.offset_mm - 3.2, "pin", "small"))
    return Drawing("coupon", "The fit coupon from above: the tab, and the pocket it goes into (blue: the pin).",
                   tuple(shapes), tuple(notes))


def _circle(x: float, y: float, r: float, n: int = 24) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)


#: an exploded view starts a new row past this width (mm), so its labels stay large enough to read
ROW_MM = 120.0


def flexures_drawing(manifest, views: _Views) -> Drawing:
    """Exploded from above: link, flexure (its labels cut), link, ... in rows, with what goes where."""
    shapes, notes, x, y = [], [], 0.0, 0.0
    links, flexures = manifest.link_parts, manifest.flexure_parts
    half = max(p.shape.width_mm for p in links) / 2
    for k, link in enumerate(links):
        if x > ROW_MM and k < len(links) - 1:  # a new row, which begins with the link this one ends on
            shapes.append(Shape2D(_moved(views.top(link.stem), x, y), _css(link)))
            notes.append(Note(x + link.shape.length_mm / 2, y - half - 4.0, f"link {link.module}", "big"))
            x, y = 0.0, y - 2 * half - 18.0
        shapes.append(Shape2D(_moved(views.top(link.stem), x, y), _css(link)))
        notes.append(Note(x + link.shape.length_mm / 2, y - half - 4.0, f"link {link.module}", "big"))
        x += link.shape.length_mm + GAP_MM
        if k < len(flexures):
            x = _flexure_in_row(shapes, notes, views, flexures[k], x, y, half)
    return Drawing("flexures", "Exploded from above, base first: each flexure (orange, its labels cut into its "
                   "tabs) between the two links it joins, its numbered tab toward the base; arrows show which "
                   "way its tabs go.", tuple(shapes), tuple(notes))


def _flexure_in_row(shapes, notes, views, f, x: float, y: float, half: float) -> float:
    shapes.append(Shape2D(_moved(views.face(f.stem), x, y), "tpu"))
    length = f.shape.total_length_mm
    shapes += [_arrow(x - 1.0, y + half + 3.0, x - GAP_MM + 1.0, y + half + 3.0),
               _arrow(x + length + 1.0, y + half + 3.0, x + length + GAP_MM - 1.0, y + half + 3.0)]
    notes.append(Note(x + length / 2, y - half - 4.0, f"joint {f.module}: {f.infill_pct:g} %", "blue"))
    return x + length + GAP_MM


def pins_drawing(manifest, views: _Views) -> Drawing:
    link_poses, flex_poses = _poses(manifest, np.zeros(manifest.modules))
    shapes, notes = [], []
    for part, pose in zip(manifest.flexure_parts, flex_poses):
        shapes.append(Shape2D(_moved(views.top(part.stem), pose[0], 0.0), "tpu"))
    for part, pose in zip(manifest.link_parts, link_poses):
        shapes.append(Shape2D(_moved(views.top(part.stem), pose[0], 0.0), _css(part)))
        s = part.shape
        if s.pins is None:
            continue
        xs = [s.pins.inset_mm] * s.has_proximal_pocket + [s.length_mm - s.pins.inset_mm] * s.has_distal_pocket
        for x in xs:
            shapes.append(Shape2D((_circle(pose[0] + x, -s.pins.offset_mm, s.pins.pin_diameter_mm / 2),), "pin"))
    half = manifest.link_parts[0].shape.width_mm / 2
    notes.append(Note(0.0, -half - 4.0, "blue: a pin through each pocket, across the link (into the page)", "",
                      "start"))
    return Drawing("pins", "The assembled finger from above: every pin (blue) goes straight through the link "
                   "and the flexure's tab inside it.", tuple(shapes), tuple(notes))


def routing_drawing(manifest, views: _Views) -> Drawing:
    shapes, route = _assembled(manifest, views, np.zeros(manifest.modules))
    shapes.append(_tendon(route))
    link_poses, _ = _poses(manifest, np.zeros(manifest.modules))
    notes = []
    height = max(p.shape.height_mm for p in manifest.link_parts) / 2
    for joint, pose in zip(manifest.joints, link_poses[1:]):
        straight = joint.routing is Side.STRAIGHT
        y = height + 3.0 if straight else -height - 5.0
        notes.append(Note(pose[0] - 6.5, y, f"J{joint.index} {joint.routing.label}", "red small"))
    for part, pose in zip(manifest.link_parts, link_poses):
        notes.append(Note(pose[0] + part.shape.length_mm / 2, -1.0, str(part.module), "big"))
    return Drawing("routing", "Cut through the middle, seen from the numbered side: the tendon (red) runs on "
                   "the +y side at straight joints and on the -y side at switched ones; crossing links "
                   "(orange-brown) carry it across.", tuple(shapes), tuple(notes))


def mount_drawing(manifest, views: _Views) -> Drawing:
    base = manifest.link_parts[0]
    s, m = base.shape, base.shape.mount
    front = views.front(base.stem)
    shapes = [Shape2D(front, "abs")]
    notes = [Note(0.0, -s.height_mm / 2 - 4.0, "proximal face (mounting side)", "small")]
    offset = s.width_mm + GAP_MM + 6.0
    z = m.positions_z_mm[-1]
    section = views.views.section(views.solid(base.stem), views.views.FRAMES["side"], z)
    shapes.append(Shape2D(_moved(section, offset, 0.0), "abs"))
    plate = manifest_plate_mm(manifest)
    shapes.append(Shape2D((np.array([[offset - plate, -s.height_mm / 2], [offset, -s.height_mm / 2],
                                      [offset, s.height_mm / 2], [offset - plate, s.height_mm / 2]]),), "cut"))
    screw = m.screw_length_mm
    shapes.append(Shape2D((np.array([[offset - plate - 2.5, -m.screw_diameter_mm],
                                      [offset - plate, -m.screw_diameter_mm], [offset - plate, m.screw_diameter_mm],
                                      [offset - plate - 2.5, m.screw_diameter_mm]]),
                           np.array([[offset - plate, -m.screw_diameter_mm / 2],
                                     [offset - plate + screw, -m.screw_diameter_mm / 2],
                                     [offset - plate + screw, m.screw_diameter_mm / 2],
                                     [offset - plate, m.screw_diameter_mm / 2]])), "hardware"))
    x0 = offset + m.nut_x_mm
    flats = m.nut_flats_mm / math.sqrt(3)
    shapes.append(Shape2D((np.array([[x0, -flats], [x0 + m.nut_height_mm, -flats], [x0 + m.nut_height_mm, flats],
                                     [x0, flats]]),), "hardware"))
    y_slot = m.slot_side * (s.height_mm / 2 + 4.0)
    shapes.append(_arrow(x0 + m.nut_height_mm / 2, y_slot, x0 + m.nut_height_mm / 2, m.slot_side * flats))
    notes += [Note(offset + s.length_mm / 2, -s.height_mm / 2 - 4.0, f"cut through a screw: {m.screw} × {screw:g}",
                   "small"),
              Note(offset - plate / 2, -s.height_mm / 2 - 8.0, "your plate", "small"),
              Note(x0 + 6.0, y_slot, "nut in", "blue small", "start")]
    return Drawing("mount", "The base: its mounting face (left) and cut through a screw (right), with the "
                   "screw, the nut in its trap and your mount plate (grey).", tuple(shapes), tuple(notes))


def manifest_plate_mm(manifest) -> float:
    """The mount plate's thickness the screws were chosen for (screw length less what sits in the base)."""
    m = manifest.link_parts[0].shape.mount
    from .geometry.layout import SCREW_END_ROOM_MM

    return m.screw_length_mm - (m.hole_depth_mm - SCREW_END_ROOM_MM)


def threading_drawing(manifest, views: _Views) -> Drawing:
    shapes, route = _assembled(manifest, views, np.zeros(manifest.modules))
    path = np.vstack(route)
    shapes.append(_tendon(route))
    tip = manifest.link_parts[-1]
    link_poses, _ = _poses(manifest, np.zeros(manifest.modules))
    end = link_poses[-1][0] + tip.shape.length_mm - tip.shape.anchor_depth_mm / 2
    knot = tip.shape.anchor_diameter_mm / 2 - 0.25
    shapes.append(Shape2D((_circle(end, tip.shape.exit_y_mm, knot),), "tendon"))
    y = path[0, 1]
    notes = [Note(end, tip.shape.exit_y_mm + 4.5, str(manifest.tendon.termination), "red small"),
             Note(path[0, 0] - 12.0, y + 2.5, "to the actuator", "red small")]
    x_mid = (path[0, 0] + end) / 2
    shapes += [_arrow(end - 4.0, y + 6.0, x_mid, y + 6.0), _arrow(path[0, 0] + 4.0, y, path[0, 0] - 10.0, y)]
    notes.append(Note(x_mid + 10.0, y + 7.5, "thread from the tip toward the base", "blue small"))
    return Drawing("threading", "Cut through the middle: the tendon (red) from its termination in the tip's "
                   "counterbore through every channel to the base's rounded exit.", tuple(shapes), tuple(notes))


def _band(points: np.ndarray, radius: float) -> np.ndarray:
    """A polyline widened by ``radius`` on both sides, with round ends (one polygon)."""
    points = np.asarray(points, dtype=float)
    steps = np.diff(points, axis=0)
    steps /= np.maximum(np.linalg.norm(steps, axis=1, keepdims=True), 1e-12)
    tangent = np.vstack([steps[:1], steps[:-1] + steps[1:], steps[-1:]])
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    start, end = math.atan2(normal[0, 1], normal[0, 0]), math.atan2(normal[-1, 1], normal[-1, 0])
    cap_end = [points[-1] + radius * np.array([math.cos(a), math.sin(a)]) for a in np.linspace(end, end - math.pi, 9)]
    cap_start = [points[0] + radius * np.array([math.cos(a), math.sin(a)])
                 for a in np.linspace(start + math.pi, start, 9)]
    return np.vstack([points + radius * normal, cap_end, (points - radius * normal)[::-1], cap_start])


def ruler_drawing(manifest, views: _Views) -> Drawing:
    """1:1: the finger's outline at rest and at the three forces, and where its tip must land."""
    angles = np.array(manifest.prediction.joint_angles_rad)
    forces = np.array(manifest.prediction.force_n)
    shapes, notes = [], []
    for point in manifest.ruler_check.points:
        q = np.array([np.interp(point.force_n, forces, angles[:, j]) for j in range(angles.shape[1])])
        outline, _ = _assembled(manifest, views, q, "side")
        shapes += [Shape2D(s.polygons, "pose") for s in outline]
        shapes.append(Shape2D((_band(np.array(point.band_mm), point.tolerance_mm),), "target"))
        x, y = point.fingertip_mm
        shapes.append(Shape2D((_circle(x, y, 0.6),), "pin"))
        notes.append(Note(x + point.tolerance_mm + 2.0, y, f"{point.mass_g:.0f} g: ({x:.0f}, {y:.0f})", "",
                          "start"))
    rest, _ = _assembled(manifest, views, np.zeros(manifest.modules), "side")
    shapes += rest
    length = manifest.link_parts[0].shape.length_mm
    far = max(max(p.fingertip_mm[0] for p in manifest.ruler_check.points), manifest.link_parts[-1].shape.length_mm)
    shapes.append(Shape2D((np.array([[-length, 0.0], [far + 10.0, 0.0]]), np.array([[0.0, -5.0], [0.0, 5.0]])),
                          "axis", closed=False))
    notes.append(Note(0.0, -12.0, "origin: the middle of the base's distal face", "small"))
    return Drawing("ruler", "Full size (print at 100 %, landscape): the finger at rest (filled) and under each mass "
                   "(outlines); its tip must land in the green band of that mass (the blue dot: exactly as "
                   "designed).", tuple(shapes), tuple(notes), full_size=True)


DRAWINGS = {"coupon": coupon_drawing, "flexures": flexures_drawing, "pins": pins_drawing,
            "routing": routing_drawing, "mount": mount_drawing, "threading": threading_drawing,
            "ruler": ruler_drawing}


def _bom_rows(manifest: FingerManifest) -> tuple[tuple[str, ...], ...]:
    rows = []
    for item in manifest.bom:
        plate = item.plate or (f"parts/{item.item}.stl (on its own)" if item.kind == "printed" else "")
        rows.append((item.item, str(item.quantity), item.description, item.material, plate,
                     "" if item.infill_pct is None else f"{item.infill_pct:g} %",
                     "slice to know" if item.kind == "printed" and item.print_time_s is None else
                     ("" if item.print_time_s is None else f"{item.print_time_s / 60:.0f} min")))
    return tuple(rows)


def assembly_sheet(manifest: FingerManifest, meshes: dict) -> bytes:
    """``assembly.html`` of one finger; ``meshes``: each part's (vertices, faces) in its own frame, by stem."""
    views = _Views(manifest, meshes)
    steps = tuple(Step(s.number, s.title, s.text, s.drawing) for s in manifest.assembly)
    drawings = {name: DRAWINGS[name](manifest, views) for name in dict.fromkeys(s.drawing for s in steps)}
    play = manifest.play
    fit = (f"Joint play from the fit: at most {max(play.per_joint_rad):.4f} rad per joint; it can move the "
           f"fingertip {play.tip_at_rest_mm:.2f} mm at rest and {play.tip_at_full_force_mm:.2f} mm at full force."
           if max(play.per_joint_rad) > 0 else
           "Joint play from the fit: none (the tabs fit their slots' thickness with no clearance).")
    summary = (f"{manifest.modules} joints, tendon force {manifest.actuation.force_needed_at_last_sample_n:.3g} N "
               f"at full curl; tendon: {manifest.tendon.material}, {manifest.tendon.diameter_mm:g} mm, cut "
               f"{manifest.tendon.cut_length_mm:.0f} mm.",
               fit + ("" if play.pin_limit_per_joint_rad is None else
                                f" However loose the slots print, the pins keep each joint within "
                                f"{max(play.pin_limit_per_joint_rad):.4f} rad ({play.pin_limit_tip_at_rest_mm:.1f} mm "
                                "at the tip at rest)."))
    terms = "; ".join(f"{t.name} {t.length_mm:.1f} mm" for t in manifest.tendon.cut_length_terms)
    footer = (f"Tendon cut length = {terms}.",
              f"Made by fabgen from {manifest.design.file} (sha256 {manifest.design.sha256[:12]}). Lengths in mm.")
    sheet = Sheet(title=f"Assembling {manifest.design.name} / {manifest.finger}", summary=summary,
                  bom_header=("item", "qty", "what", "material", "print on", "infill", "print time"),
                  bom_rows=_bom_rows(manifest), bom_numeric=(1,), steps=steps, drawings=drawings, footer=footer)
    return export_assembly_html(sheet)


# ---------------------------------------------------------------- the scene

def assembly_scene(manifest: FingerManifest, meshes: dict) -> bytes:
    """``assembly.glb``: the assembled finger at rest and, beside it (+z), at full force."""
    from .export.glb import SceneNode, export_glb
    from .geometry.views import bent_flexure

    nodes = []
    full = np.array(manifest.prediction.joint_angles_rad)[-1]
    shift = 2 * max(p.shape.width_mm for p in manifest.link_parts)
    for group, q, z in (("rest", np.zeros(manifest.modules), 0.0), ("full force", full, shift)):
        link_poses, _ = _poses(manifest, q)
        joint_frames = _joint_frames(manifest, link_poses)
        for part, pose in zip(manifest.link_parts, link_poses):
            v, f = meshes[part.stem]
            nodes.append(SceneNode(part.stem, _placed3d(v, pose, z), f, "ABS", group))
        for j, part in enumerate(manifest.flexure_parts):
            v, f = meshes[part.stem]
            bent, faces = bent_flexure(v, f, part.shape.length_mm, part.shape.tab_mm, float(q[j]))
            nodes.append(SceneNode(part.stem, _placed3d(bent, joint_frames[j], z), faces, "TPU", group))
    return export_glb(nodes)


def _placed3d(vertices: np.ndarray, pose, z: float) -> np.ndarray:
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    v = np.asarray(vertices, dtype=float)
    return np.column_stack([x + c * v[:, 0] - s * v[:, 1], y + s * v[:, 0] + c * v[:, 1], v[:, 2] + z])

"""Checks of what ``fabgen build`` writes: meshes, dimensions, walls, tendon path, fit, motion.

:func:`validate_files` judges a build's files (relative path -> bytes) against
the manifests among them, measuring the meshes themselves (rays, manifold3d
booleans), so a part edited or broken after the build is caught. Every check
gives a :class:`CheckResult` with what was measured and what was required.
``fabgen build`` runs the same checks before it writes anything; ``fabgen
validate`` runs them on a folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Iterator, Mapping

import numpy as np

from .enums import PartRole, PrintMaterial, Side, Slicer
from .errors import FabgenError, ValidationInputError
from .manifest import FingerManifest, PartRecord, PlateRecord, read_manifest

#: largest relative difference of bounds and volume from the manifest's
DIMENSION_TOLERANCE_FRAC = 1e-3
#: how far a measured fit clearance may be from the design's (mesh tolerance), mm
FIT_TOLERANCE_MM = 0.01
#: material volume below which two solids count as not touching (float32 round-off), mm³
CONTACT_VOLUME_MM3 = 1e-3


@dataclass(frozen=True)
class CheckResult:
    """One check of one part (or joint, or plate)."""

    finger: str
    item: str  # part file stem, "joint-03" or a plate file name
    check: str  # e.g. "mesh.closed", "wall.channel"
    passed: bool
    measured: str
    required: str
    figures: Mapping[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"finger": self.finger, "item": self.item, "check": self.check,
                "passed": self.passed, "measured": self.measured, "required": self.required,
                "figures": dict(self.figures)}


@dataclass(frozen=True)
class ValidationReport:
    results: tuple[CheckResult, ...]

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if not r.passed)

    @property
    def passed(self) -> bool:
        return not self.failures

    def ordered(self) -> tuple[CheckResult, ...]:
        """Failures first, then the rest, each in check order."""
        return self.failures + tuple(r for r in self.results if r.passed)

    def as_dict(self) -> dict:
        return {"passed": self.passed, "checks": len(self.results),
                "failures": len(self.failures), "results": [r.as_dict() for r in self.ordered()]}


def _mm(value: float) -> str:
    return "none" if not math.isfinite(value) else f"{value:.4g} mm"


# ---------------------------------------------------------------- finger model from the files

@dataclass(frozen=True, eq=False)
class _Part:
    record: PartRecord  # what the manifest says about the part
    vertices: np.ndarray  # the STL's mesh, back in the part's local frame
    faces: np.ndarray

    @property
    def stem(self) -> str:
        return self.record.stem

    @property
    def shape(self):
        return self.record.shape


def _load_finger(prefix: str, files: Mapping[str, bytes]) -> tuple[FingerManifest, dict[str, _Part]]:
    """A finger's manifest and its parts' meshes (in their local frames), by file stem."""
    from .export.stl import read_stl

    manifest = read_manifest(files[f"{prefix}manifest.json"], f"{prefix}manifest.json")
    parts = {}
    for record in manifest.parts:
        path = f"{prefix}{record.file}"
        if path not in files:
            raise ValidationInputError(f"{path}: listed in the manifest but missing")
        try:
            vertices, faces = read_stl(files[path])
        except FabgenError as error:
            raise ValidationInputError(f"{path}: {error}") from None
        transform = np.array(record.print_transform)  # STLs are stored in print orientation
        parts[record.stem] = _Part(record, (vertices - transform[:3, 3]) @ transform[:3, :3], faces)
    return manifest, parts


# ---------------------------------------------------------------- per-part checks

def _mesh_checks(part: _Part) -> Iterator[tuple]:
    from .geometry.measure import inspect_mesh

    r = inspect_mesh(part.vertices, part.faces)
    same_volume = (r.manifold_status == "NoError"
                   and abs(r.manifold_volume_mm3 - r.volume_mm3) <= 1e-6 * abs(r.volume_mm3)
                   and r.overlap_mm3 <= CONTACT_VOLUME_MM3)
    yield ("mesh.closed", r.open_edges == 0, f"{r.open_edges} open edges",
           "every edge in exactly two faces", {"open_edges": r.open_edges})
    yield ("mesh.oriented", r.misoriented_edges == 0,
           f"{r.misoriented_edges} edges traversed twice in one direction",
           "consistent winding", {"misoriented_edges": r.misoriented_edges})
    yield ("mesh.volume", r.volume_mm3 > 0, f"{r.volume_mm3:.6g} mm³", "> 0",
           {"volume_mm3": r.volume_mm3})
    yield ("mesh.degenerate", r.degenerate_faces == 0 and r.duplicate_faces == 0,
           f"{r.degenerate_faces} degenerate, {r.duplicate_faces} duplicate faces", "none",
           {"degenerate_faces": r.degenerate_faces, "duplicate_faces": r.duplicate_faces})
    yield ("mesh.bodies", r.bodies == 1, f"{r.bodies} bodies", "exactly 1", {"bodies": r.bodies})
    yield ("mesh.self_intersection", same_volume,
           f"manifold3d {r.manifold_status}, volume {r.manifold_volume_mm3:.6g} mm³, "
           f"overlap {r.overlap_mm3:.3g} mm³",
           "NoError, same volume, no overlap",
           {"manifold_volume_mm3": r.manifold_volume_mm3, "overlap_mm3": r.overlap_mm3})


def _dimension_checks(part: _Part) -> Iterator[tuple]:
    lo, hi = part.vertices.min(axis=0), part.vertices.max(axis=0)
    want = np.array(part.record.bounds_mm)
    scale = float(np.max(want[1] - want[0]))
    bound_error = float(np.max(np.abs(np.stack([lo, hi]) - want))) / scale
    yield ("dimensions.bounds", bound_error <= DIMENSION_TOLERANCE_FRAC,
           f"{np.round(lo, 3).tolist()} to {np.round(hi, 3).tolist()}",
           f"{want[0].tolist()} to {want[1].tolist()} (±{DIMENSION_TOLERANCE_FRAC:g} rel)",
           {"bounds_error_frac": bound_error})
    from .geometry.mesh import mesh_volume

    volume = mesh_volume(part.vertices, part.faces)
    volume_error = abs(volume / part.record.volume_mm3 - 1)
    yield ("dimensions.volume", volume_error <= DIMENSION_TOLERANCE_FRAC,
           f"{volume:.6g} mm³", f"{part.record.volume_mm3:.6g} mm³ (±{DIMENSION_TOLERANCE_FRAC:g} rel)",
           {"volume_mm3": volume, "volume_error_frac": volume_error})


_SIDEWAYS = ((0.0, 1.0, 1e-3), (0.0, -1.0, 1e-3), (1e-3, 0.0, 1.0), (1e-3, 0.0, -1.0))


def _thinnest_wall(part: _Part, origins) -> float:
    from .geometry.measure import wall_along_mm

    return min((wall_along_mm(part.vertices, part.faces, o, d) for o in origins for d in _SIDEWAYS),
               default=float("inf"))


def _route_samples(route: np.ndarray, keep_out_mm: float) -> list[np.ndarray]:
    """Points along the route's segments, away from the mouths' chamfers."""
    points = []
    for a, b in zip(route[:-1], route[1:]):
        for t in (0.2, 0.5, 0.8):
            p = a + t * (b - a)
            if keep_out_mm < p[0] < route[-1][0] - keep_out_mm:
                points.append(p)
    return points


def _wall_checks(part: _Part, min_wall_mm: float) -> Iterator[tuple]:
    s = part.shape
    route = np.array(part.record.tendon_route_mm)
    channel = _thinnest_wall(part, _route_samples(route, s.chamfer_mm + s.channel_diameter_mm))
    yield ("wall.channel", channel >= min_wall_mm, _mm(channel), f">= {min_wall_mm:g} mm",
           {"wall_mm": channel})
    depth = s.pocket_depth_mm
    pockets = [(depth / 2, 0.0, 0.0)] * s.has_proximal_pocket + \
        [(s.length_mm - depth / 2, 0.0, 0.0)] * s.has_distal_pocket
    if pockets:
        wall = _thinnest_wall(part, pockets)
        yield ("wall.pocket", wall >= min_wall_mm, _mm(wall), f">= {min_wall_mm:g} mm",
               {"wall_mm": wall})
    if s.has_anchor:
        y = s.exit_side * s.tendon_offset_mm
        wall = _thinnest_wall(part, [(s.length_mm - s.anchor_depth_mm / 2, y, 0.0)])
        yield ("wall.anchor", wall >= min_wall_mm, _mm(wall), f">= {min_wall_mm:g} mm",
               {"wall_mm": wall})


def _tendon_checks(part: _Part, tendon_diameter_mm: float, entry: int, exit_: int) -> Iterator[tuple]:
    from .geometry.measure import is_inside, tube_overlap_mm3

    s = part.shape
    route = np.array(part.record.tendon_route_mm)
    extended = route.copy()
    extended[0, 0] -= 1.0
    if not s.has_anchor:
        extended[-1, 0] += 1.0
    cut = tube_overlap_mm3(part.vertices, part.faces, extended, tendon_diameter_mm)
    yield ("tendon.path", cut <= CONTACT_VOLUME_MM3,
           f"a {tendon_diameter_mm:g} mm tendon along the route cuts {cut:.3g} mm³",
           f"<= {CONTACT_VOLUME_MM3:g} mm³", {"cut_volume_mm3": cut})
    h, length = s.tendon_offset_mm, s.length_mm
    probes = {"proximal": (0.3, entry), "distal": (length - 0.3, exit_)}
    wrong = []
    for face, (x, side) in probes.items():
        open_here = not is_inside(part.vertices, part.faces, (x, side * h, 0.0))
        solid_there = is_inside(part.vertices, part.faces, (x, -side * h, 0.0))
        route_side = int(np.sign(route[0 if face == "proximal" else -1][1]))
        if not (open_here and solid_there and route_side == side):
            wrong.append(face)
    side_text = {Side.STRAIGHT: "straight (+y)", Side.SWITCHED: "switched (-y)"}
    yield ("tendon.side", not wrong,
           "channel on the wrong side at the " + " and ".join(wrong) + " face" if wrong
           else f"enters {side_text[entry]}, leaves {side_text[exit_]}",
           f"entry {side_text[entry]}, exit {side_text[exit_]} as the manifest's routing", {})


# ---------------------------------------------------------------- per-joint checks

def _pocket_size(part: _Part, proximal: bool) -> tuple[float, float, float]:
    """Measured (thickness, width, depth) of a link's flexure pocket."""
    from .geometry.measure import free_distance_mm

    x_face = 0.0 if proximal else part.shape.length_mm
    inward = 1.0 if proximal else -1.0
    centre = (x_face + inward * 0.5, 0.0, 0.0)
    v, f = part.vertices, part.faces
    thickness = free_distance_mm(v, f, centre, (0, 1, 0)) + free_distance_mm(v, f, centre, (0, -1, 0))
    width = free_distance_mm(v, f, centre, (0, 0, 1)) + free_distance_mm(v, f, centre, (0, 0, -1))
    depth = 0.5 + free_distance_mm(v, f, centre, (inward, 0, 0))
    return thickness, width, depth


def _fit_check(flexure: _Part, links: tuple[_Part, _Part]) -> tuple:
    lo, hi = flexure.vertices.min(axis=0), flexure.vertices.max(axis=0)
    thickness, width = hi[1] - lo[1], hi[2] - lo[2]
    tab = ((hi[0] - lo[0]) - flexure.shape.length_mm) / 2
    clearance = links[1].shape.pocket_clearance_mm
    worst, measured = 0.0, []
    for link, proximal in ((links[0], False), (links[1], True)):
        pt, pw, pd = _pocket_size(link, proximal)
        gaps = ((pt - thickness) / 2, (pw - width) / 2, pd - tab)
        measured.append(f"{link.stem}: " + "/".join(f"{g:.3f}" for g in gaps))
        worst = max(worst, max(abs(g - clearance) for g in gaps))
    return ("fit.pocket", worst <= FIT_TOLERANCE_MM,
            "clearance thickness/width/depth " + "; ".join(measured) + " mm",
            f"{clearance:g} ± {FIT_TOLERANCE_MM:g} mm", {"worst_deviation_mm": worst})


def _flexure_end_mm(flexure_length_mm: float, angle_rad: float) -> tuple[float, float, float]:
    """(x, y, heading) of a flexure's distal end bent by ``angle_rad``: the one kinematics call."""
    from .mechanics.chain import Chain

    points, heading = Chain.of(flexure_length_mm, 0.0, 0.0, n_joints=1).poses_mm([angle_rad])
    return float(points[0, 1, 0]), float(points[0, 1, 1]), float(heading[0, 1])


def _relative_pose(link_length_mm: float, flexure_length_mm: float, angle_rad: float) -> np.ndarray:
    from .geometry.measure import planar_pose

    x, y, heading = _flexure_end_mm(flexure_length_mm, angle_rad)
    return planar_pose(link_length_mm + x, y, heading)


def _contact_mm3(proximal: _Part, distal: _Part, flexure_length_mm: float, angle_rad: float) -> float:
    from .geometry.measure import overlap_volume_mm3, transform_points

    pose = _relative_pose(proximal.shape.length_mm, flexure_length_mm, angle_rad)
    moved = (transform_points(distal.vertices, pose), distal.faces)
    return overlap_volume_mm3((proximal.vertices, proximal.faces), moved)


def touch_angle_rad(proximal: _Part, distal: _Part, flexure_length_mm: float, side: int,
                    iterations: int = 18) -> float:
    """Smallest |q| (bending toward ``side``) at which the two links touch; inf when below π they do not."""
    def touching(theta: float) -> bool:
        return _contact_mm3(proximal, distal, flexure_length_mm, side * theta) > CONTACT_VOLUME_MM3

    grid = np.linspace(0.0, math.pi, 9)[1:]
    first = next((theta for theta in grid if touching(theta)), None)
    if first is None:
        return float("inf")
    lo, hi = first - grid[0], first
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if touching(mid) else (mid, hi)
    return hi


def _motion_check(proximal: _Part, distal: _Part, flexure: _Part, side: Side,
                  angles: np.ndarray) -> tuple:
    largest = float(angles[np.argmax(np.abs(angles))])
    l = flexure.shape.length_mm
    contact = _contact_mm3(proximal, distal, l, largest)
    touch = touch_angle_rad(proximal, distal, l, side)
    return ("motion.collision", contact <= CONTACT_VOLUME_MM3,
            f"at {abs(largest):.3f} rad the links share {contact:.3g} mm³; they touch at "
            + (f"{touch:.3f} rad (margin {touch - abs(largest):.3f} rad)" if math.isfinite(touch)
               else "no angle below π"),
            f"<= {CONTACT_VOLUME_MM3:g} mm³ at the largest predicted angle",
            {"largest_angle_rad": abs(largest), "contact_mm3": contact,
             "touch_angle_rad": touch, "margin_rad": touch - abs(largest)})


# ---------------------------------------------------------------- 3MF plates

def _percent(text: str | None, slicer: str) -> float | None:
    """An infill value as a slicer reads it: PrusaSlicer and Orca need the '%' sign."""
    if text is None:
        return None
    text = text.strip()
    if slicer != Slicer.CURA:
        if not text.endswith("%"):
            return None  # PrusaSlicer would read a bare number as a fraction
        text = text[:-1]
    try:
        return float(text)
    except ValueError:
        return None


def _plate_checks(plate: PlateRecord, data: bytes, parts: dict[str, _Part],
                  infill_by_name: dict[str, float]) -> Iterator[tuple]:
    from .export.threemf import read_3mf
    from .geometry.measure import transform_points
    from .geometry.mesh import mesh_volume

    objects = read_3mf(data)
    listed = {o.name for o in plate.objects}
    names = {o.name for o in objects}
    mismatch = []
    worst_volume = worst_bounds = 0.0
    for obj in objects:
        part = parts.get(obj.name)
        if part is None:
            mismatch.append(f"{obj.name}: no such part")
            continue
        volume = mesh_volume(obj.vertices_mm, obj.faces)
        want = mesh_volume(part.vertices, part.faces)
        lo, hi = obj.vertices_mm.min(axis=0), obj.vertices_mm.max(axis=0)
        bounds = np.stack([part.vertices.min(axis=0), part.vertices.max(axis=0)])
        volume_error = abs(volume / want - 1)
        bounds_error = float(np.max(np.abs(np.stack([lo, hi]) - bounds)) / np.max(bounds[1] - bounds[0]))
        worst_volume, worst_bounds = max(worst_volume, volume_error), max(worst_bounds, bounds_error)
        if volume_error > 1e-6 or bounds_error > DIMENSION_TOLERANCE_FRAC:
            mismatch.append(f"{obj.name}: volume {volume:.6g} vs {want:.6g} mm³")
    if names != listed:
        mismatch.append(f"objects {sorted(names)} but the manifest lists {sorted(listed)}")
    yield ("plate.objects", not mismatch,
           "; ".join(mismatch) if mismatch else f"{len(objects)} objects match their STLs",
           "every object's mesh equals its part's (volume 1e-6, bounds 1e-3 rel)",
           {"worst_volume_error_frac": worst_volume, "worst_bounds_error_frac": worst_bounds})
    if plate.material is PrintMaterial.TPU:
        wrong = []
        for obj in objects:
            want = infill_by_name.get(obj.name)
            for slicer, text in obj.infill.items():
                value = _percent(text, slicer)
                if value is None or want is None or abs(value - want) > 1e-9:
                    wrong.append(f"{obj.name} {slicer} {text!r}")
        yield ("plate.infill", not wrong,
               "disagree: " + ", ".join(wrong) if wrong
               else "PrusaSlicer, Orca and Cura infill equal the manifest's for every object",
               "each object's infill = its joint's infill_pct (with '%' for PrusaSlicer and Orca)",
               {"disagreements": len(wrong)})
    bed = np.array(plate.bed_mm)
    boxes = []
    for obj in objects:
        placed = transform_points(obj.vertices_mm, obj.transform)
        boxes.append((obj.name, placed.min(axis=0), placed.max(axis=0)))
    problems = [f"{n} outside the {bed[0]:g} x {bed[1]:g} mm bed" for n, lo, hi in boxes
                if np.any(lo[:2] < -1e-9) or np.any(hi[:2] > bed + 1e-9)]
    problems += [f"{n} not on the bed (z from {lo[2]:.3g})" for n, lo, hi in boxes if abs(lo[2]) > 1e-6]
    for i, (a, alo, ahi) in enumerate(boxes):
        for b, blo, bhi in boxes[i + 1:]:
            if np.all(alo[:2] < bhi[:2]) and np.all(blo[:2] < ahi[:2]):
                problems.append(f"{a} overlaps {b}")
    yield ("plate.layout", not problems, "; ".join(problems) if problems else
           f"{len(boxes)} objects apart, on the bed", "no overlaps, inside the bed, resting on z = 0",
           {"problems": len(problems)})


# ---------------------------------------------------------------- driver

def _result(finger: str, item: str, row: tuple) -> CheckResult:
    check, passed, measured, required, figures = row
    return CheckResult(finger, item, check, bool(passed), measured, required,
                       {k: float(v) for k, v in figures.items()})


def finger_prefixes(files: Mapping[str, bytes]) -> tuple[str, ...]:
    """Folders (with trailing '/') that hold a manifest.json, or '' for the top."""
    return tuple(sorted(name[: -len("manifest.json")] for name in files
                        if name == "manifest.json" or name.endswith("/manifest.json")))


def validate_files(files: Mapping[str, bytes],
                   progress: Callable[[str, int, int], None] | None = None) -> ValidationReport:
    """Run every check on a build's files (paths relative to the design's output folder)."""
    prefixes = finger_prefixes(files)
    if not prefixes:
        raise ValidationInputError("no manifest.json found: not a fabgen build output")
    results: list[CheckResult] = []
    for prefix in prefixes:
        results += _finger_results(prefix, files, progress)
    return ValidationReport(tuple(results))


def _finger_results(prefix: str, files: Mapping[str, bytes],
                    progress: Callable[[str, int, int], None] | None) -> list[CheckResult]:
    """Every check of one finger: its parts, its joints and its plates."""
    from .geometry.shapes import channel_sides

    manifest, parts = _load_finger(prefix, files)
    finger, sides, n = manifest.finger, manifest.sides, manifest.modules
    links = [parts[p.stem] for p in manifest.link_parts]
    flexures = [parts[p.stem] for p in manifest.flexure_parts]
    total = len(parts) + n
    results = []
    for done, part in enumerate(parts.values()):
        if progress:
            progress(f"{finger}: {part.stem}", done, total)
        rows = list(_mesh_checks(part)) + list(_dimension_checks(part))
        if part.record.role is not PartRole.FLEXURE:
            entry, exit_ = channel_sides(sides, part.record.module)
            rows += list(_wall_checks(part, manifest.checks.min_wall_mm))
            rows += list(_tendon_checks(part, manifest.tendon.diameter_mm, entry, exit_))
        results += [_result(finger, part.stem, row) for row in rows]
    angles = np.array(manifest.prediction.joint_angles_rad)
    for i in range(n):
        if progress:
            progress(f"{finger}: joint {i + 1}", len(parts) + i, total)
        item, pair = f"joint-{i + 1:02d}", (links[i], links[i + 1])
        results.append(_result(finger, item, _fit_check(flexures[i], pair)))
        results.append(_result(finger, item, _motion_check(*pair, flexures[i], sides[i], angles[:, i])))
    infill = {j.plate.object: j.infill_pct for j in manifest.joints}
    for plate in manifest.plates:
        path = f"{prefix}{plate.file}"
        if path not in files:
            raise ValidationInputError(f"{path}: listed in the manifest but missing")
        try:
            rows = list(_plate_checks(plate, files[path], parts, infill))
        except FabgenError as error:
            rows = [("plate.objects", False, str(error), "a readable 3MF package", {})]
        results += [_result(finger, plate.file, row) for row in rows]
    return results

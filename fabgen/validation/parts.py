"""Checks of one part's mesh: closed solid, dimensions, walls, and the tendon's path through a link."""

from __future__ import annotations

from typing import Iterator

import numpy as np

from ..enums import Side
from .model import (CONTACT_VOLUME_MM3, DIMENSION_TOLERANCE_FRAC, FingerPart, bounds_error, mm_text,
                    relative_error)


def mesh_checks(part: FingerPart) -> Iterator[tuple]:
    from ..geometry.measure import inspect_mesh

    r = inspect_mesh(part.vertices, part.faces, part.solid)
    t = r.topology
    same_volume = (r.manifold_status == "NoError"
                   and abs(r.manifold_volume_mm3 - t.volume_mm3) <= 1e-6 * abs(t.volume_mm3)
                   and r.overlap_mm3 <= CONTACT_VOLUME_MM3)
    yield ("mesh.closed", t.open_edges == 0, f"{t.open_edges} open edges",
           "every edge in exactly two faces", {"open_edges": t.open_edges})
    yield ("mesh.oriented", t.misoriented_edges == 0,
           f"{t.misoriented_edges} edges traversed twice in one direction",
           "consistent winding", {"misoriented_edges": t.misoriented_edges})
    yield ("mesh.volume", t.volume_mm3 > 0, f"{t.volume_mm3:.6g} mm³", "> 0",
           {"volume_mm3": t.volume_mm3})
    yield ("mesh.degenerate", t.degenerate_faces == 0 and t.duplicate_faces == 0,
           f"{t.degenerate_faces} degenerate, {t.duplicate_faces} duplicate faces", "none",
           {"degenerate_faces": t.degenerate_faces, "duplicate_faces": t.duplicate_faces})
    yield ("mesh.bodies", t.bodies == 1, f"{t.bodies} bodies", "exactly 1", {"bodies": t.bodies})
    yield ("mesh.self_intersection", same_volume,
           f"manifold3d {r.manifold_status}, volume {r.manifold_volume_mm3:.6g} mm³, "
           f"overlap {r.overlap_mm3:.3g} mm³",
           "NoError, same volume, no overlap",
           {"manifold_volume_mm3": r.manifold_volume_mm3, "overlap_mm3": r.overlap_mm3})


def dimension_checks(part: FingerPart) -> Iterator[tuple]:
    from ..geometry.mesh import mesh_volume

    lo, hi = part.vertices.min(axis=0), part.vertices.max(axis=0)
    want = np.array(part.record.bounds_mm)
    bound_error = bounds_error(np.stack([lo, hi]), want)
    yield ("dimensions.bounds", bound_error <= DIMENSION_TOLERANCE_FRAC,
           f"{np.round(lo, 3).tolist()} to {np.round(hi, 3).tolist()}",
           f"{want[0].tolist()} to {want[1].tolist()} (±{DIMENSION_TOLERANCE_FRAC:g} rel)",
           {"bounds_error_frac": bound_error})
    volume = mesh_volume(part.vertices, part.faces)
    volume_error = relative_error(volume, part.record.volume_mm3)
    yield ("dimensions.volume", volume_error <= DIMENSION_TOLERANCE_FRAC,
           f"{volume:.6g} mm³", f"{part.record.volume_mm3:.6g} mm³ (±{DIMENSION_TOLERANCE_FRAC:g} rel)",
           {"volume_mm3": volume, "volume_error_frac": volume_error})


_SIDEWAYS = ((0.0, 1.0, 1e-3), (0.0, -1.0, 1e-3), (1e-3, 0.0, 1.0), (1e-3, 0.0, -1.0))


def _thinnest_wall(part: FingerPart, origins) -> float:
    """Thinnest wall met by rays sideways (±y, ±z) from each origin inside a cavity (one batch)."""
    from ..geometry.measure import walls_along_mm

    if not len(origins):
        return float("inf")
    starts = np.repeat(np.asarray(origins, dtype=float), len(_SIDEWAYS), axis=0)
    directions = np.tile(np.array(_SIDEWAYS), (len(origins), 1))
    return float(np.min(walls_along_mm(part.vertices, part.faces, starts, directions)))


def _route_samples(route: np.ndarray, keep_out_mm: float) -> list[np.ndarray]:
    """Points along the route's segments, away from the mouths' chamfers."""
    points = []
    for a, b in zip(route[:-1], route[1:]):
        for t in (0.2, 0.5, 0.8):
            p = a + t * (b - a)
            if keep_out_mm < p[0] < route[-1][0] - keep_out_mm:
                points.append(p)
    return points


def wall_checks(part: FingerPart, min_wall_mm: float) -> Iterator[tuple]:
    s = part.shape
    route = np.array(part.record.tendon_route_mm)
    channel = _thinnest_wall(part, _route_samples(route, s.chamfer_mm + s.channel_diameter_mm))
    yield ("wall.channel", channel >= min_wall_mm, mm_text(channel), f">= {min_wall_mm:g} mm",
           {"wall_mm": channel})
    depth = s.pocket_depth_mm
    pockets = [(depth / 2, 0.0, 0.0)] * s.has_proximal_pocket + \
        [(s.length_mm - depth / 2, 0.0, 0.0)] * s.has_distal_pocket
    if pockets:
        wall = _thinnest_wall(part, pockets)
        yield ("wall.pocket", wall >= min_wall_mm, mm_text(wall), f">= {min_wall_mm:g} mm",
               {"wall_mm": wall})
    if s.has_anchor:
        y = s.exit_side * s.tendon_offset_mm
        wall = _thinnest_wall(part, [(s.length_mm - s.anchor_depth_mm / 2, y, 0.0)])
        yield ("wall.anchor", wall >= min_wall_mm, mm_text(wall), f">= {min_wall_mm:g} mm",
               {"wall_mm": wall})


def tendon_checks(part: FingerPart, tendon_diameter_mm: float, entry: int, exit_: int) -> Iterator[tuple]:
    from ..geometry.measure import inside, tube_overlap_mm3

    s = part.shape
    route = np.array(part.record.tendon_route_mm)
    extended = route.copy()
    extended[0, 0] -= 1.0
    if not s.has_anchor:
        extended[-1, 0] += 1.0
    cut = tube_overlap_mm3(part.solid, extended, tendon_diameter_mm)
    yield ("tendon.path", cut <= CONTACT_VOLUME_MM3,
           f"a {tendon_diameter_mm:g} mm tendon along the route cuts {cut:.3g} mm³",
           f"<= {CONTACT_VOLUME_MM3:g} mm³", {"cut_volume_mm3": cut})
    h, length = s.tendon_offset_mm, s.length_mm
    probes = {"proximal": (0.3, entry), "distal": (length - 0.3, exit_)}
    points = [(x, sign * side * h, 0.0) for x, side in probes.values() for sign in (1, -1)]
    solid = inside(part.vertices, part.faces, points).reshape(2, 2)  # per face: (routed side, other)
    wrong = []
    for (face, (_, side)), (on_route, across) in zip(probes.items(), solid):
        route_side = int(np.sign(route[0 if face == "proximal" else -1][1]))
        if on_route or not across or route_side != side:
            wrong.append(face)
    side_text = {Side.STRAIGHT: "straight (+y)", Side.SWITCHED: "switched (-y)"}
    yield ("tendon.side", not wrong,
           "channel on the wrong side at the " + " and ".join(wrong) + " face" if wrong
           else f"enters {side_text[entry]}, leaves {side_text[exit_]}",
           f"entry {side_text[entry]}, exit {side_text[exit_]} as the manifest's routing", {})

"""2-D views of a part's mesh for the assembly drawings: sections and projected outlines.

A view is a proper rotation ``frame`` (3 × 3, rows u, v, w) from the part's
frame to the drawing's: u to the right, v up, w toward the viewer.
:func:`section` cuts the mesh at a depth w and returns the material's
polygons (labels debossed into a face show as holes when cut half their
depth in); :func:`outline` is the shadow along w (through holes stay holes).
Both come from manifold3d (``slice``, ``project``), so the drawings show the
meshes that are printed.
"""

from __future__ import annotations

import numpy as np
from manifold3d import Manifold

from .measure import to_manifold

#: views by name: rows are the drawing's u (right), v (up) and w (toward the viewer)
FRAMES = {
    "side": np.eye(3),  # looking at the bending plane from +z: x right, y up
    "top": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # from +y: x right, -z up
    "front": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # from -x: z right, y up
}


def _viewed(solid: Manifold, frame: np.ndarray) -> Manifold:
    """``solid`` turned into the view's frame by manifold3d (exact for the signed permutations of
    :data:`FRAMES`), so one solid made once serves every view of a part: converting the mesh
    for each view took 1.1 ms, 56 times for the template's sheet (measured)."""
    return solid.transform(np.column_stack([np.asarray(frame, dtype=float), np.zeros(3)]))


def _polygons(section) -> list[np.ndarray]:
    return [np.asarray(p, dtype=float) for p in section.to_polygons() if len(p) >= 3]


def section(solid: Manifold, frame: np.ndarray, depth_mm: float) -> list[np.ndarray]:
    """The part's solid cut at ``w = depth_mm`` of the view: its material's polygons (u, v), holes included."""
    return _polygons(_viewed(solid, frame).slice(depth_mm))


def outline(solid: Manifold, frame: np.ndarray) -> list[np.ndarray]:
    """The part's shadow along the view (u, v): outer outlines and the holes that go right through."""
    return _polygons(_viewed(solid, frame).project())


def bent_flexure(vertices: np.ndarray, faces: np.ndarray, length_mm: float, tab_mm: float,
                 angle_rad: float, step_mm: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A flexure's mesh bent to ``angle_rad``: its free length a circular arc (eq. 10's model), its tabs straight.

    The mesh is first refined so no edge is longer than ``step_mm`` (a flat
    plate has few vertices). Frame: x = 0 at the proximal link's face (the
    free length starts there), as the chain places a flexure.
    """
    solid = to_manifold(vertices, faces).refine_to_length(step_mm)
    mesh = solid.to_mesh64()
    v = np.array(mesh.vert_properties, dtype=float)[:, :3]
    f = np.array(mesh.tri_verts, dtype=np.int64)
    s = v[:, 0] - tab_mm
    y = v[:, 1]
    along = np.clip(s, 0.0, length_mm)
    heading = angle_rad * along / length_mm
    # the arc's points: l (sin φ / q, (1 - cos φ) / q) with φ = q s / l, exact through q = 0
    arc_x = along * np.sinc(heading / np.pi)
    arc_y = along * 0.5 * heading * np.sinc(heading / (2 * np.pi)) ** 2
    beyond = s - along  # < 0 before the free length, > 0 after it
    c, sn = np.cos(heading), np.sin(heading)
    out = np.column_stack([arc_x + beyond * c - y * sn, arc_y + beyond * sn + y * c, v[:, 2]])
    return out, f

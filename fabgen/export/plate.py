"""Lay parts out on a build plate: orient each, rest it on z = 0 and pack the plate in rows.

Pure numpy. A part keeps its mesh in its own local frame (x along the
finger, y the bending direction, z across the width); its place on the plate
is a 4 × 4 transform, which the 3MF exporter writes as the build item's
``transform``. Two orientations:

``"flat-flexure"``
    Local y (the flexure thickness) becomes build z, so a 2.5 mm plate lies
    flat and its infill sets its bending stiffness.
``"link-upright"``
    Local x becomes build z: a link stands on its proximal face and a
    straight tendon channel (along x) is vertical, printed without support.

Bed coordinates are PrusaSlicer's: the bed is ``[0, bed_x] × [0, bed_y]``
and the layout is centred on its middle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fabgen.errors import ExportError

ORIENTATIONS = ("flat-flexure", "link-upright")

ROTATION = {
    # (x, y, z) -> (x, -z, y): rotation by +90 degrees about x; local y -> build z.
    "flat-flexure": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    # (x, y, z) -> (y, z, x): cyclic permutation (a proper rotation); local x -> build z.
    "link-upright": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
}
"""Rotation of each orientation, acting on column vectors (build = R @ local)."""


@dataclass(frozen=True, eq=False)
class PlateItem:
    """One part placed on a plate.

    Attributes:
        name: Object name in the 3MF file, e.g. ``"flexure-03"``.
        vertices_mm: (N, 3) float64 vertices in the part's local frame, read-only.
        faces: (M, 3) int64 vertex indices, counter-clockwise seen from outside, read-only.
        transform: 4 × 4 float64 placement, read-only, acting on column vectors:
            ``build = transform @ [x, y, z, 1]``.
        infill_pct: The part's own sparse-infill density (0-100), or None to
            use the plate's print configuration.
    """

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    transform: np.ndarray
    infill_pct: float | None = None

    def placed_vertices_mm(self) -> np.ndarray:
        """Vertices in build (plate) coordinates."""
        return self.vertices_mm @ self.transform[:3, :3].T + self.transform[:3, 3]

    def placed_bounds_mm(self) -> tuple[np.ndarray, np.ndarray]:
        """``(min, max)`` corners of the placed part's axis-aligned bounding box."""
        placed = self.placed_vertices_mm()
        return placed.min(axis=0), placed.max(axis=0)


def orient_for_print(vertices_mm: np.ndarray, orientation: str) -> np.ndarray:
    """Vertices rotated into a print orientation and lifted to rest on z = 0 (a new array).

    For single-part files (an STL per flexure): a flexure STL in its local
    frame would stand on its 2.5 mm edge, where slicers print no sparse
    infill at all; this lays it flat as on the plate. Rotations are proper,
    so face winding stays outward.
    """
    if orientation not in ROTATION:
        raise ExportError(f"unknown orientation {orientation!r}, expected one of {', '.join(ORIENTATIONS)}")
    rotated = np.asarray(vertices_mm, dtype=np.float64) @ ROTATION[orientation].T
    rotated[:, 2] -= rotated[:, 2].min()
    return rotated


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _shelf_rows(sizes: np.ndarray, usable_x: float, gap_mm: float) -> list[list[int]]:
    """Indices of the parts in each row, in input order: a row ends when the next part would overflow."""
    rows: list[list[int]] = [[]]
    width = 0.0
    for i, (size_x, _) in enumerate(sizes):
        needed = size_x if not rows[-1] else width + gap_mm + size_x
        if rows[-1] and needed > usable_x:
            rows.append([])
            needed = size_x
        rows[-1].append(i)
        width = needed
    return rows


def layout_plate(parts: Sequence[tuple[str, np.ndarray, np.ndarray]], orientation: str, *,
                 infill_pct: Mapping[str, float] | None = None, bed_mm: tuple[float, float] = (200.0, 200.0),
                 gap_mm: float = 5.0, plate_name: str = "plate") -> tuple[PlateItem, ...]:
    """Orient every part, rest it on z = 0 and pack the parts in rows centred on the bed.

    Parts are placed in the given order, left to right (+x), rows stacked
    along +y. Neighbours are ``gap_mm`` apart (bounding box to bounding box),
    and every part stays ``gap_mm`` inside the bed edge, leaving room for a
    skirt.

    Args:
        parts: ``(name, vertices_mm, faces)`` per part, in the part's local frame.
        orientation: ``"flat-flexure"`` or ``"link-upright"`` (see the module docstring).
        infill_pct: Per-part infill density by name; parts not named get None.
        bed_mm: Bed size ``(x, y)``; the bed is ``[0, x] × [0, y]``.
        gap_mm: Clearance between parts and to the bed edge.
        plate_name: Name used in error messages, e.g. ``"sixth-tpu"``.

    Returns:
        One :class:`PlateItem` per part, in input order.

    Raises:
        ExportError: naming the plate, for an unknown orientation, duplicate
            or empty names, bad arrays, or parts that do not fit the bed.
    """
    if orientation not in ROTATION:
        raise ExportError(f"plate {plate_name!r}: unknown orientation {orientation!r}, "
                          f"expected one of {', '.join(ORIENTATIONS)}")
    if not parts:
        raise ExportError(f"plate {plate_name!r}: no parts to lay out")
    bed = np.array(bed_mm, dtype=np.float64)
    if bed.shape != (2,) or not np.all(bed > 0) or not gap_mm >= 0:
        raise ExportError(f"plate {plate_name!r}: bed {bed_mm} and gap {gap_mm} must be positive")
    infill = dict(infill_pct or {})
    names = [name for name, _, _ in parts]
    if len(set(names)) != len(names) or not all(names):
        raise ExportError(f"plate {plate_name!r}: part names must be unique and non-empty, got {names}")
    unknown = sorted(set(infill) - set(names))
    if unknown:
        raise ExportError(f"plate {plate_name!r}: infill given for parts not on the plate: {unknown}")

    rotation = ROTATION[orientation]
    meshes, low, size = [], [], []
    for name, vertices_mm, faces in parts:
        vertices = np.array(vertices_mm, dtype=np.float64)
        tris = np.array(faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0 or not np.isfinite(vertices).all():
            raise ExportError(f"plate {plate_name!r}, part {name!r}: vertices must be a finite (N, 3) array")
        if tris.ndim != 2 or tris.shape[1] != 3 or len(tris) == 0 or tris.min() < 0 or tris.max() >= len(vertices):
            raise ExportError(f"plate {plate_name!r}, part {name!r}: faces must be an (M, 3) array of vertex indices")
        rotated = vertices @ rotation.T
        meshes.append((name, _read_only(vertices), _read_only(tris)))
        low.append(rotated.min(axis=0))
        size.append(rotated.max(axis=0) - rotated.min(axis=0))
    low, size = np.array(low), np.array(size)

    usable = bed - 2 * gap_mm
    too_big = [names[i] for i in range(len(parts)) if np.any(size[i, :2] > usable)]
    if too_big:
        raise ExportError(f"plate {plate_name!r}: {', '.join(too_big)} larger than the "
                          f"{bed[0]:g} x {bed[1]:g} mm bed less {gap_mm:g} mm margins")
    rows = _shelf_rows(size[:, :2], float(usable[0]), gap_mm)
    row_depth = [float(size[row, 1].max()) for row in rows]
    total_y = sum(row_depth) + gap_mm * (len(rows) - 1)
    if total_y > usable[1]:
        raise ExportError(f"plate {plate_name!r}: {len(parts)} parts need {len(rows)} rows, "
                          f"{total_y:.1f} mm deep, more than the {usable[1]:g} mm the "
                          f"{bed[0]:g} x {bed[1]:g} mm bed leaves; split them over more plates")

    corner = np.zeros((len(parts), 2))  # min x, min y of each placed bounding box
    y = (bed[1] - total_y) / 2
    for row, depth in zip(rows, row_depth):
        width = float(size[row, 0].sum()) + gap_mm * (len(row) - 1)
        x = (bed[0] - width) / 2
        for i in row:
            corner[i] = (x, y + (depth - size[i, 1]) / 2)
            x += size[i, 0] + gap_mm
        y += depth + gap_mm

    items = []
    for i, (name, vertices, tris) in enumerate(meshes):
        transform = np.eye(4)
        transform[:3, :3] = rotation
        transform[:3, 3] = (corner[i, 0] - low[i, 0], corner[i, 1] - low[i, 1], -low[i, 2])
        value = infill.get(name)
        items.append(PlateItem(name=name, vertices_mm=vertices, faces=tris, transform=_read_only(transform),
                               infill_pct=None if value is None else float(value)))
    return tuple(items)

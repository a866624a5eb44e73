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
from fabgen.export.print_intent import PrintIntent

ORIENTATIONS = ("flat-flexure", "link-upright")

ROTATION = {
    # (x, y, z) -> (x, -z, y): rotation by +90 degrees about x; local y -> build z.
    "flat-flexure": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    # (x, y, z) -> (y, z, x): cyclic permutation (a proper rotation); local x -> build z.
    "link-upright": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]),
}
"""Rotation of each orientation, acting on column vectors (build = R @ local)."""


@dataclass(frozen=True, eq=False)
class Modifier:
    """A settings region of a part: a closed mesh in the part's local frame and what prints inside it.

    Written as a PrusaSlicer modifier volume, an Orca/Bambu ``modifier_part``
    and a Cura infill mesh (see :mod:`fabgen.export.threemf`).
    """

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    intent: PrintIntent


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
        intent: Every per-object setting of the part (see
            :class:`~fabgen.export.print_intent.PrintIntent`); its
            ``infill_pct`` must agree with ``infill_pct`` when both are given.
        modifiers: Settings regions of the part (e.g. its solid tabs).
    """

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    transform: np.ndarray
    infill_pct: float | None = None
    intent: PrintIntent | None = None
    modifiers: tuple[Modifier, ...] = ()

    @property
    def settings(self) -> PrintIntent:
        """The per-object intent, with ``infill_pct`` folded in (empty when nothing is set)."""
        intent = self.intent or PrintIntent()
        if self.infill_pct is None or intent.infill_pct == self.infill_pct:
            return intent
        if intent.infill_pct is not None:
            raise ExportError(f"object {self.name!r}: infill_pct {self.infill_pct:g} % disagrees with its "
                              f"intent's {intent.infill_pct:g} %")
        return intent.with_(infill_pct=float(self.infill_pct))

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


def box_mesh(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A closed axis-aligned box: 8 vertices and 12 outward (counter-clockwise) triangles."""
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    vertices = np.array([[(low, high)[i >> 2 & 1][0], (low, high)[i >> 1 & 1][1], (low, high)[i & 1][2]]
                         for i in range(8)])
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.int64)
    return vertices, faces


TAB_INSET_MM = 0.01
"""How far a tab modifier stays inside the flexure's outer faces.

Inside, not flush or beyond: a slicer that reads the plate's mesh without its
PrusaSlicer volume table (Cura, Orca, trimesh) sees the box as a shell nested
inside the flexure, which unions away, instead of a part that sticks out.
The 0.01 mm band it leaves lies under the flexure's perimeter, so the infill
regions are the same.
"""


def tab_modifiers(length_mm: float, tab_mm: float, thickness_mm: float, width_mm: float,
                  intent: PrintIntent, name: str = "tab") -> tuple[Modifier, Modifier]:
    """The two tab regions of a flat flexure (``FlexureShape`` frame) as modifier boxes.

    The flexure is x in [0, l + 2 tab], y in [-t/2, t/2], z in [-w/2, w/2];
    each box covers a first or last ``tab_mm`` along x, the full width and
    thickness (less :data:`TAB_INSET_MM` at the outer faces), so only the free
    length ``l`` between them keeps the object's own infill.
    """
    values = [float(v) for v in (length_mm, tab_mm, thickness_mm, width_mm)]
    if not all(np.isfinite(values)) or min(values) <= 2 * TAB_INSET_MM:
        raise ExportError(f"tab modifiers need positive flexure dimensions, got {values}")
    length, tab, thickness, width = values
    inset = TAB_INSET_MM
    side = np.array([thickness / 2 - inset, width / 2 - inset])
    boxes = []
    for suffix, (x0, x1) in (("proximal", (inset, tab)), ("distal", (length + tab, length + 2 * tab - inset))):
        vertices, faces = box_mesh(np.array([x0, -side[0], -side[1]]), np.array([x1, side[0], side[1]]))
        boxes.append(Modifier(f"{name}-{suffix}", _read_only(vertices), _read_only(faces), intent))
    return boxes[0], boxes[1]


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


def _footprints(parts, rotations: Sequence[np.ndarray], plate_name: str):
    """Validated read-only meshes, and the rotated bounding box (low corner, size) of each part."""
    meshes, low, size = [], [], []
    for (name, vertices_mm, faces), rotation in zip(parts, rotations):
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
    return meshes, np.array(low), np.array(size)


def _pack(size_xy: np.ndarray, usable: np.ndarray, gap_mm: float) -> list[list[list[int]]]:
    """Parts (in input order) in shelf rows, and rows on plates: a plate ends when its rows would overflow."""
    plates: list[list[list[int]]] = [[]]
    depth = 0.0
    for row in _shelf_rows(size_xy, float(usable[0]), gap_mm):
        row_depth = float(size_xy[row, 1].max())
        needed = row_depth if not plates[-1] else depth + gap_mm + row_depth
        if plates[-1] and needed > usable[1] + 1e-9:
            plates.append([])
            needed = row_depth
        plates[-1].append(row)
        depth = needed
    return plates


def _check_inputs(parts, orientations: Mapping[str, str], named: set[str], bed: np.ndarray,
                  gap_mm: float, plate_name: str) -> None:
    for orientation in orientations.values():
        if orientation not in ROTATION:
            raise ExportError(f"plate {plate_name!r}: unknown orientation {orientation!r}, "
                              f"expected one of {', '.join(ORIENTATIONS)}")
    if not parts:
        raise ExportError(f"plate {plate_name!r}: no parts to lay out")
    if bed.shape != (2,) or not np.all(bed > 0) or not gap_mm >= 0:
        raise ExportError(f"plate {plate_name!r}: bed {tuple(bed)} and gap {gap_mm} must be positive")
    names = [name for name, _, _ in parts]
    if len(set(names)) != len(names) or not all(names):
        raise ExportError(f"plate {plate_name!r}: part names must be unique and non-empty, got {names}")
    missing = [name for name in names if name not in orientations]
    if missing:
        raise ExportError(f"plate {plate_name!r}: no orientation for {missing}")
    unknown = sorted(named - set(names))
    if unknown:
        raise ExportError(f"plate {plate_name!r}: infill or settings given for parts not on the plate: {unknown}")


def layout_plates(parts: Sequence[tuple[str, np.ndarray, np.ndarray]], orientation: str | Mapping[str, str], *,
                  infill_pct: Mapping[str, float] | None = None,
                  bed_mm: tuple[float, float] = (200.0, 200.0), gap_mm: float = 5.0,
                  plate_name: str = "plate", intent: Mapping[str, PrintIntent] | None = None,
                  modifiers: Mapping[str, Sequence[Modifier]] | None = None
                  ) -> tuple[tuple[PlateItem, ...], ...]:
    """Orient every part, rest it on z = 0 and pack the parts in rows on as many plates as they need.

    Parts are placed in the given order, left to right (+x), rows stacked
    along +y, each plate's layout centred on the bed; a new plate starts when
    the next row would not fit. Neighbours are ``gap_mm`` apart (bounding box
    to bounding box; keep it above twice the brim so brims do not merge), and
    every part stays ``gap_mm`` inside the bed edge.

    Args:
        parts: ``(name, vertices_mm, faces)`` per part, in the part's local frame.
        orientation: ``"flat-flexure"`` or ``"link-upright"`` (see the module
            docstring), or one of them per part name (a mixed plate).
        infill_pct: Per-part infill density by name; parts not named get None.
        intent: Per-part settings by name (:attr:`PlateItem.intent`).
        modifiers: Per-part settings regions by name, in the part's local frame.
        bed_mm: Bed size ``(x, y)``; the bed is ``[0, x] × [0, y]``.
        gap_mm: Clearance between parts and to the bed edge.
        plate_name: Name used in error messages, e.g. ``"sixth-tpu"``.

    Returns:
        Per plate, one :class:`PlateItem` per part on it, in input order.

    Raises:
        ExportError: naming the plate, for an unknown orientation, duplicate
            or empty names, bad arrays, or a part larger than the bed.
    """
    bed = np.array(bed_mm, dtype=np.float64)
    infill = dict(infill_pct or {})
    intents, regions = dict(intent or {}), {name: tuple(m) for name, m in (modifiers or {}).items()}
    names = [name for name, _, _ in parts]
    orientations = dict(orientation) if isinstance(orientation, Mapping) else dict.fromkeys(names, orientation)
    _check_inputs(parts, orientations, set(infill) | set(intents) | set(regions), bed, gap_mm, plate_name)
    meshes, low, size = _footprints(parts, [ROTATION[orientations[n]] for n in names], plate_name)
    usable = bed - 2 * gap_mm
    too_big = [meshes[i][0] for i in range(len(parts)) if np.any(size[i, :2] > usable + 1e-9)]
    if too_big:
        raise ExportError(f"plate {plate_name!r}: {', '.join(too_big)} larger than the "
                          f"{bed[0]:g} x {bed[1]:g} mm bed less {gap_mm:g} mm margins")
    plates = []
    for rows in _pack(size[:, :2], usable, gap_mm):
        row_depth = [float(size[row, 1].max()) for row in rows]
        total_y = sum(row_depth) + gap_mm * (len(rows) - 1)
        items = []
        y = (bed[1] - total_y) / 2
        for row, depth in zip(rows, row_depth):
            width = float(size[row, 0].sum()) + gap_mm * (len(row) - 1)
            x = (bed[0] - width) / 2
            for i in row:
                name, vertices, tris = meshes[i]
                transform = np.eye(4)
                transform[:3, :3] = ROTATION[orientations[name]]
                transform[:3, 3] = (x - low[i, 0], y + (depth - size[i, 1]) / 2 - low[i, 1], -low[i, 2])
                value = infill.get(name)
                items.append(PlateItem(name=name, vertices_mm=vertices, faces=tris,
                                       transform=_read_only(transform),
                                       infill_pct=None if value is None else float(value),
                                       intent=intents.get(name), modifiers=regions.get(name, ())))
                x += size[i, 0] + gap_mm
            y += depth + gap_mm
        plates.append(tuple(items))
    return tuple(plates)


def layout_plate(parts: Sequence[tuple[str, np.ndarray, np.ndarray]], orientation: str | Mapping[str, str], *,
                 infill_pct: Mapping[str, float] | None = None, bed_mm: tuple[float, float] = (200.0, 200.0),
                 gap_mm: float = 5.0, plate_name: str = "plate", intent: Mapping[str, PrintIntent] | None = None,
                 modifiers: Mapping[str, Sequence[Modifier]] | None = None) -> tuple[PlateItem, ...]:
    """:func:`layout_plates` for parts that must fit one plate (ExportError when they do not)."""
    plates = layout_plates(parts, orientation, infill_pct=infill_pct, bed_mm=bed_mm, gap_mm=gap_mm,
                           plate_name=plate_name, intent=intent, modifiers=modifiers)
    if len(plates) > 1:
        bed = np.array(bed_mm, dtype=np.float64)
        raise ExportError(f"plate {plate_name!r}: {len(parts)} parts need {len(plates)} plates of "
                          f"{bed[0]:g} x {bed[1]:g} mm; split them over more plates")
    return plates[0]

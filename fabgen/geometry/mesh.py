"""The Part record (a triangle mesh with its intended volume) and its validity checks.

Pure numpy: nothing here imports manifold3d or trimesh, so the checks judge
the arrays that will actually be exported, not the kernel that made them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.errors import GeometryError

VOLUME_TOLERANCE_FRAC = 0.01
"""Largest accepted |volume - expected| / expected."""

DEGENERATE_AREA_FRAC = 1e-12
"""A face is degenerate when its area is below this fraction of the squared bounding-box diagonal."""

Bounds = tuple[tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True, eq=False)
class Part:
    """One printable solid, in its own local frame (mm).

    Attributes:
        name: Identifier used in error messages and file names, e.g. ``"link_3"``.
        vertices_mm: (N, 3) float64 vertex positions, read-only.
        faces: (M, 3) int64 vertex indices, read-only, counter-clockwise seen from outside.
        volume_mm3: Volume enclosed by the mesh.
        expected_volume_mm3: Analytic volume of the intended shape.
        bounds_mm: ``((xmin, ymin, zmin), (xmax, ymax, zmax))`` of the vertices.
    """

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    volume_mm3: float
    expected_volume_mm3: float
    bounds_mm: Bounds


def make_part(name: str, vertices_mm: np.ndarray, faces: np.ndarray, expected_volume_mm3: float) -> Part:
    """Wrap mesh arrays in a Part: copy them read-only and compute volume and bounds.

    Raises GeometryError for an empty mesh or out-of-range indices; otherwise
    does not validate the mesh (call :func:`check_part` for that).
    """
    vertices = np.array(vertices_mm, dtype=np.float64).reshape(-1, 3)
    tris = np.array(faces, dtype=np.int64).reshape(-1, 3)
    if len(tris) == 0:
        raise GeometryError(f"part {name!r}: the mesh has no faces")
    if tris.min() < 0 or tris.max() >= len(vertices):
        raise GeometryError(f"part {name!r}: a face refers to a vertex that does not exist")
    vertices.setflags(write=False)
    tris.setflags(write=False)
    bounds = (tuple(float(x) for x in vertices.min(axis=0)), tuple(float(x) for x in vertices.max(axis=0)))
    return Part(name, vertices, tris, mesh_volume(vertices, tris), float(expected_volume_mm3), bounds)


def mesh_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed, outward-oriented triangle mesh (divergence theorem)."""
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->", v0, np.cross(v1, v2)) / 6.0)


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area of every triangle."""
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    return 0.5 * np.linalg.norm(np.cross(v1 - v0, v2 - v0), axis=1)


@dataclass(frozen=True)
class MeshTopology:
    """What a triangle mesh is, counted: the one definition of closed, oriented and degenerate."""

    triangles: int
    open_edges: int  # undirected edges not in exactly two faces
    misoriented_edges: int  # directed edges that occur more than once (two faces run them alike)
    degenerate_faces: int  # area <= DEGENERATE_AREA_FRAC x the squared bounding-box diagonal
    duplicate_faces: int
    bodies: int
    volume_mm3: float

    @property
    def is_closed_and_oriented(self) -> bool:
        return self.open_edges == 0 and self.misoriented_edges == 0


def mesh_topology(vertices: np.ndarray, faces: np.ndarray) -> MeshTopology:
    """Count open and misoriented edges, degenerate and duplicate faces and bodies of a mesh."""
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    size = int(directed.max()) + 1 if len(directed) else 1  # an edge (a, b) as the number a * size + b
    undirected = np.sort(directed, axis=1)
    edge_counts = _run_lengths(undirected[:, 0] * size + undirected[:, 1])
    directed_counts = _run_lengths(directed[:, 0] * size + directed[:, 1])
    diagonal_sq = float(np.sum(np.ptp(vertices, axis=0) ** 2)) if len(vertices) else 0.0
    degenerate = int(np.count_nonzero(face_areas(vertices, faces) <= DEGENERATE_AREA_FRAC * diagonal_sq))
    return MeshTopology(
        triangles=int(len(faces)),
        open_edges=int(np.count_nonzero(edge_counts != 2)),
        misoriented_edges=int(np.count_nonzero(directed_counts > 1)),
        degenerate_faces=degenerate,
        duplicate_faces=int(len(faces) - distinct_rows(np.sort(faces, axis=1))),
        bodies=count_bodies(faces) if len(faces) else 0,
        volume_mm3=mesh_volume(vertices, faces),
    )


def _run_lengths(keys: np.ndarray) -> np.ndarray:
    """How often each distinct value of ``keys`` occurs. Sorting whole numbers: ``np.unique`` on
    rows (``axis=0``) took 1.2 ms for a 1,000-face link where this takes 0.09 ms (measured), and
    the checks count every part's edges twice."""
    ordered = np.sort(keys)
    if len(ordered) == 0:
        return ordered
    starts = np.flatnonzero(np.concatenate(([True], ordered[1:] != ordered[:-1])))
    return np.diff(np.append(starts, len(ordered)))


def distinct_rows(rows: np.ndarray) -> int:
    """How many different rows an integer array has.

    Counted by sorting rather than with ``np.unique``: numpy 2.4's ``unique``
    imports ``numpy.ma`` on first use (20 ms of a build's start-up, measured).
    """
    rows = np.asarray(rows)
    if len(rows) == 0:
        return 0
    ordered = rows[np.lexsort(rows.T[::-1])]
    return int(1 + np.count_nonzero(np.any(ordered[1:] != ordered[:-1], axis=1)))


def count_bodies(faces: np.ndarray) -> int:
    """Number of connected groups of faces (faces sharing a vertex are connected)."""
    labels = np.arange(int(faces.max()) + 1)
    while True:
        merged = labels.copy()
        np.minimum.at(merged, faces, labels[faces].min(axis=1, keepdims=True))
        merged = merged[merged]
        if np.array_equal(merged, labels):
            return int(np.count_nonzero(np.bincount(labels[faces].ravel())))
        labels = merged


def canonical_order(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reorder vertices (lexicographically) and faces so equal meshes give equal arrays.

    Each face is rotated so its smallest index comes first, which keeps its
    orientation; faces are then sorted.
    """
    order = np.lexsort(vertices.T[::-1])
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    tris = rank[faces]
    first = tris.argmin(axis=1)
    tris = np.take_along_axis(tris, (first[:, None] + np.arange(3)) % 3, axis=1)
    tris = tris[np.lexsort(tris.T[::-1])]
    return vertices[order], tris


def check_part(part: Part) -> None:
    """Raise GeometryError naming the part unless it is one valid closed solid of the intended volume.

    Checks, in order: array shapes and finite values, degenerate (zero-area)
    faces, closed and consistently oriented surface, positive volume, a single
    connected body, and volume within 1 % of ``expected_volume_mm3``.
    """

    def fail(reason: str) -> GeometryError:
        return GeometryError(f"part {part.name!r}: {reason}")

    vertices, faces = np.asarray(part.vertices_mm), np.asarray(part.faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.isfinite(vertices).all():
        raise fail("vertices must be a finite (N, 3) array")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) < 4 or not np.issubdtype(faces.dtype, np.integer):
        raise fail("faces must be an integer (M, 3) array with M >= 4")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise fail("a face refers to a vertex that does not exist")
    topology = mesh_topology(vertices, faces)
    if topology.degenerate_faces:
        raise fail(f"{topology.degenerate_faces} degenerate (zero-area) face(s)")
    if not topology.is_closed_and_oriented:
        raise fail("surface is not closed and consistently oriented"
                   " (an edge is not shared by exactly two faces in opposite directions)")
    volume = topology.volume_mm3
    if volume <= 0:
        raise fail(f"volume {volume:.6g} mm^3 is not positive (faces point inwards?)")
    if topology.bodies != 1:
        raise fail(f"mesh has {topology.bodies} separate bodies, expected 1")
    expected = part.expected_volume_mm3
    if not abs(volume - expected) <= VOLUME_TOLERANCE_FRAC * abs(expected):
        raise fail(f"volume {volume:.6g} mm^3 differs from the expected {expected:.6g} mm^3 by more than 1 %")

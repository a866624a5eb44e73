"""Measurements on finished meshes: rays, walls, cavities, overlaps, and a manifold round trip.

These judge the arrays that are exported (or read back from disk), not the
shape records that made them, so a check built on them can catch a part that
was edited or broken after it was built.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from manifold3d import Error, Manifold, Mesh, OpType

from .mesh import MeshTopology, mesh_topology
from .parts import tube

_RAY_EPS = 1e-9
#: ray-face pairs tested in one batch by :func:`ray_hits` (about 2 MB per R × F array)
RAY_FACE_PAIRS = 1 << 18


def ray_hits(vertices: np.ndarray, faces: np.ndarray, origins, directions) -> list[np.ndarray]:
    """Per ray, the sorted distances at which it crosses the surface (Möller–Trumbore).

    ``origins`` and ``directions`` are (R, 3) (or one ray, (3,)); rays are
    tested against all faces at once (an R × F array, in batches of
    :data:`RAY_FACE_PAIRS`), so a part's wall and fit probes cost one call. Hits closer than 1e-6 mm to each other (a ray
    through a shared edge) count once.
    """
    o = np.atleast_2d(np.asarray(origins, dtype=float))
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    o, d = np.broadcast_arrays(o, d)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    # rays in batches of at most RAY_FACE_PAIRS ray-face pairs: a score of R × F arrays at a time
    # (a dense 1 MiB STL has 20 000 faces; all probes of one part at once took over 300 MB)
    step = max(1, RAY_FACE_PAIRS // max(len(faces), 1))
    if len(o) > step:
        return [hits for start in range(0, len(o), step)
                for hits in ray_hits(vertices, faces, o[start:start + step], d[start:start + step])]
    v0 = vertices[faces[:, 0]]
    e1, e2 = vertices[faces[:, 1]] - v0, vertices[faces[:, 2]] - v0
    # written out per coordinate on R × F arrays: np.cross and einsum on R × F × 3 took 1.5 times
    # as long (measured on the template's 91 validation calls, 0.070 s against 0.049 s)
    (dx, dy, dz), (ox, oy, oz) = (c[:, None] for c in d.T), (c[:, None] for c in o.T)
    (ax, ay, az), (bx, by, bz), (cx, cy, cz) = v0.T, e1.T, e2.T
    px, py, pz = dy * cz - dz * cy, dz * cx - dx * cz, dx * cy - dy * cx  # d × e2
    det = bx * px + by * py + bz * pz
    ok = np.abs(det) > _RAY_EPS
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tx, ty, tz = ox - ax, oy - ay, oz - az  # origin - v0
    u = (tx * px + ty * py + tz * pz) * inv
    qx, qy, qz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx  # (origin - v0) × e1
    v = (qx * dx + qy * dy + qz * dz) * inv
    dist = (cx * qx + cy * qy + cz * qz) * inv
    hit = ok & (u >= -1e-12) & (v >= -1e-12) & (u + v <= 1 + 1e-12) & (dist > _RAY_EPS)
    out = []
    for row, mask in zip(dist, hit):
        distances = np.sort(row[mask])
        if distances.size:
            distances = distances[np.concatenate([[True], np.diff(distances) > 1e-6])]
        out.append(distances)
    return out


def ray_hit_distances(vertices: np.ndarray, faces: np.ndarray, origin, direction) -> np.ndarray:
    """Sorted distances along one ray at which it crosses the surface (see :func:`ray_hits`)."""
    return ray_hits(vertices, faces, origin, direction)[0]


def walls_along_mm(vertices, faces, origins, directions) -> np.ndarray:
    """Per ray from inside a cavity, the thickness of the first wall it meets (inf when none)."""
    return np.array([float(h[1] - h[0]) if h.size >= 2 else float("inf")
                     for h in ray_hits(vertices, faces, origins, directions)])


def free_distances_mm(vertices, faces, origins, directions) -> np.ndarray:
    """Per ray from a point in empty space, the distance to the first surface (inf: none)."""
    return np.array([float(h[0]) if h.size else float("inf")
                     for h in ray_hits(vertices, faces, origins, directions)])


def wall_along_mm(vertices, faces, origin, direction) -> float:
    """Thickness of the first wall a ray from inside a cavity meets (inf when it meets none)."""
    return float(walls_along_mm(vertices, faces, origin, direction)[0])


def free_distance_mm(vertices, faces, origin, direction) -> float:
    """Distance from a point in empty space to the first surface along a ray (inf: none)."""
    return float(free_distances_mm(vertices, faces, origin, direction)[0])


def inside(vertices, faces, points) -> np.ndarray:
    """Per point, ray parity along a slightly oblique direction (avoids running along edges)."""
    return np.array([h.size % 2 == 1 for h in ray_hits(vertices, faces, points, (0.123, 0.456, 0.881))])


def is_inside(vertices, faces, point) -> bool:
    """Ray parity along a slightly oblique direction (avoids running along edges)."""
    return bool(inside(vertices, faces, point)[0])


def to_manifold(vertices: np.ndarray, faces: np.ndarray) -> Manifold:
    """A manifold3d solid of a mesh (check ``status()`` before use)."""
    mesh = Mesh(vert_properties=np.array(vertices, dtype=np.float32, order="C"),
                tri_verts=np.array(faces, dtype=np.uint32, order="C"))  # contiguous, writable copies
    return Manifold(mesh)


@dataclass(frozen=True)
class MeshReport:
    """A mesh's topology (:class:`~fabgen.geometry.mesh.MeshTopology`) and its manifold3d round trip."""

    topology: MeshTopology
    manifold_status: str  # manifold3d's import status
    manifold_volume_mm3: float  # volume after the manifold3d round trip
    overlap_mm3: float  # volume counted twice by the mesh's bodies (self-intersection)


def inspect_mesh(vertices: np.ndarray, faces: np.ndarray, solid: Manifold | None = None) -> MeshReport:
    """Closedness, orientation, degeneracy, bodies and a manifold3d round trip of one mesh.

    ``solid``: the mesh already made a manifold (:func:`to_manifold`), so a caller
    that needs it for other measurements converts it once.
    """
    solid = to_manifold(vertices, faces) if solid is None else solid
    status = solid.status()
    manifold_volume = float(solid.volume()) if status == Error.NoError else float("nan")
    overlap = 0.0
    if status == Error.NoError:
        pieces = solid.decompose()
        if len(pieces) > 1:
            union = Manifold.batch_boolean(pieces, OpType.Add)
            overlap = float(sum(p.volume() for p in pieces) - union.volume())
    return MeshReport(topology=mesh_topology(vertices, faces), manifold_status=status.name,
                      manifold_volume_mm3=manifold_volume, overlap_mm3=overlap)


def transform_points(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Apply a 4 × 4 homogeneous transform to (N, 3) points."""
    m = np.asarray(matrix, dtype=float)
    return np.asarray(points, dtype=float) @ m[:3, :3].T + m[:3, 3]


def planar_pose(x_mm: float, y_mm: float, heading_rad: float) -> np.ndarray:
    """4 × 4 transform of a rotation by ``heading_rad`` about z, then a shift in the x-y plane."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    return np.array([[c, -s, 0.0, x_mm], [s, c, 0.0, y_mm], [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def moved(solid: Manifold, pose: np.ndarray) -> Manifold:
    """A solid moved by a 4 × 4 rigid transform."""
    return solid.transform(np.asarray(pose, dtype=float)[:3, :4])


def overlap_volume_mm3(a: Manifold, b: Manifold) -> float:
    """Volume shared by two solids."""
    return float((a ^ b).volume())


def tube_overlap_mm3(solid: Manifold, path_mm: np.ndarray, diameter_mm: float,
                     segments: int = 24) -> float:
    """Volume of solid material that a round tube along ``path_mm`` (K × 3 points) cuts."""
    return float((solid ^ tube(path_mm, diameter_mm / 2.0, segments)).volume())

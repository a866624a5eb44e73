"""Binary STL serialisation of a triangle mesh (numpy only, deterministic)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from fabgen.errors import ExportError

HEADER_BYTES = 80

FACET_DTYPE = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attributes", "<u2")])
"""One 50-byte binary STL facet record."""


def _header(text: str) -> bytes:
    """80-byte ASCII header padded with spaces; must not start with 'solid' (that marks ASCII STL)."""
    try:
        raw = text.encode("ascii")
    except UnicodeEncodeError as exc:
        raise ExportError(f"STL header must be ASCII, got {text!r}") from exc
    if len(raw) > HEADER_BYTES:
        raise ExportError(f"STL header is {len(raw)} bytes, at most {HEADER_BYTES} allowed")
    if raw.lstrip().lower().startswith(b"solid"):
        raise ExportError("STL header must not start with 'solid' (readers would take the file for ASCII STL)")
    return raw.ljust(HEADER_BYTES, b" ")


class Mesh(Protocol):
    """What the exporters take: a named triangle mesh, e.g. :class:`fabgen.geometry.Part`."""

    name: str
    vertices_mm: np.ndarray  # (N, 3), mm
    faces: np.ndarray  # (M, 3) vertex indices, counter-clockwise seen from outside


def export_stl(part: Mesh, transform: np.ndarray | None = None, header: str | None = None) -> bytes:
    """Serialise a part's mesh as binary STL.

    Args:
        part: The part (its ``vertices_mm`` and ``faces``; ``name`` gives the default header).
        transform: 4 × 4 placement applied to the vertices first (e.g. the part's print
            orientation), or None to write the part in its own frame.
        header: ASCII text for the 80-byte header (padded with spaces); default
            ``"fabgen <name>"``.

    Returns:
        ``84 + 50 * M`` bytes: header, uint32 facet count, then per facet the
        unit normal, three vertices (float32) and a zero uint16.
    """
    vertices_mm, faces = part.vertices_mm, part.faces
    header = f"fabgen {part.name}" if header is None else header
    if transform is not None:
        m = np.asarray(transform, dtype=np.float64)
        vertices_mm = np.asarray(vertices_mm, dtype=np.float64) @ m[:3, :3].T + m[:3, 3]
    vertices = np.asarray(vertices_mm, dtype=np.float64)
    tris = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ExportError(f"vertices must be an (N, 3) array, got shape {vertices.shape}")
    if tris.ndim != 2 or tris.shape[1] != 3 or not np.issubdtype(tris.dtype, np.integer):
        raise ExportError(f"faces must be an integer (M, 3) array, got shape {tris.shape}")
    if len(tris) and (tris.min() < 0 or tris.max() >= len(vertices)):
        raise ExportError("a face refers to a vertex that does not exist")
    corners = vertices[tris]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
    facets = np.zeros(len(tris), dtype=FACET_DTYPE)
    facets["normal"] = normals
    facets["vertices"] = corners
    return _header(header) + np.uint32(len(tris)).astype("<u4").tobytes() + facets.tobytes()


def read_stl(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (float64) and faces of a binary STL, with equal corners merged into one vertex.

    Raises ExportError for data that is not a complete binary STL.
    """
    if len(data) < HEADER_BYTES + 4:
        raise ExportError(f"not a binary STL: {len(data)} bytes")
    count = int(np.frombuffer(data, dtype="<u4", count=1, offset=HEADER_BYTES)[0])
    if len(data) != HEADER_BYTES + 4 + count * FACET_DTYPE.itemsize:
        raise ExportError(f"not a binary STL: {count} facets need "
                          f"{HEADER_BYTES + 4 + count * FACET_DTYPE.itemsize} bytes, got {len(data)}")
    facets = np.frombuffer(data, dtype=FACET_DTYPE, count=count, offset=HEADER_BYTES + 4)
    corners = facets["vertices"].reshape(-1, 3)
    vertices, inverse = np.unique(corners, axis=0, return_inverse=True)
    return vertices.astype(np.float64), inverse.reshape(-1, 3).astype(np.int64)

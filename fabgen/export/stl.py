"""Binary STL serialisation of a triangle mesh (numpy only, deterministic), and reading binary or ASCII STL."""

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
    """Vertices (float64) and faces of a binary or ASCII STL, with equal corners merged into one vertex.

    Binary when the size is what its facet count says (whatever its header
    starts with), ASCII when it starts with ``solid``. Raises ExportError, in
    one line, for data that is neither, for no facets and for a coordinate that
    is not finite.
    """
    if len(data) >= HEADER_BYTES + 4:
        count = int(np.frombuffer(data, dtype="<u4", count=1, offset=HEADER_BYTES)[0])
        binary = len(data) == HEADER_BYTES + 4 + count * FACET_DTYPE.itemsize
    else:
        count, binary = 0, False
    if binary:
        facets = np.frombuffer(data, dtype=FACET_DTYPE, count=count, offset=HEADER_BYTES + 4)
        corners = facets["vertices"].reshape(-1, 3).astype(np.float64)
    elif data.lstrip()[:5].lower() == b"solid":
        corners = _ascii_corners(data)
    elif len(data) < HEADER_BYTES + 4:
        raise ExportError(f"not a binary STL ({len(data)} bytes) nor an ASCII one (no 'solid' at the start)")
    else:
        raise ExportError(f"not a binary STL ({count} facets need "
                          f"{HEADER_BYTES + 4 + count * FACET_DTYPE.itemsize} bytes, got {len(data)}) "
                          "nor an ASCII one (no 'solid' at the start)")
    if not len(corners):
        raise ExportError("not a usable STL: it has no facets")
    bad = ~np.all(np.isfinite(corners), axis=1)
    if np.any(bad):
        raise ExportError(f"not a usable STL: facet {int(np.argmax(bad)) // 3 + 1} has a coordinate "
                          "that is not a finite number")
    vertices, inverse = unique_rows(corners)
    return vertices, inverse.reshape(-1, 3)


def unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of a finite float array in lexicographic order, and each row's index among them.

    What ``np.unique(rows, axis=0, return_inverse=True)`` gives, by a ``lexsort`` of the
    columns: ``unique`` sorts the rows as one structured field each, 1.26 ms against 0.40 ms
    for an 812-face link (measured), and validate merges the corners of every STL it reads.
    """
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    new = np.empty(len(rows), dtype=bool)
    new[:1] = True
    np.any(ordered[1:] != ordered[:-1], axis=1, out=new[1:])
    inverse = np.empty(len(rows), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


#: an ASCII STL facet, line by line: the keywords and how many numbers follow them
_FACET = (("facet normal", 3), ("outer loop", 0), ("vertex", 3), ("vertex", 3), ("vertex", 3),
          ("endloop", 0), ("endfacet", 0))


def _ascii_corners(data: bytes) -> np.ndarray:
    """The facets' corners (3K x 3) of an ASCII STL: ``solid`` ... ``facet normal`` ... ``endsolid``.

    Read here rather than with trimesh, which is not a dependency of fabgen
    (a test extra, about 1 s to import) and which reads a damaged file without
    saying where; the grammar is seven keywords. Every problem names its line.
    """
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as error:
        raise ExportError(f"not an ASCII STL: byte {error.start} is not ASCII text") from None
    lines = [(n, line.split()) for n, line in enumerate(text.splitlines(), start=1) if line.strip()]
    corners: list[list[float]] = []
    at = 0
    while at < len(lines):
        number, words = lines[at]
        if words[0].lower() != "solid":
            raise _ascii_error(number, "'solid'", words)
        at += 1
        while at < len(lines) and lines[at][1][0].lower() == "facet":
            for keyword, count in _FACET:
                if at == len(lines):
                    raise ExportError(f"ASCII STL ends inside a facet (expected {keyword!r})")
                number, words = lines[at]
                size = len(keyword.split())
                if [w.lower() for w in words[:size]] != keyword.split() or len(words) != size + count:
                    raise _ascii_error(number, f"'{keyword}'" + " and 3 numbers" * bool(count), words)
                if count:
                    try:
                        numbers = [float(w) for w in words[size:]]
                    except ValueError:
                        raise _ascii_error(number, f"'{keyword}' and 3 numbers", words) from None
                    if keyword == "vertex":
                        corners.append(numbers)
                at += 1
        if at == len(lines) or lines[at][1][0].lower() != "endsolid":
            if at == len(lines):
                raise ExportError("ASCII STL ends without 'endsolid'")
            raise _ascii_error(lines[at][0], "'facet normal' or 'endsolid'", lines[at][1])
        at += 1
    return np.array(corners, dtype=np.float64).reshape(-1, 3)


def _ascii_error(line: int, expected: str, words: list[str]) -> ExportError:
    got = " ".join(words)
    return ExportError(f"ASCII STL line {line}: expected {expected}, got {got[:40]!r}")

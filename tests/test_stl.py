"""Tests for fabgen.export.stl: binary STL bytes."""

from __future__ import annotations

import io
import struct
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from fabgen.errors import ExportError
from fabgen.export.stl import export_stl
from fabgen.geometry import LinkShape, build_link

SWITCHED_LINK = LinkShape(length_mm=14.0, height_mm=16.0, width_mm=25.0, flexure_thickness_mm=2.5,
                          flexure_width_mm=21.0, tab_mm=4.0, pocket_clearance_mm=0.15, tendon_offset_mm=6.0,
                          channel_diameter_mm=1.3, chamfer_mm=0.4, entry_side=1, exit_side=-1,
                          has_proximal_pocket=True, has_distal_pocket=True)


@pytest.fixture(scope="module")
def part():
    return build_link(SWITCHED_LINK, "link_2")


def test_round_trip_through_trimesh(part):
    data = export_stl(part)
    mesh = trimesh.load(io.BytesIO(data), file_type="stl")
    assert len(mesh.faces) == len(part.faces)
    assert mesh.is_volume
    assert mesh.volume == pytest.approx(part.volume_mm3, rel=1e-5)
    assert np.allclose(mesh.bounds, np.asarray(part.bounds_mm), atol=1e-5)


def test_layout(part):
    data = export_stl(part)
    m = len(part.faces)
    assert len(data) == 84 + 50 * m
    assert data[:80] == b"fabgen link_2".ljust(80, b" ")
    assert struct.unpack("<I", data[80:84]) == (m,)
    normal_and_corners = struct.unpack("<12f", data[84:132])
    attribute = struct.unpack("<H", data[132:134])
    v = part.vertices_mm[part.faces[0]]
    assert np.allclose(np.reshape(normal_and_corners[3:], (3, 3)), v, atol=1e-5)
    expected = np.cross(v[1] - v[0], v[2] - v[0])
    assert np.allclose(normal_and_corners[:3], expected / np.linalg.norm(expected), atol=1e-6)
    assert attribute == (0,)


def test_normals_point_outwards(part):
    data = export_stl(part)
    records = np.frombuffer(data, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")], offset=84)
    centroid = part.vertices_mm.mean(axis=0)
    # signed volume from the stored triangles, oriented by the stored normals' winding
    v = records["v"].astype(np.float64) - centroid
    assert np.einsum("ij,ij->", v[:, 0], np.cross(v[:, 1], v[:, 2])) / 6 == pytest.approx(part.volume_mm3, rel=1e-5)
    assert np.allclose(np.linalg.norm(records["n"], axis=1), 1.0, atol=1e-6)


def test_is_deterministic(part):
    assert export_stl(part) == export_stl(part)


def mesh(vertices, faces, name="test"):
    return SimpleNamespace(name=name, vertices_mm=np.asarray(vertices), faces=np.asarray(faces))


def test_a_transform_places_the_part_and_the_name_is_the_header(part):
    shift = np.eye(4)
    shift[:3, :3] = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    shift[:3, 3] = (1.0, 2.0, 3.0)
    data = export_stl(part, shift)
    assert data[:80] == b"fabgen link_2".ljust(80, b" ")
    corners = np.frombuffer(data, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")], offset=84)["v"]
    expected = part.vertices_mm[part.faces] @ shift[:3, :3].T + shift[:3, 3]
    assert np.allclose(corners, expected, atol=1e-5)


def test_empty_mesh():
    data = export_stl(mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)))
    assert len(data) == 84 and data[80:] == b"\0\0\0\0"


@pytest.mark.parametrize("header", ["x" * 81, "solid fabgen", "café"])
def test_bad_header_raises(header):
    with pytest.raises(ExportError):
        export_stl(mesh(np.eye(3), [[0, 1, 2]]), header=header)


def test_bad_arrays_raise():
    with pytest.raises(ExportError):
        export_stl(mesh(np.eye(3), [[0, 1, 3]]))
    with pytest.raises(ExportError):
        export_stl(mesh(np.eye(3)[:, :2], [[0, 1, 2]]))
    with pytest.raises(ExportError):
        export_stl(mesh(np.eye(3), np.array([[0.0, 1.0, 2.0]])))


def test_read_stl_round_trip_merges_corners():
    from fabgen.export.stl import read_stl

    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    data = export_stl(mesh(np.asarray(box.vertices), np.asarray(box.faces)))
    vertices, faces = read_stl(data)
    assert len(vertices) == 8 and faces.shape == (12, 3)
    assert np.allclose(trimesh.Trimesh(vertices, faces, process=False).volume, 6.0)
    with pytest.raises(ExportError, match="not a binary STL"):
        read_stl(data[:-10])


@pytest.mark.parametrize("count", [1, 2, 17, 3000])
def test_unique_rows_is_numpys_unique_over_rows(count):
    """The lexsort merge gives what ``np.unique(axis=0, return_inverse=True)`` gives, ties included."""
    from fabgen.export.stl import unique_rows

    rng = np.random.default_rng(count)
    rows = rng.integers(-2, 3, (count, 3)) * 0.25  # few values: many repeated rows and ties per column
    rows[::5, 1] = -0.0
    distinct, inverse = unique_rows(rows)
    want, want_inverse = np.unique(rows, axis=0, return_inverse=True)
    assert np.array_equal(distinct, want) and np.array_equal(inverse, want_inverse.reshape(-1))
    assert np.array_equal(distinct[inverse], rows)

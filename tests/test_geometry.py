"""Tests for fabgen.geometry: flexure and link builders, Part checks."""

from __future__ import annotations

import ast
import dataclasses
import pathlib

import numpy as np
import pytest
import trimesh

import meshtools

from fabgen.enums import ChannelKind
from fabgen.errors import GeometryError
from fabgen.geometry import FlexureShape, LinkShape, Part, build_flexure, build_link, check_part, make_part

FLEXURE = FlexureShape(length_mm=13.0, tab_mm=4.0, thickness_mm=2.5, width_mm=21.0)


def link_shape(entry: int, exit: int, *, proximal: bool = True, distal: bool = True, anchor: bool = False,
               **overrides: float) -> LinkShape:
    """A link of the reference finger."""
    fields = dict(length_mm=14.0, height_mm=16.0, width_mm=25.0, flexure_thickness_mm=2.5, flexure_width_mm=21.0,
                  tab_mm=4.0, pocket_clearance_mm=0.15, tendon_offset_mm=6.0, channel_diameter_mm=1.3,
                  chamfer_mm=0.4, entry_side=entry, exit_side=exit, has_proximal_pocket=proximal,
                  has_distal_pocket=distal, has_anchor=anchor)
    fields.update(overrides)
    return LinkShape(**fields)


LINKS = {
    "base_straight": link_shape(1, 1, proximal=False),
    "middle_straight": link_shape(1, 1),
    "middle_crossing_plus_minus": link_shape(1, -1),
    "middle_crossing_minus_plus": link_shape(-1, 1),
    "tip_anchor": link_shape(1, 1, distal=False, anchor=True),
    "tip_crossing_anchor": link_shape(-1, 1, distal=False, anchor=True),
}


@pytest.fixture(scope="module")
def built() -> dict[str, Part]:
    return {name: build_link(shape, name) for name, shape in LINKS.items()}


def is_solid(part: Part, point: tuple[float, float, float]) -> bool:
    return meshtools.is_solid(part.vertices_mm, part.faces, point)


def box_mesh(lo=(0.0, 0.0, 0.0), size=(1.0, 2.0, 3.0)) -> tuple[np.ndarray, np.ndarray]:
    box = trimesh.creation.box(extents=size)
    return np.asarray(box.vertices) + np.asarray(size) / 2 + np.asarray(lo), np.asarray(box.faces, dtype=np.int64)


# ---------------------------------------------------------------- flexure


def test_flexure_volume_and_bounds_are_exact():
    part = build_flexure(FLEXURE, "flexure_1")
    assert part.volume_mm3 == pytest.approx(21.0 * 2.5 * 21.0, rel=1e-9)
    assert part.expected_volume_mm3 == pytest.approx(21.0 * 2.5 * 21.0, rel=1e-12)
    assert part.bounds_mm == ((0.0, -1.25, -10.5), (21.0, 1.25, 10.5))
    assert trimesh.Trimesh(part.vertices_mm, part.faces, process=False).is_volume


def test_part_arrays_are_read_only_with_fixed_dtypes():
    part = build_flexure(FLEXURE, "flexure_1")
    assert part.vertices_mm.dtype == np.float64 and part.faces.dtype == np.int64
    with pytest.raises(ValueError):
        part.vertices_mm[0, 0] = 1.0
    with pytest.raises(ValueError):
        part.faces[0, 0] = 1


def test_bad_flexure_raises():
    with pytest.raises(GeometryError, match="thickness_mm"):
        FlexureShape(length_mm=13.0, tab_mm=4.0, thickness_mm=0.0, width_mm=21.0)


# ---------------------------------------------------------------- links: validity


@pytest.mark.parametrize("name", LINKS)
def test_link_is_one_closed_volume_of_expected_size(built, name):
    part = built[name]
    mesh = trimesh.Trimesh(part.vertices_mm, part.faces, process=False)
    assert mesh.is_volume
    assert len(mesh.split(only_watertight=False)) == 1
    assert mesh.volume == pytest.approx(part.volume_mm3, rel=1e-9)
    assert part.volume_mm3 == pytest.approx(part.expected_volume_mm3, rel=0.01)
    s = LINKS[name]
    assert part.bounds_mm == ((0.0, -8.0, -12.5), (14.0, 8.0, 12.5))
    # the cutters remove more than the pockets alone: channel, chamfers and anchor are there
    pockets = s.pocket_count * 4.15 * 2.8 * 21.3
    assert part.volume_mm3 < 14 * 16 * 25 - pockets - np.pi * 0.65**2 * 10


def test_expected_volume_counts_the_channel_precisely(built):
    """The mesh differs from the analytic volume only by the polygonal circles (< 1 mm^3)."""
    for part in built.values():
        assert 0 < part.volume_mm3 - part.expected_volume_mm3 < 1.0, part.name


def test_channel_kind():
    assert LINKS["middle_straight"].channel_kind is ChannelKind.STRAIGHT
    assert LINKS["middle_crossing_plus_minus"].channel_kind is ChannelKind.CROSSING
    assert LINKS["tip_crossing_anchor"].channel_kind is ChannelKind.CROSSING


def test_shapes_import_no_mesh_kernel():
    """The manifest reads shapes back: fabgen.geometry.shapes must not load manifold3d."""
    import subprocess
    import sys

    code = ("import sys; import fabgen.geometry.shapes, fabgen.manifest; "
            "print(sorted(m for m in ('manifold3d', 'fabgen.geometry.parts') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=pathlib.Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "[]"


def test_channel_sides_follow_the_joints():
    from fabgen.geometry import channel_sides

    sides = (-1, 1, 1)  # joint 1 switched
    assert [channel_sides(sides, m) for m in range(4)] == [(-1, -1), (-1, 1), (1, 1), (1, 1)]


def test_build_is_deterministic():
    a = build_link(LINKS["middle_crossing_plus_minus"], "link")
    b = build_link(LINKS["middle_crossing_plus_minus"], "link")
    assert np.array_equal(a.vertices_mm, b.vertices_mm) and np.array_equal(a.faces, b.faces)


# ---------------------------------------------------------------- links: the channel goes through


@pytest.mark.parametrize("name", LINKS)
def test_channel_enters_proximal_face_on_entry_side(built, name):
    part, s = built[name], LINKS[name]
    y = s.entry_side * 6.0
    assert not is_solid(part, (1.0, y, 0.0))
    assert is_solid(part, (1.0, -y, 0.0))
    assert is_solid(part, (1.0, y + 0.9, 0.0))  # just outside the channel wall


@pytest.mark.parametrize("name", LINKS)
def test_channel_leaves_distal_end_on_exit_side(built, name):
    part, s = built[name], LINKS[name]
    y = s.exit_side * 6.0
    assert not is_solid(part, (13.0, y, 0.0))
    assert is_solid(part, (13.0, -y, 0.0))


@pytest.mark.parametrize("name", LINKS)
def test_mid_length_axis_is_empty_only_when_crossing(built, name):
    part, s = built[name], LINKS[name]
    assert is_solid(part, (7.0, 0.0, 0.0)) == (s.channel_kind == "straight")


@pytest.mark.parametrize("name", ["middle_crossing_plus_minus", "middle_crossing_minus_plus", "tip_crossing_anchor"])
def test_crossing_channel_follows_the_diagonal(built, name):
    part, s = built[name], LINKS[name]
    y0, y1 = 6.0 * s.entry_side, 6.0 * s.exit_side
    a, end = 4.15, 14.0 - 4.15
    for f in (0.25, 0.75):
        x, y = a + f * (end - a), y0 + f * (y1 - y0)
        assert not is_solid(part, (x, y, 0.0))
        assert is_solid(part, (x, y, 1.5))  # beside the channel, across the width
    assert not is_solid(part, (a, y0, 0.0)) and not is_solid(part, (end, y1, 0.0))  # the bends


@pytest.mark.parametrize("name", ["base_straight", "middle_straight", "tip_anchor"])
def test_straight_channel_stays_on_its_side(built, name):
    part, s = built[name], LINKS[name]
    assert not is_solid(part, (7.0, 6.0 * s.entry_side, 0.0))
    assert is_solid(part, (7.0, -6.0 * s.entry_side, 0.0))


@pytest.mark.parametrize("name", LINKS)
def test_mouths_are_chamfered(built, name):
    part, s = built[name], LINKS[name]
    y_in = s.entry_side * 6.0 + 0.65 + 0.2  # outside the channel, inside the chamfer near the face
    assert not is_solid(part, (0.05, y_in, 0.0))
    assert is_solid(part, (0.6, y_in, 0.0))
    y_out = s.exit_side * 6.0 + 0.65 + 0.2
    if not s.has_anchor:
        assert is_solid(part, (13.4, y_out, 0.0))
    assert not is_solid(part, (13.95, y_out, 0.0))  # distal chamfer, or inside the anchor


def test_tip_anchor_pocket(built):
    for name in ("tip_anchor", "tip_crossing_anchor"):
        part, s = built[name], LINKS[name]
        y = 6.0 * s.exit_side
        assert not is_solid(part, (14.0 - 2.5, y + 1.0, 0.0))  # inside the 3 mm anchor, outside the channel
        assert is_solid(part, (14.0 - 3.5, y + 1.0, 0.0))  # beyond the anchor depth: wall around the channel
        assert not is_solid(part, (14.0 - 3.5, y, 0.0))  # the channel reaches the anchor


# ---------------------------------------------------------------- links: pockets


@pytest.mark.parametrize("name", LINKS)
def test_pockets(built, name):
    part, s = built[name], LINKS[name]
    a = 4.15
    for has_pocket, inside, beyond in (
        (s.has_proximal_pocket, 0.5 * a, a + 0.3),
        (s.has_distal_pocket, 14.0 - 0.5 * a, 14.0 - a - 0.3),
    ):
        assert is_solid(part, (inside, 0.0, 0.0)) != has_pocket
        assert is_solid(part, (beyond, 0.0, 0.0))
        if has_pocket:
            assert not is_solid(part, (inside, 1.25 + 0.1, 10.5 + 0.1))  # clearance around the flexure
            assert is_solid(part, (inside, 1.4 + 0.3, 0.0))
            assert is_solid(part, (inside, 0.0, 10.65 + 0.3))


# ---------------------------------------------------------------- bad shapes


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"tendon_offset_mm": 7.4, "chamfer_mm": 0.0}, "tendon_offset_mm.*channel would break"),  # 7.4 + 0.65 >= 8
        ({"tendon_offset_mm": 7.0}, "chamfer_mm.*chamfer would break"),  # channel fits, chamfer does not
        ({"length_mm": 8.3}, "length_mm"),  # == 2 * (tab + c)
        ({"length_mm": 8.0}, "length_mm"),
        ({"height_mm": 2.5}, "height_mm"),
        ({"flexure_width_mm": 25.0}, "width_mm"),
        ({"tendon_offset_mm": 1.5}, "pocket"),
        ({"channel_diameter_mm": 0.0}, "channel_diameter_mm"),
        ({"length_mm": -14.0}, "length_mm"),
        ({"chamfer_mm": -0.1}, "chamfer_mm"),
        ({"entry_side": 0}, "entry_side"),
        ({"length_mm": float("nan")}, "length_mm"),
    ],
)
def test_impossible_link_raises(overrides, match):
    with pytest.raises(GeometryError, match=match):
        link_shape(1, 1, **overrides)


def test_crossing_link_that_is_too_short_raises():
    with pytest.raises(GeometryError, match="length_mm"):
        link_shape(1, -1, proximal=False, length_mm=8.3)
    link_shape(1, 1, proximal=False, length_mm=8.3)  # one pocket, straight: fine


def test_crossing_channel_that_would_cut_a_pocket_raises():
    with pytest.raises(GeometryError, match="crossing"):
        link_shape(1, -1, length_mm=8.6, tendon_offset_mm=2.6, chamfer_mm=0.2)


def test_bad_anchor_raises():
    with pytest.raises(GeometryError, match="anchor_diameter_mm"):
        link_shape(1, 1, distal=False, anchor=True, anchor_diameter_mm=1.0)
    with pytest.raises(GeometryError, match="has_distal_pocket"):
        link_shape(1, 1, anchor=True)
    with pytest.raises(GeometryError, match="anchor_depth_mm"):
        link_shape(1, -1, distal=False, anchor=True, anchor_depth_mm=3.6)


def test_validation_also_applies_to_replace():
    with pytest.raises(GeometryError, match="tendon_offset_mm"):
        dataclasses.replace(LINKS["middle_straight"], tendon_offset_mm=7.5)


# ---------------------------------------------------------------- check_part


def test_check_part_accepts_a_box():
    vertices, faces = box_mesh()
    check_part(make_part("box", vertices, faces, 6.0))


def test_check_part_catches_a_hole():
    vertices, faces = box_mesh()
    with pytest.raises(GeometryError, match="'holey'.*closed"):
        check_part(make_part("holey", vertices, faces[1:], 6.0))


def test_check_part_catches_a_flipped_face():
    vertices, faces = box_mesh()
    faces = faces.copy()
    faces[3] = faces[3, ::-1]
    with pytest.raises(GeometryError, match="'flipped'.*oriented"):
        check_part(make_part("flipped", vertices, faces, 6.0))


def test_check_part_catches_an_inside_out_mesh():
    vertices, faces = box_mesh()
    with pytest.raises(GeometryError, match="'inverted'.*not positive"):
        check_part(make_part("inverted", vertices, faces[:, ::-1], 6.0))


def test_check_part_catches_two_bodies():
    v1, f1 = box_mesh()
    v2, f2 = box_mesh(lo=(5.0, 0.0, 0.0))
    vertices, faces = np.vstack([v1, v2]), np.vstack([f1, f2 + len(v1)])
    with pytest.raises(GeometryError, match="'pair'.*2 separate bodies"):
        check_part(make_part("pair", vertices, faces, 12.0))


def test_check_part_catches_a_degenerate_face():
    vertices, faces = box_mesh()
    vertices = vertices.copy()
    vertices[faces[0, 1]] = vertices[faces[0, 0]]  # collapse one edge of face 0
    with pytest.raises(GeometryError, match="degenerate"):
        check_part(make_part("squashed", vertices, faces, 6.0))


def test_check_part_catches_a_volume_mismatch():
    vertices, faces = box_mesh()
    check_part(make_part("box", vertices, faces, 6.0 * 1.0099))
    with pytest.raises(GeometryError, match="'box'.*expected"):
        check_part(make_part("box", vertices, faces, 6.0 * 1.02))


def test_check_part_on_built_parts_with_a_face_removed(built):
    part = built["middle_crossing_plus_minus"]
    with pytest.raises(GeometryError, match="closed"):
        check_part(make_part(part.name, part.vertices_mm, part.faces[:-1], part.expected_volume_mm3))


# ---------------------------------------------------------------- dependencies


def imported_modules(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    names |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}
    return {name.split(".")[0] for name in names}


def test_geometry_never_imports_trimesh():
    package = pathlib.Path(__file__).resolve().parents[1] / "fabgen"
    files = sorted((package / "geometry").glob("*.py")) + [package / "export" / "stl.py"]
    for path in files:
        assert "trimesh" not in imported_modules(path), path
    assert "manifold3d" not in imported_modules(package / "export" / "stl.py")

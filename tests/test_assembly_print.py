"""PrusaSlicer slices every part issue 10 added or changed, and its G-code keeps each feature open.

Each part's STL (print orientation, as written) is sliced alone with the
profile the build writes for it, centred on the bed; the G-code's moves are
mapped back into the part's own frame. A bead is its move's centreline
widened by the width its filament gives (volume over length and layer height).

- the crossing link, on its side: the tendon's bore along the route as the
  G-code prints it (every layer), and no overhanging perimeter or bridge on
  the channel's wall; the kinked channel printed upright, as before this
  issue, fails both (the test can fail);
- a flexure: its labels stay grooves in the top layers, its pin holes open;
- the base: its screw holes, nut traps and rounded exit open; the tip: its
  counterbore; the coupon: its pocket and pin holes.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from slicers import prusa_slicer, slice_file

from fabgen.export.stl import export_stl
from fabgen.geometry import build_link
from fabgen.pipeline import build, read_tree
from fabgen.validation.model import load_finger
from gcode import parse_toolpath

from conftest import SECOND

FILAMENT_MM2 = math.pi * (1.75 / 2) ** 2
CENTRE = np.array([100.0, 100.0])
REQUIRED_BORE_MM = 1.0 + 0.15  # the tendon and validate's margin (geometry/bore.BORE_MARGIN_MM)


class Sliced:
    """One part's G-code moves in the part's frame: bead centrelines, widths, layer bands."""

    def __init__(self, path, part, stl_vertices):
        transform = np.array(part.record.print_transform)
        low, high = stl_vertices.min(axis=0), stl_vertices.max(axis=0)
        shift = CENTRE - (low[:2] + high[:2]) / 2  # PrusaSlicer's --center puts the box's middle there
        keep = path.e > 0
        self.features = np.array(path.features, dtype=object)[keep]
        lengths = np.linalg.norm(path.end[keep] - path.start[keep], axis=1)
        self.top, self.height = path.z[keep], path.height[keep]
        self.width = path.e[keep] * FILAMENT_MM2 / np.maximum(lengths * self.height, 1e-9)
        self.ok = lengths > 1e-6
        rotation = transform[:3, :3]

        def local(xy, z):
            printed = np.column_stack([xy - shift, z])
            return (printed - transform[:3, 3]) @ rotation

        self.a = local(path.start[keep], self.top - self.height / 2)
        self.b = local(path.end[keep], self.top - self.height / 2)
        self.transform, self.shift = transform, shift
        self.layers = np.unique(np.round(path.z[keep], 4))

    def clear_radius_mm(self, points_local: np.ndarray) -> np.ndarray:
        """Per point, the distance to the nearest bead (its band of the layer, its width), in print terms."""
        to_print = lambda p: p @ self.transform[:3, :3].T + self.transform[:3, 3]  # noqa: E731
        pa, pb, q = to_print(self.a), to_print(self.b), to_print(points_local)
        out = np.full(len(q), np.inf)
        ab = (pb - pa)[:, :2]
        for i, point in enumerate(q):
            dz = np.maximum(np.maximum((self.top - self.height) - point[2], point[2] - self.top), 0.0)
            near = (dz < 2.0) & self.ok
            if not np.any(near):
                continue
            ap = point[:2] - pa[near, :2]
            t = np.clip(np.einsum("ij,ij->i", ap, ab[near]) / np.einsum("ij,ij->i", ab[near], ab[near]), 0, 1)
            d = np.linalg.norm(ap - t[:, None] * ab[near], axis=1) - self.width[near] / 2
            out[i] = float(np.min(np.hypot(np.maximum(d, 0.0), dz[near])))
        return out

    def overhang_mm(self, points_local: np.ndarray) -> float:
        """The worst unsupported overhang of the wall above each point, from the beads alone.

        Per point and per layer above it, ``D``: how far across the layer the
        nearest bead's edge is. Going up a layer, a wall that leans in by more
        than the layer's height hangs out further than 45°; where the gap
        closes, a bead must span what the layer below left open (at most its
        width). Returns the worst excess over those limits (<= 0: supported).
        """
        to_print = lambda p: p @ self.transform[:3, :3].T + self.transform[:3, 3]  # noqa: E731
        pa, pb, q = to_print(self.a), to_print(self.b), to_print(points_local)
        ab = (pb - pa)[:, :2]
        worst = -np.inf
        for point in q:
            above = (self.top - self.height >= point[2] - 1e-6) & (self.top - self.height < point[2] + 2.0) & self.ok
            gaps = []
            for top in np.unique(np.round(self.top[above], 4)):
                mine = above & (np.abs(self.top - top) < 1e-4)
                ap = point[:2] - pa[mine, :2]
                t = np.clip(np.einsum("ij,ij->i", ap, ab[mine]) / np.einsum("ij,ij->i", ab[mine], ab[mine]), 0, 1)
                edge = np.linalg.norm(ap - t[:, None] * ab[mine], axis=1) - self.width[mine] / 2
                gaps.append((top, float(np.max([np.min(edge), 0.0])), float(np.median(self.width[mine])),
                             float(np.median(self.height[mine]))))
            for (_, lower, _, _), (_, upper, width, height) in zip(gaps, gaps[1:]):
                if upper > 0:
                    worst = max(worst, (lower - upper) - (height + 0.05))  # a lean of more than 45°
                elif lower > 0:
                    worst = max(worst, 2 * lower - width)  # the gap a closing bead must span
        return float(worst)

    def near(self, points_local: np.ndarray, radius_mm: float) -> np.ndarray:
        """Which beads come within ``radius_mm`` of any of the points (3-D, part frame)."""
        hit = np.zeros(len(self.a), dtype=bool)
        ab = self.b - self.a
        for point in points_local:
            ap = point - self.a
            t = np.clip(np.einsum("ij,ij->i", ap, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0, 1)
            hit |= np.linalg.norm(ap - t[:, None] * ab, axis=1) < radius_mm
        return hit


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    prusa_slicer()
    work = tmp_path_factory.mktemp("assembly-print")
    folder = build(SECOND, work / "out", report=False).out_dir / "sixth"
    from fabgen.manifest import read_manifest

    manifest = read_manifest((folder / "manifest.json").read_bytes(), "manifest.json")
    loaded = load_finger("", read_tree(folder), manifest)
    return work, folder, loaded


def _slice(parts, stem: str, profile: str, stl: bytes | None = None, part=None):
    from fabgen.export.stl import read_stl

    work, folder, loaded = parts
    part = part or loaded[stem]
    data = stl if stl is not None else (folder / "parts" / f"{stem}.stl").read_bytes()
    path = work / f"{stem}.stl"
    path.write_bytes(data)
    text, elapsed = slice_file(path, work / f"{stem}.gcode", "--load", str(folder / "profiles" / profile),
                               "--center", "100,100")
    toolpath = parse_toolpath(text)
    assert not toolpath.errors
    vertices, _ = read_stl(data)
    print(f"\nPrusaSlicer sliced {stem} in {elapsed:.1f} s: {len(np.unique(toolpath.z))} layers")
    return Sliced(toolpath, part, vertices), text


def _route(part) -> np.ndarray:
    from fabgen.geometry.bore import resample

    return resample(np.array(part.record.tendon_route_mm), 0.1)


def _bore_report(sliced: Sliced, part, name: str):
    """The bore as printed along the route, the worst overhang over it, and the beads PrusaSlicer calls
    overhang or bridge on the channel's wall."""
    route = _route(part)
    inner = route[(route[:, 0] > 0.3) & (route[:, 0] < part.shape.length_mm - 0.3)]
    clear = sliced.clear_radius_mm(inner)
    overhang = sliced.overhang_mm(inner[::3])
    flagged = np.isin(sliced.features, ("Overhang perimeter", "Bridge infill"))
    wall = sliced.near(inner, part.shape.channel_diameter_mm / 2 + 1.0)
    print(f"{name}: bore along the route as printed {2 * clear.min():.3f} mm; worst overhang beyond 45° or a "
          f"bead's span {overhang:+.3f} mm; beads PrusaSlicer calls overhang or bridge on the channel's wall "
          f"{int(np.count_nonzero(flagged & wall))}")
    return 2 * clear.min(), overhang


def test_crossing_link_on_its_side_prints_its_channel_open_and_without_overhang(parts):
    _, _, loaded = parts
    part = loaded["link-01-crossing"]
    sliced, text = _slice(parts, "link-01-crossing", "prusaslicer-abs.ini")
    assert len(sliced.layers) == round(part.shape.width_mm / 0.2)  # on its side: 25 mm of 0.2 mm layers
    bore, overhang = _bore_report(sliced, part, "smooth S on its side")
    assert bore >= REQUIRED_BORE_MM
    assert overhang <= 0  # the 60° flanks lean in less than a layer per layer; a bead closes the last slit
    # the only beads PrusaSlicer itself calls bridge or overhang are those closing that slit, at the apex
    inner = _route(part)[5:-5]
    flagged = np.isin(sliced.features, ("Overhang perimeter", "Bridge infill")) & sliced.near(inner, 1.65)
    apex = part.record.print_transform[2][3] + part.shape.layer_mm / 2 + 0.65 * 2
    assert np.all(np.abs(sliced.top[flagged] - apex) < 2 * part.shape.layer_mm)
    # every layer the tendon's circle crosses is open where the tendon runs
    route = _route(part)
    z = route[:, 2]  # local z is up in print; the route lies in z = 0
    crossing = [layer for layer in sliced.layers if layer - 0.2 < part.record.print_transform[2][3] + 0.575
                and layer > part.record.print_transform[2][3] - 0.575]
    assert len(crossing) >= 5 and np.allclose(z, 0)
    assert "; support_material = 0" in text


def test_the_kinked_channel_printed_upright_would_fail_it(parts):
    """The channel before this issue: kinked, printed standing. Its layers close the bore and hang over it."""
    from fabgen.export.plate import ROTATION

    work, folder, loaded = parts
    shape = replace(loaded["link-01-crossing"].shape, bend_radius_mm=0.0, printed_on_side=False, layer_mm=0.0,
                    label=None)
    old = build_link(shape, "link-01-kinked")
    transform = np.eye(4)
    transform[:3, :3] = ROTATION["link-upright"]
    transform[2, 3] = -float(np.min(old.vertices_mm @ ROTATION["link-upright"][2]))
    from fabgen.geometry.shapes import tendon_route_mm
    from fabgen.manifest import frozen

    record = replace(loaded["link-01-crossing"].record, shape=shape, print_transform=frozen(transform),
                     tendon_route_mm=frozen(tendon_route_mm(shape)))
    part = type(loaded["link-01-crossing"])(record, old.vertices_mm, old.faces)
    sliced, _ = _slice(parts, "link-01-kinked", "prusaslicer-abs.ini", export_stl(old, transform), part)
    bore, overhang = _bore_report(sliced, part, "kinked upright")
    assert bore < REQUIRED_BORE_MM and overhang > 0


def _points_in(section, points_2d: np.ndarray) -> np.ndarray:
    from manifold3d import CrossSection

    polygons = [np.asarray(p) for p in section.to_polygons()]
    inside = np.zeros(len(points_2d), dtype=bool)
    for polygon in polygons:  # even-odd over every contour
        a, b = polygon, np.roll(polygon, -1, axis=0)
        y = points_2d[:, 1:2]
        spans = (a[None, :, 1] > y) != (b[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = a[None, :, 0] + (y - a[None, :, 1]) * (b - a)[None, :, 0] / (b - a)[None, :, 1]
        inside ^= np.count_nonzero(spans & (x > points_2d[:, :1]), axis=1) % 2 == 1
    del CrossSection
    return inside


def test_a_flexure_prints_its_labels_as_grooves_and_its_pin_holes_open(parts):
    from manifold3d import JoinType

    from fabgen.geometry.text import label_section

    _, _, loaded = parts
    part = loaded["flexure-03"]
    sliced, _ = _slice(parts, "flexure-03", "prusaslicer-flexure-03.ini")
    shape = part.shape
    for label in shape.labels:
        groove = label_section(label.text, label.em_mm, label.arrow_mm).offset(-0.25, JoinType.Round)
        frame = np.vstack([label.right, label.up, label.normal])
        mid = (sliced.a + sliced.b) / 2
        uvw = (mid - np.array(label.centre_mm)) @ frame.T
        top = uvw[:, 2] > -label.depth_mm  # beads within the label's depth below the face
        in_groove = _points_in(groove, uvw[:, :2])
        bounds = np.array(groove.bounds())
        in_box = np.all((uvw[:, :2] > bounds[:2] - 1.0) & (uvw[:, :2] < bounds[2:] + 1.0), axis=1)
        assert np.count_nonzero(top & in_groove) == 0, label.text  # no bead fills the letters
        assert np.count_nonzero(top & in_box & ~in_groove) > 20, label.text  # the face around them prints
    p = shape.pins
    for x in (shape.tab_mm - p.inset_mm, shape.tab_mm + shape.length_mm + p.inset_mm):
        for z in (-p.offset_mm, p.offset_mm):
            axis = np.array([[x, y, z] for y in np.linspace(-1.1, 1.1, 12)])
            assert sliced.clear_radius_mm(axis).min() >= p.pin_diameter_mm / 2 - 0.1, (x, z)


def _open_along_x(sliced: Sliced, y: float, z: float, x0: float, x1: float) -> float:
    """The clear radius around an axis along x (upright parts: x is the print's height).

    Ends a round body must keep from a hole's floor (its radius) are the caller's to leave out.
    """
    axis = np.array([[x, y, z] for x in np.linspace(x0, x1, 40)])
    return float(sliced.clear_radius_mm(axis).min())


def test_the_base_prints_its_screw_holes_nut_traps_and_rounded_exit_open(parts):
    _, _, loaded = parts
    part = loaded["link-00-base"]
    sliced, _ = _slice(parts, "link-00-base", "prusaslicer-abs.ini")
    m = part.shape.mount
    for z in m.positions_z_mm:
        clear = _open_along_x(sliced, 0.0, z, 0.3, m.hole_depth_mm - m.screw_diameter_mm / 2 - 0.2)
        assert clear >= m.screw_diameter_mm / 2, (z, clear)  # an M3 passes to the hole's end
        # the nut's hexagon is free of beads in every layer it sits in
        from manifold3d import CrossSection

        from fabgen.geometry.features import hexagon_mm

        nut = CrossSection([hexagon_mm(m.nut_flats_mm)]).translate((0.0, z))
        mid = (sliced.a + sliced.b) / 2
        layers = (mid[:, 0] > m.nut_x_mm + 0.1) & (mid[:, 0] < m.nut_x_mm + m.nut_height_mm + 0.1)
        assert np.count_nonzero(layers) > 0
        ends = np.vstack([sliced.a[layers][:, 1:], sliced.b[layers][:, 1:], mid[layers][:, 1:]])
        inside = _points_in(nut, ends)
        edge = sliced.width[layers].max() / 2
        assert np.count_nonzero(inside & _points_in(nut.offset(-edge), ends)) == 0, z
    y = part.shape.entry_side * part.shape.tendon_offset_mm
    mouth = sliced.clear_radius_mm(np.array([[0.1, y, 0.0]]))[0]
    assert mouth > part.shape.channel_diameter_mm / 2 + part.shape.exit_guide.growth_mm / 2


def test_the_tip_prints_its_counterbore_open(parts):
    _, _, loaded = parts
    part = loaded["link-07-tip"]
    sliced, _ = _slice(parts, "link-07-tip", "prusaslicer-abs.ini")
    s = part.shape
    knot = (s.anchor_diameter_mm - 0.5) / 2  # the knot: the counterbore less its room
    clear = _open_along_x(sliced, s.exit_y_mm, 0.0, s.length_mm - s.anchor_depth_mm + knot + 0.2, s.length_mm - 0.3)
    assert clear >= knot  # it seats to the counterbore's floor
    bore, _ = _bore_report(sliced, part, "tip, upright, its jog")
    assert bore >= REQUIRED_BORE_MM


def test_the_fit_coupon_prints_its_pocket_and_pin_holes_open(parts):
    _, _, loaded = parts
    block = loaded["fit-coupon-pocket"]
    sliced, _ = _slice(parts, "fit-coupon-pocket", "prusaslicer-abs.ini")
    s = block.shape
    slot = np.array([[x, 0.0, z] for x in np.linspace(0.3, s.pocket_depth_mm - 1.3, 10)
                     for z in np.linspace(-8, 8, 9)])
    assert sliced.clear_radius_mm(slot).min() >= 1.0  # the 2.5 mm slot is open (its floor left out)
    pin = np.array([[s.pins.inset_mm, y, s.pins.offset_mm] for y in np.linspace(-7.5, 7.5, 16)])
    assert sliced.clear_radius_mm(pin).min() >= s.pins.pin_diameter_mm / 2 - 0.1
    tab = loaded["fit-coupon-tab"]
    tab_sliced, _ = _slice(parts, "fit-coupon-tab", "prusaslicer-flexure-01.ini")
    assert len(tab_sliced.layers) == round(tab.shape.thickness_mm / 0.25)

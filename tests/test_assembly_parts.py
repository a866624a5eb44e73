"""The parts' assembly features as built: the bore as printed, the crossing link on its side, pins, mount, tip."""

import json
import math

import numpy as np
import pytest
from manifold3d import Manifold

from fabgen.geometry.bore import clear_bore_mm, layer_sections, resample
from fabgen.geometry.measure import free_distances_mm, inside
from fabgen.pipeline import build

from conftest import SECOND


def _block_with_hole(radius: float, z_centre: float, section=None) -> Manifold:
    """A 10 mm block (print frame: z up) with a level hole along x at height z_centre."""
    block = Manifold.cube((10.0, 10.0, 10.0))
    if section is None:
        hole = Manifold.cylinder(12.0, radius, circular_segments=256).rotate((0.0, 90.0, 0.0))
    else:
        from manifold3d import CrossSection, FillRule

        hole = Manifold.extrude(CrossSection([section], FillRule.Positive), 12.0)
        hole = hole.transform(np.array([[0, 0, 1.0, 0], [1.0, 0, 0, 0], [0, 1.0, 0, 0]]))  # (u, v, w) -> (w, u, v)
    return block - hole.translate((-1.0, 5.0, z_centre))


def _exact_layered_bore(radius: float, z_centre: float, layer: float) -> float:
    """Closed form: each layer prints its middle's width; the largest circle on the axis inside them."""
    best = np.inf
    for k in range(int(10 / layer)):
        z0, z1 = k * layer, (k + 1) * layer
        mid = (z0 + z1) / 2
        half = math.sqrt(max(radius**2 - (mid - z_centre) ** 2, 0.0))
        dz = max(z0 - z_centre, z_centre - z1, 0.0)
        best = min(best, math.hypot(half, dz))  # the circle must not reach that layer's material
    return 2 * best


@pytest.mark.parametrize("z_centre", [5.0, 5.05, 5.1, 5.133])
def test_a_level_round_hole_loses_what_the_layers_cut_off(z_centre):
    r, layer = 0.65, 0.2
    solid = _block_with_hole(r, z_centre)
    layers = layer_sections(solid, np.eye(4), layer, (np.array([-1.0, 3.0, 3.0]), np.array([11.0, 7.0, 7.0])))
    route = np.array([[-1.0, 5.0, z_centre], [11.0, 5.0, z_centre]])
    measured = clear_bore_mm(layers, route, 2.0)
    exact = _exact_layered_bore(r, z_centre, layer)
    print(f"\nlevel 1.3 mm hole at z = {z_centre}: {measured:.3f} mm clear (exact {exact:.3f})")
    assert exact < 2 * r - 0.05  # the layers narrow it
    assert measured == pytest.approx(exact, abs=0.02 + 0.003)  # the sample bound, the 256-gon


def test_a_teardrop_stretched_by_one_layer_keeps_the_whole_bore_at_any_layer_phase():
    from fabgen.geometry.channel import CHANNEL_FLANK_DEG, section_polygon

    r, layer = 0.65, 0.2
    for z_centre in np.linspace(5.0, 5.2, 6):
        solid = _block_with_hole(r, z_centre, section_polygon(r, layer, CHANNEL_FLANK_DEG, 256))
        layers = layer_sections(solid, np.eye(4), layer, (np.array([-1.0, 3.0, 3.0]), np.array([11.0, 7.0, 7.0])))
        measured = clear_bore_mm(layers, np.array([[-1.0, 5.0, z_centre], [11.0, 5.0, z_centre]]), 2.0)
        assert measured >= 2 * r - 0.02 - 1e-3, z_centre


def test_resample_keeps_vertices_and_spacing():
    route = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 2.0, 0]])
    points = resample(route, 0.3)
    assert np.allclose(points[0], route[0]) and np.allclose(points[-1], route[-1])
    assert np.max(np.linalg.norm(np.diff(points, axis=0), axis=1)) <= 0.3 + 1e-12


def _square(half: float, clockwise: bool = False) -> np.ndarray:
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    corners = corners[::-1] if clockwise else corners
    return np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)


def test_the_distance_in_a_layer_is_the_closed_form_of_a_square_ring():
    """Between squares of half-sides 2 and 5: 0 on the ring, the inner square's nearer side in the
    hole, and the distance to the outer square (corners included) outside it."""
    from fabgen.geometry.bore import _plane_distance

    rng = np.random.default_rng(7)
    points = np.vstack([rng.uniform(-8, 8, (4000, 2)), [[0.0, 0.0], [6.0, 6.0], [5.0, 0.0], [3.0, 0.0]]])
    edges = np.concatenate([_square(5.0), _square(2.0, clockwise=True)])
    ax, ay = np.abs(points).T
    ring = np.maximum(ax, ay)
    want = np.where(ring <= 2, 2 - ring, np.where(ring <= 5, 0.0, np.hypot(np.maximum(ax - 5, 0),
                                                                                  np.maximum(ay - 5, 0))))
    got = _plane_distance(points, edges)
    assert np.max(np.abs(got - want)) < 1e-12
    assert got[-4] == 2.0 and got[-1] == 0.0 and abs(got[-3] - math.sqrt(2)) < 1e-12
    for within in (0.3, 1.0, 4.0):  # the edges left out are farther than that; the parity keeps all
        for chosen in (slice(None), slice(0, 40), slice(-4, None)):
            near = _plane_distance(points[chosen], edges, within)
            close = want[chosen] <= within
            assert np.max(np.abs(near[close] - want[chosen][close]), initial=0) < 1e-12
            assert np.all(near[~close] >= within)


@pytest.fixture(scope="module")
def second(tmp_path_factory):
    folder = build(SECOND, tmp_path_factory.mktemp("second"), report=False).out_dir / "sixth"
    manifest = json.loads((folder / "manifest.json").read_text())
    from fabgen.validation.model import load_finger
    from fabgen.pipeline import read_tree

    from fabgen.manifest import read_manifest

    parts = load_finger("", read_tree(folder), read_manifest((folder / "manifest.json").read_bytes(), "manifest"))
    return folder, manifest, parts


def _record(manifest, stem):
    return next(p for p in manifest["parts"] if p["file"] == f"parts/{stem}.stl")


def test_the_crossing_link_lies_on_its_side_and_its_channel_follows_the_s(second):
    _, manifest, parts = second
    record = _record(manifest, "link-01-crossing")
    assert record["print_orientation"] == "link-side" and record["shape"]["printed_on_side"]
    transform = np.array(record["print_transform"])
    assert np.allclose(transform[:3, :3], np.eye(3)) and transform[2, 3] == pytest.approx(12.5)
    assert record["channel_turning_rad"] == pytest.approx(2 * math.atan2(12, 14 - 2 * 4.3))
    part = parts["link-01-crossing"]
    route = np.array(record["tendon_route_mm"])
    samples = resample(route, 0.5)[1:-1]
    assert not np.any(inside(part.vertices, part.faces, samples))  # the axis is open all along
    # the section: a 60° teardrop up (+z: up in print) of 2 r + layer/2, round below (r + layer/2)
    middle = samples[len(samples) // 2]
    up, down = free_distances_mm(part.vertices, part.faces, np.array([middle, middle]),
                                 np.array([[0, 0, 1.0], [0, 0, -1.0]]))
    assert up == pytest.approx(0.65 * 2 + 0.1, abs=0.02)
    assert down == pytest.approx(0.65 + 0.1, abs=0.02)
    # the ABS plate lays it on its side beside the upright links
    plate = next(p for p in manifest["plates"] if p["file"] == "sixth-abs.3mf")
    assert plate["orientation"] == "mixed"
    on_plate = next(o for o in plate["objects"] if o["name"] == "link-01-crossing")
    assert np.allclose(np.array(on_plate["transform"])[:3, :3], np.eye(3))


def test_straight_links_stand_upright_with_teardrop_pin_holes_pointing_up(second):
    _, manifest, parts = second
    record = _record(manifest, "link-02-straight")
    assert record["print_orientation"] == "link-upright"
    part, shape = parts["link-02-straight"], record["shape"]
    pins = shape["pins"]
    centre = np.array([pins["inset_mm"], 4.5, pins["offset_mm"]])
    r = pins["diameter_mm"] / 2
    plus_x, minus_x, plus_z = free_distances_mm(part.vertices, part.faces, np.array([centre] * 3),
                                                np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0]]))
    assert plus_x == pytest.approx(r * math.sqrt(2), abs=0.01)  # local +x is up in print: the apex
    assert minus_x == pytest.approx(r, abs=0.01) and plus_z == pytest.approx(r, abs=0.01)
    transform = np.array(record["print_transform"])
    assert np.allclose(transform[:3, :3] @ [1, 0, 0], [0, 0, 1])


def test_the_base_takes_two_m3_screws_and_nuts_and_leads_the_tendon_out_round(second):
    _, manifest, parts = second
    shape = _record(manifest, "link-00-base")["shape"]
    mount = shape["mount"]
    assert mount["screw"] == "M3" and len(mount["positions_z_mm"]) == 2 and mount["screw_length_mm"] == 10
    assert mount["slot_side"] == -shape["entry_side"]  # the nuts go in away from the tendon
    spacing = mount["positions_z_mm"][1] - mount["positions_z_mm"][0]
    assert 2 * (5.7 / 2 + 0.8) < spacing < 25 - 5.7  # the traps stay apart and inside the base
    guide = shape["exit_guide"]
    assert guide["growth_mm"] == pytest.approx(8 - 6 - 0.65 - 0.8)  # opens as far as the wall allows
    part = parts["link-00-base"]
    y = shape["entry_side"] * 6.0
    at_face = free_distances_mm(part.vertices, part.faces, np.array([[0.01, y, 0.0]]), np.array([[0, 0, 1.0]]))
    assert at_face[0] == pytest.approx(0.65 + guide["growth_mm"], abs=0.02)  # the rounded mouth
    bom = {item["item"]: item for item in manifest["bom"]}
    assert bom["screw"]["quantity"] == bom["nut"]["quantity"] == 2
    assert "M3 × 10" in bom["screw"]["description"]


def test_the_tip_seats_its_knot_in_a_counterbore_where_the_walls_hold(second):
    _, manifest, parts = second
    shape = _record(manifest, "link-07-tip")["shape"]
    assert shape["anchor_diameter_mm"] == pytest.approx(3.5) and shape["anchor_depth_mm"] == pytest.approx(3.0)
    assert shape["exit_offset_mm"] == pytest.approx(8 - 0.8 - 0.1 - 1.75)  # jogged toward the mid-plane
    route = np.array(_record(manifest, "link-07-tip")["tendon_route_mm"])
    assert route[-1][0] == pytest.approx(14 - 3.0) and abs(route[-1][1]) == pytest.approx(shape["exit_offset_mm"])


def test_the_coupon_is_the_fingers_pocket_and_tab(second):
    _, manifest, parts = second
    block, tab = _record(manifest, "fit-coupon-pocket"), _record(manifest, "fit-coupon-tab")
    link = _record(manifest, "link-02-straight")["shape"]
    for key in ("height_mm", "width_mm", "flexure_thickness_mm", "flexure_width_mm", "tab_mm",
                "pocket_clearance_mm", "thickness_clearance_mm", "depth_clearance_mm", "pins"):
        assert block["shape"][key] == link[key], key
    flexure = _record(manifest, "flexure-02")["shape"]
    for key in ("tab_mm", "thickness_mm", "width_mm", "pins"):
        assert tab["shape"][key] == flexure[key], key
    assert block["print_orientation"] == "link-upright" and tab["print_orientation"] == "flat-flexure"
    assert block["material"] == "ABS" and tab["material"] == "TPU"


def test_an_interference_fit_is_built_and_measured_as_one(design_copy, tmp_path):
    path = design_copy(SECOND)
    path.write_text(path.read_text() + "assembly: {fit: {thickness_clearance_mm: -0.05}}\n")
    from fabgen.pipeline import validate

    report = validate(build(path, tmp_path, report=False).out_dir)
    assert report.passed
    fit = next(r for r in report.results if r.item == "joint-02" and r.check == "fit.pocket")
    assert "-0.050/0.150/0.300" in fit.measured


@pytest.mark.parametrize("tilt_deg", [0.0, 10.0, 25.0, 45.0, 60.0])
def test_a_tilted_round_channel_keeps_the_bore_the_tip_jog_is_judged_by(tilt_deg):
    """``tilted_bore_mm`` (the tip's jog is refused by it) against the layers of a real tilted 32-gon channel.

    The tube of radius ρ along the axis meets each height's plane in an ellipse that
    must stay inside the layer's middle section: the formula's ρ = r - (h/2) sin φ is
    exact for a circle, so the layered measurement may exceed it only by the 32-gon's
    facets and the samples' spacing it already gives up.
    """
    from fabgen.geometry.bore import BORE_SPACING_MM, tilted_bore_mm

    r, layer, tilt = 0.65, 0.2, math.radians(tilt_deg)
    hole = Manifold.cylinder(30.0, r / math.cos(math.pi / 32), circular_segments=32, center=True)
    hole = hole.rotate((tilt_deg, 0.0, 0.0)).translate((5.0, 5.0, 5.05))
    solid = Manifold.cube((10.0, 10.0, 10.0)) - hole
    axis = np.array([0.0, -math.sin(tilt), math.cos(tilt)])
    route = np.array([5.0, 5.0, 5.05]) + np.outer([-3.0, 3.0], axis)
    layers = layer_sections(solid, np.eye(4), layer, (route.min(axis=0) - 2, route.max(axis=0) + 2))
    measured = clear_bore_mm(layers, route, 3.0)
    predicted = tilted_bore_mm(2 * r / math.cos(math.pi / 32), tilt, layer)
    print(f"\n{tilt_deg:g}° off vertical: layers leave {measured:.3f} mm, the formula {predicted:.3f} mm")
    assert measured >= predicted - 1e-3  # never overstated
    assert measured <= predicted + 2 * r * (1 - math.cos(math.pi / 32)) + BORE_SPACING_MM + 0.01


def test_labels_and_pin_holes_leave_the_free_length_a_plain_plate(second):
    """Issue 10: a flexure's labels sit where they do not change its stiffness: every section of the
    free length is the full t × w rectangle, and the labels' grooves (and the pin holes) are in the tabs."""
    from fabgen.geometry.measure import to_manifold

    _, manifest, parts = second
    for record in (p for p in manifest["parts"] if p["role"] == "flexure"):
        part = parts[record["file"][len("parts/"):-len(".stl")]]
        s = part.shape
        solid = to_manifold(part.vertices, part.faces)
        along_z = solid.transform(np.array([[0, 0, 1.0, 0], [0, 1.0, 0, 0], [-1.0, 0, 0, 0]]))  # x -> -z
        plain = s.thickness_mm * s.width_mm
        free = np.linspace(s.tab_mm + 0.01, s.tab_mm + s.length_mm - 0.01, 9)
        assert [along_z.slice(-x).area() for x in free] == pytest.approx([plain] * 9, rel=1e-9), part.stem
        tabs = [along_z.slice(-x).area() for x in (s.tab_mm / 2, s.tab_mm * 1.5 + s.length_mm)]
        assert all(area < plain * 0.99 for area in tabs), part.stem  # the grooves are in the tabs


def test_a_large_bases_rounded_exit_leaves_no_zero_area_faces(tmp_path):
    """Found by tests/test_property.py: a 2.8x base whose exit's arc met the bore tangentially left a
    ring of zero-area faces (mesh.degenerate). The arc now stops 0.01 mm short and a cone crosses the bore."""
    (tmp_path / "design.yaml").write_text(
        "fabgen: 1\nname: big\nmodule: {flexure: {length_mm: 36.77, thickness_mm: 7.1, width_mm: 59.397, "
        "tab_mm: 11.3137}, link: {length_mm: 39.598, height_mm: 45.2548, width_mm: 70.7107}, tendon: "
        "{offset_mm: 16.970562748477143, diameter_mm: 2.8284271247461903, clearance_mm: 0.848528137423857, "
        "chamfer_mm: 1.1313708498984762}}\nfingers:\n  - name: f1\n    modules: 1\n    target:\n"
        "      fingertip_trajectory: [[0.0, 76.3681, 0.0], [0.5, 69.236, -29.539], [1.0, 50.09, -51.934]]\n")
    result = build(tmp_path / "design.yaml", tmp_path / "out", report=False)  # raises on a degenerate face
    manifest = json.loads((result.out_dir / "f1" / "manifest.json").read_text())
    base = next(p["shape"] for p in manifest["parts"] if p["role"] == "base")
    assert base["exit_guide"] is not None and base["entry_side"] == -1  # the switched joint's side

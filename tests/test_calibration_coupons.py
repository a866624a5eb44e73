"""``fabgen calibrate coupons``: the design's real module as coupons, printed like the finger, with a plan."""

import math
import re
import zipfile

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from conftest import SIXTH
from photo_synthetic import require_cv2
from fabgen.calibration.coupons import loading_of
from fabgen.calibration.plan import ABS_DENSITY_G_PER_CM3, CouponRequest, target_angle_rad
from fabgen.cli import app
from fabgen.design import load_design
from fabgen.export.aruco import marker_cells, marker_svg
from fabgen.export.stl import read_stl
from fabgen.export.threemf_read import read_3mf
from fabgen.manifest.coupons import read_coupon_manifest
from fabgen.pipeline import build, calibrate_coupons

runner = CliRunner()


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    folder = tmp_path_factory.mktemp("coupons") / "coupons"
    written = calibrate_coupons(SIXTH, folder, printer="Test MK1")
    return folder, read_coupon_manifest((folder / "coupons.json").read_bytes())


@pytest.fixture(scope="module")
def finger(tmp_path_factory):
    return build(SIXTH, tmp_path_factory.mktemp("finger"), report=False).out_dir / "sixth"


def test_one_stiffness_coupon_per_level_and_repeat_each_with_its_own_markers(made):
    folder, m = made
    assert [c.id for c in m.stiffness] == [f"k{v}-{r}" for v in (20, 35, 50, 65, 80, 100) for r in (1, 2)]
    markers = [i for c in m.stiffness for i in c.markers]
    assert markers == list(range(24))
    for c in m.stiffness:
        for part in (c.parts.flexure, c.parts.clamp, c.parts.lever):
            assert (folder / part).is_file()
    assert (folder / m.friction.part).is_file()
    for name in ("instructions.html", "measurements.csv", "friction.csv", "coupons-tpu.3mf", "coupons-abs.3mf"):
        assert (folder / name).is_file()


def test_each_coupon_is_the_designs_module(made):
    folder, m = made
    finger = load_design(SIXTH).fingers[0]
    f, link, base = finger.modules[0].flexure, finger.modules[0].link, finger.base_link
    for c in m.stiffness:
        assert (c.flexure.length_mm, c.flexure.thickness_mm, c.flexure.width_mm, c.flexure.tab_mm) == \
            (f.length_mm, f.thickness_mm, f.width_mm, f.tab_mm)
    # the flexure's mesh: the design's plate less its label (debossed on a tab, not on the free length)
    mesh = read_stl((folder / m.stiffness[0].parts.flexure).read_bytes())
    extent = np.ptp(mesh[0], axis=0)
    assert sorted(extent) == pytest.approx(sorted([f.length_mm + 2 * f.tab_mm, f.thickness_mm, f.width_mm]))
    plate_volume = (f.length_mm + 2 * f.tab_mm) * f.thickness_mm * f.width_mm
    assert 0.97 * plate_volume < trimesh.Trimesh(*mesh).volume < plate_volume
    # the clamp's pocket is the base link's and the lever's the link's: their mesh volumes say so
    clamp = trimesh.Trimesh(*read_stl((folder / m.stiffness[0].parts.clamp).read_bytes()))
    lever = trimesh.Trimesh(*read_stl((folder / m.stiffness[0].parts.lever).read_bytes()))
    assert clamp.is_watertight and lever.is_watertight
    c = load_design(SIXTH).assembly.fit.width_clearance_mm  # the coupons' pockets: the finger's slip fit
    depth = f.tab_mm + c
    pocket = depth * (f.thickness_mm + 2 * c) * (f.width_mm + 2 * c)
    body = clamp.bounds[1] - clamp.bounds[0]
    pad = m.marker_mm * 8 / 6
    assert sorted(np.round(body, 6)) == sorted([base.height_mm, base.width_mm + 1.5, 24.0 + pad])  # + the pad
    assert clamp.volume < np.prod(sorted(body)[:2]) * max(body) - pocket + 16 * 16 * 1.5


def test_the_levers_stated_mass_and_centre_come_from_its_mesh(made):
    folder, m = made
    c = m.stiffness[0]
    lever = trimesh.Trimesh(*read_stl((folder / c.parts.lever).read_bytes()))
    assert c.lever_mass_g == pytest.approx(lever.volume * ABS_DENSITY_G_PER_CM3 * 1e-3, rel=1e-6)
    # the STL is in print orientation (link-upright: local x is build z); the manifest's centre is in
    # the lever's frame, from its face
    low = lever.bounds[0]
    assert c.lever_com_mm == pytest.approx(lever.center_mass[2] - low[2], abs=1e-6)
    assert 0 < c.lever_com_mm < max(c.hole_distances_mm)
    assert c.hole_distances_mm[0] < c.hole_distances_mm[1] and c.hole_across_mm[0] > 0  # the head hole


def test_the_plates_and_profiles_are_the_fingers(made, finger):
    folder, m = made
    tpu = {o.name: o for o in read_3mf((folder / "coupons-tpu.3mf").read_bytes())}
    assert set(tpu) == {c.parts.flexure[6:-4] for c in m.stiffness}
    for c in m.stiffness:
        assert tpu[c.parts.flexure[6:-4]].infill["prusaslicer"] == f"{c.infill_pct:g}%"
    abs_ = {o.name: o for o in read_3mf((folder / "coupons-abs.3mf").read_bytes())}
    assert all(abs_[c.parts.lever[6:-4]].infill["prusaslicer"] == "100%" for c in m.stiffness)
    assert abs_[m.stiffness[0].parts.clamp[6:-4]].infill["prusaslicer"] is None  # the ABS profile's
    multi = {o.name: o for plate in sorted(folder.glob("coupons-multi*.3mf")) if "orca" not in plate.name
             for o in read_3mf(plate.read_bytes())}
    assert all(multi[c.parts.lever[6:-4]].infill["prusaslicer"] == "100%" for c in m.stiffness)
    assert all(multi[c.parts.flexure[6:-4]].infill["prusaslicer"] == f"{c.infill_pct:g}%" for c in m.stiffness)

    def plate_config(path):
        with zipfile.ZipFile(path) as archive:
            return archive.read("Metadata/Slic3r_PE.config").decode().split("\n", 1)[1]

    assert plate_config(folder / "coupons-tpu.3mf") == plate_config(finger / "sixth-tpu.3mf")
    for profile in ("prusaslicer-tpu-plate.ini", "orcaslicer-tpu-plate.json", "prusaslicer-abs.ini"):
        assert (folder / "profiles" / profile).read_bytes() == (finger / "profiles" / profile).read_bytes()
    joint = __import__("json").loads((finger / "manifest.json").read_text())["joints"][0]
    assert {s: dict(v) for s, v in m.printing.flexure_settings.items()} == joint["print_settings"]
    assert m.printing.layer_height_mm == 0.25 and m.printing.walls == 1 and m.printing.printer == "Test MK1"


def test_the_masses_span_the_designs_working_range_loading_then_unloading(made):
    _, m = made
    target = target_angle_rad(m.working_range_rad)
    assert m.working_range_rad == pytest.approx(0.967, abs=0.01) and target == pytest.approx(1.0)
    for c in m.stiffness:
        load = [s for s in c.steps if s.direction == "load"]
        unload = [s for s in c.steps if s.direction == "unload"]
        assert load[0].mass_g == 0 and unload[-1].mass_g == 0
        assert [s.mass_g for s in unload] == [s.mass_g for s in reversed(load)]
        masses = [s.mass_g for s in load]
        assert masses == sorted(set(masses)) and all(float(x).is_integer() for x in masses)
        # the expected angles (elastica at the table's k) reach the working range, and no further than 1 rad
        top = math.radians(load[-1].expected_angle_deg)
        assert m.working_range_rad <= top <= 1.0 + 0.01
        model = loading_of(c).angle_rad(c.expected_stiffness_nmm_per_rad, masses[-1], c.arm_mm,
                                        c.across_mm(c.arm_mm))
        assert math.degrees(model[0]) == pytest.approx(load[-1].expected_angle_deg, abs=1e-6)
        assert masses[-1] <= 400


def test_the_friction_coupon_has_the_designs_channels_and_a_drum(made):
    folder, m = made
    elements = {e.channel: e for e in m.friction.elements}
    assert set(elements) == {"drum", "straight", "switched"}
    assert elements["drum"].wraps_deg == (90.0, 180.0, 360.0)
    # the switched channel turns the tendon twice, by the angle of its crossing
    t = load_design(SIXTH).fingers[0].modules[0]
    a = t.flexure.tab_mm + load_design(SIXTH).assembly.fit.width_clearance_mm
    crossing = math.degrees(math.atan2(2 * t.tendon.offset_mm, t.link.length_mm - 2 * a))
    assert elements["switched"].turning_deg == pytest.approx(2 * crossing, abs=1e-6)
    assert elements["straight"].turning_deg == 0
    block = trimesh.Trimesh(*read_stl((folder / m.friction.part).read_bytes()))
    assert block.is_watertight and block.body_count == 1


def test_the_instruction_sheet_says_how_to_clamp_load_wait_and_unload(made):
    folder, m = made
    html = (folder / "instructions.html").read_text()
    for c in m.stiffness:
        assert c.id in html
        for marker in c.markers:
            assert marker_svg(marker, m.marker_mm) in html
    for words in ("30-60 s", "creeps", "Loading", "Unloading", "reverse order", "Clamp", "capstan",
                  "50 mm long when printed at 100 %", "lever_mass_g", "75 degrees"):
        assert words in html, words
    assert not re.search(r"<script|<link|src=|href=|url\(", html)  # self-contained
    template = (folder / "measurements.csv").read_text().splitlines()
    assert template[3] == "coupon_id,infill_pct,arm_mm,mass_g,angle_deg,direction,hold_s"
    assert len(template) - 4 == sum(len(c.steps) for c in m.stiffness)


def test_the_aruco_codes_are_opencvs():
    cv2 = require_cv2()
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    for marker in range(50):
        ours = marker_cells(marker) * 255
        assert np.array_equal(ours, cv2.aruco.generateImageMarker(dictionary, marker, 6)), marker


def test_the_same_design_gives_the_same_bytes(made, tmp_path):
    folder, _ = made
    again = tmp_path / "again"
    calibrate_coupons(SIXTH, again, printer="Test MK1")
    first = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    second = {p.relative_to(again): p.read_bytes() for p in again.rglob("*") if p.is_file()}
    assert first == second


@pytest.mark.parametrize("args,message", [
    (["--infill", "20,abc"], "error: --infill: must be percentages separated by commas, got '20,abc'"),
    (["--infill", "0,50"], "error: --infill: every level must be a percentage in (0, 100], got 0,50"),
    (["--infill", "50,50"], "error: --infill: a level appears twice"),
    (["--repeats", "9"], "error: --infill: 6 levels x 9 repeats make 54 coupons, more than the 25"),
])
def test_bad_coupon_requests_are_one_line_and_exit_2(args, message, tmp_path):
    done = runner.invoke(app, ["calibrate", "coupons", str(SIXTH), "--out", str(tmp_path / "c"), *args])
    assert done.exit_code == 2 and done.stderr.startswith(message) and done.stderr.count("\n") == 1
    assert not (tmp_path / "c").exists()


def test_checked_request_sorts_the_levels():
    assert CouponRequest((80.0, 20.0), 1).checked().infill_pct == (20.0, 80.0)


def test_a_label_goes_on_a_tab_when_it_fits_and_its_strokes_are_exact():
    from fabgen.geometry.coupons import build_coupon_flexure, flexure_label
    from fabgen.geometry.shapes import FlexureShape

    shape = FlexureShape(length_mm=13, tab_mm=4, thickness_mm=2.5, width_mm=21)
    label = flexure_label(shape, "100-1")
    assert label is not None and label.stroke_mm >= 0.7 and label.width_mm < 21
    part = build_coupon_flexure(shape, "100-1", "f")  # its check: the mesh volume within 1 % of the plate
    plate = shape.total_length_mm * 2.5 * 21  # less the strokes' exact union area x depth
    assert part.volume_mm3 == pytest.approx(plate - label.area_mm2() * label.depth_mm, rel=1e-9)
    floor = part.vertices_mm[np.isclose(part.vertices_mm[:, 1], 1.25 - label.depth_mm)]
    assert len(floor) and floor[:, 0].min() > 0 and floor[:, 0].max() < shape.tab_mm  # on the tab only
    short = FlexureShape(length_mm=13, tab_mm=2.5, thickness_mm=2.5, width_mm=21)
    assert flexure_label(short, "100-1") is None
    assert build_coupon_flexure(short, "100-1", "f").volume_mm3 == pytest.approx(18 * 2.5 * 21)

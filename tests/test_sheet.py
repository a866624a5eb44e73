"""assembly.html (every build) and assembly.glb (with the report): what they hold, drawn from the meshes."""

import json
import re
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.export.assembly_html import Drawing, Note, Shape2D, Sheet, Step, export_assembly_html
from fabgen.pipeline import build, report

from conftest import SECOND, SIXTH

runner = CliRunner()
SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = build(SECOND, tmp_path_factory.mktemp("sheet"), report=True).out_dir / "sixth"
    return folder, json.loads((folder / "manifest.json").read_text())


def _svgs(html: str) -> dict[str, ET.Element]:
    return {m.group(1): ET.fromstring(m.group(0)) for m in
            re.finditer(r'<svg [^>]*data-drawing="([a-z]+)".*?</svg>', html, re.S)}


def test_the_page_needs_nothing_from_anywhere(built):
    folder, _ = built
    html = (folder / "assembly.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<script" not in html and "<link" not in html
    assert "<img" not in html and "@import" not in html and "url(" not in html
    assert set(re.findall(r'https?://[^"\s]+', html)) == {"http://www.w3.org/2000/svg"}  # the SVG namespace


def test_the_bill_of_materials_lists_every_part_pin_screw_nut_and_the_tendon(built):
    folder, manifest = built
    html = (folder / "assembly.html").read_text()
    rows = re.findall(r'<tr class="bom-row">(.*?)</tr>', html)
    assert len(rows) == len(manifest["bom"])
    cells = [re.findall(r"<td[^>]*>(.*?)</td>", row) for row in rows]
    printed = {c[0] for c in cells if c[3] in ("ABS", "TPU")}
    assert printed == {p["file"][len("parts/"):-len(".stl")] for p in manifest["parts"]}
    by_item = {c[0]: c for c in cells}
    infill = manifest["joints"][2]["infill_pct"]
    assert by_item["flexure-03"][4] == "sixth-tpu.3mf" and by_item["flexure-03"][5] == f"{infill:g} %"
    # each part on its own material's plate, PrusaSlicer's file (not the multi-material or Orca copies)
    assert by_item["link-01-crossing"][4] == "sixth-abs.3mf" and by_item["link-07-tip"][4] == "sixth-abs.3mf"
    # the fit coupon is on no plate (print it first, alone): the sheet names its STL
    assert by_item["fit-coupon-pocket"][4] == "parts/fit-coupon-pocket.stl (on its own)"
    assert (folder / "parts" / "fit-coupon-pocket.stl").is_file()
    assert by_item["pin"][1] == "14" and "cut to 16 mm" in by_item["pin"][2]
    assert "M3 × 10" in by_item["screw"][2] and by_item["nut"][1] == "2"
    tendon = manifest["tendon"]
    assert f"cut to {tendon['cut_length_mm']:.0f} mm" in by_item["tendon"][2]
    assert tendon["cut_length_mm"] == pytest.approx(sum(t["length_mm"] for t in tendon["cut_length_terms"]))
    terms = {t["name"]: t["length_mm"] for t in tendon["cut_length_terms"]}
    assert terms["rest path, base exit to the tip's termination"] == tendon["rest_length_mm"]
    assert terms["travel at full force"] == tendon["travel_mm"]
    assert terms["termination (knot)"] == 30.0 and terms["to the actuator and onto it"] == 100.0


def test_every_step_has_its_drawing_made_from_the_meshes(built):
    folder, manifest = built
    html = (folder / "assembly.html").read_text()
    steps = re.findall(r'<section class="step" id="step-(\d+)" data-drawing="([a-z]+)">', html)
    assert [int(n) for n, _ in steps] == [s["number"] for s in manifest["assembly"]] == list(range(1, 8))
    svgs = _svgs(html)
    assert set(svgs) == {s["drawing"] for s in manifest["assembly"]}
    for name, svg in svgs.items():
        paths = svg.findall(f"{SVG}path")
        assert len(paths) >= 3, name
    # the routing drawing: the crossing link is drawn as one, the tendon's path runs through every link
    routing = svgs["routing"]
    assert len(routing.findall(f"{SVG}path[@class='crossing']")) == 1
    (tendon,) = routing.findall(f"{SVG}path[@class='tendon']")
    xs = [float(v) for v in re.findall(r"[ML](-?[\d.]+) ", tendon.get("d"))]
    assert min(xs) == pytest.approx(-14.0 - 1e-9, abs=1e-3) and max(xs) == pytest.approx(189 - 3.0, abs=1e-3)
    # the flexures drawing: each flexure's tabs are cut at half the labels' depth, so its labels are holes
    flexures = svgs["flexures"]
    tpu = flexures.findall(f"{SVG}path[@class='tpu']")
    assert len(tpu) == 7 and all(p.get("d").count("M") > 4 for p in tpu)  # outline, 4 pin holes, glyphs
    # the ruler drawing is full size, in mm
    ruler = svgs["ruler"]
    assert ruler.get("width").endswith("mm") and len(ruler.findall(f"{SVG}path[@class='target']")) == 3


def test_the_ruler_check_is_fabgens_statics_at_three_forces(built):
    from fabgen.units import STANDARD_GRAVITY_M_PER_S2 as GRAVITY
    from fabgen.manifest import read_manifest
    from fabgen.mechanics.statics import solve_joint_angles_rad

    folder, document = built
    m = read_manifest((folder / "manifest.json").read_bytes())
    points = m.ruler_check.points
    full = m.prediction.force_n[-1]
    assert [p.force_n for p in points] == pytest.approx([full / 3, 2 * full / 3, full])
    from fabgen.mechanics.chain import Chain

    chain = Chain.of([f.shape.length_mm for f in m.flexure_parts], 6.0, [k.shape.length_mm for k in m.link_parts[1:]])
    k = np.array([j.stiffness_quantised_nmm_per_rad for j in m.joints])
    q = solve_joint_angles_rad(chain, k, np.array(m.sides, dtype=float), np.array([p.force_n for p in points]))
    tips, _ = chain.tip_pose_mm(q)
    for point, tip in zip(points, tips):
        assert point.fingertip_mm == pytest.approx(tuple(tip), abs=1e-6)  # the JSON keeps 10 digits
        assert point.mass_g == pytest.approx(point.force_n / GRAVITY * 1000)
        band = np.array(point.band_mm)
        assert np.min(np.linalg.norm(band - tip, axis=1)) < 1e-6  # the design's own point is on its band
        assert point.tolerance_mm >= 1.0  # at least the ruler's reading
    assert points[-1].fingertip_mm == pytest.approx(m.prediction.fingertip_mm[-1], abs=1e-6)
    assert "gravity acts across the bending plane" in m.ruler_check.setup


def test_the_sheet_is_byte_identical_from_two_builds(tmp_path):
    one = build(SIXTH, tmp_path / "a", report=False).out_dir / "sixth" / "assembly.html"
    two = build(SIXTH, tmp_path / "b", report=False).out_dir / "sixth" / "assembly.html"
    assert one.read_bytes() == two.read_bytes()


def test_exporter_escapes_text_and_sizes_full_size_drawings_in_mm():
    square = np.array([[0.0, 0], [10, 0], [10, 5], [0, 5]])
    sheet = Sheet(title="a <b> & c", summary=("x < y",), bom_header=("item", "qty"),
                  bom_rows=(("pin & nut", "2"),), bom_numeric=(1,),
                  steps=(Step(1, "One", "push <here>", "d"),),
                  drawings={"d": Drawing("d", "cap", (Shape2D((square,), "abs"),), (Note(1, 1, "<n>"),),
                                         full_size=True, margin_mm=0)})
    html = export_assembly_html(sheet).decode()
    assert "a &lt;b&gt; &amp; c" in html and "push &lt;here&gt;" in html and "&lt;n&gt;" in html
    svg = _svgs(html)["d"]
    assert svg.get("width").endswith("mm") and svg.get("viewBox").split()[2:] != ["0", "0"]
    assert "M0 0 L10 0 L10 -5 L0 -5 Z" in svg.find(f"{SVG}path").get("d")  # y up, flipped for SVG


def test_the_glb_holds_the_finger_at_rest_and_at_full_force_by_material(built):
    import trimesh

    folder, manifest = built
    scene = trimesh.load(folder / "assembly.glb")
    groups = {name.split("/")[0] for name in scene.geometry}
    assert groups == {"rest", "full force"}
    stems = {p["file"][len("parts/"):-len(".stl")] for p in manifest["parts"] if p["role"] != "coupon"}
    assert {name.split("/", 1)[1] for name in scene.geometry} == stems
    assert len(scene.geometry) == 2 * len(stems)
    for name, mesh in scene.geometry.items():
        material = mesh.visual.material.name
        assert material == ("TPU" if "flexure" in name else "ABS"), name
    # at full force the tip's distal face is where the manifest predicts the fingertip
    tip = next(p for p in manifest["parts"] if p["role"] == "tip")["file"][len("parts/"):-len(".stl")]
    full_tip = scene.geometry[f"full force/{tip}"]
    x, y = manifest["prediction"]["fingertip_mm"][-1]
    distal = full_tip.vertices[np.argmax(full_tip.vertices @ _heading(manifest))]
    assert np.hypot(*(distal[:2] - [x, y])) < 25 / 2 * 1.5  # a corner of the distal face, near the tip
    rest_tip = scene.geometry[f"rest/{tip}"]
    assert rest_tip.bounds[1][0] == pytest.approx(189.0, abs=1e-6)


def _heading(manifest):
    phi = float(np.sum(manifest["prediction"]["joint_angles_rad"][-1]))
    return np.array([np.cos(phi), np.sin(phi), 0.0])


def test_fabgen_report_writes_the_glb_from_the_files_alone(tmp_path):
    out = build(SIXTH, tmp_path, report=False).out_dir
    assert not (out / "sixth" / "assembly.glb").exists()  # a plain build has no scene
    written = report(out)
    glb = out / "sixth" / "assembly.glb"
    assert glb in written and glb.read_bytes()[:4] == b"glTF"
    again = report(out)
    assert glb in again and glb.read_bytes() == (out / "sixth" / "assembly.glb").read_bytes()


def test_solve_shows_the_play(tmp_path):
    done = runner.invoke(app, ["solve", str(SIXTH)])
    assert done.exit_code == 0
    lines = done.output.splitlines()
    play = next(line for line in lines if line.startswith("play from the fit per joint (rad): "))
    assert play.count("0.0000") == 7 and "at rest" in play and "at full force" in play
    assert any(line.startswith("however loose the slots print, the pins hold each joint within 0.0188 rad")
               for line in lines)


def test_a_finger_at_its_links_contact_keeps_the_ruler_check_and_drops_only_the_touching_band():
    """The property run found a finger whose full force leaves its links a hair from touching:
    10 % softer flexures would bend it past contact, and the ruler check raised after every mesh.
    The band now ends where the statics' range does; the design's own tips stay on it."""
    import dataclasses

    from fabgen.assembly import ruler_check
    from fabgen.errors import SolveError
    from fabgen.mechanics.statics import solve_joint_angles_rad
    from fabgen.pipeline import solve

    _, (solution,) = solve(SIXTH)
    k = np.asarray(solution.infill.stiffness_quantised_nmm_per_rad, dtype=float)
    sides = np.array(solution.stiffness.sides, dtype=float)
    full = float(solution.force_n[-1])

    def feasible(scale):
        try:
            solve_joint_angles_rad(solution.chain, k * scale, sides, np.array([full]))
        except SolveError:
            return False
        return True

    low, high = 1e-3, 1.0  # the softest scale whose full force still leaves the links apart
    assert not feasible(low) and feasible(high)
    for _ in range(50):
        mid = (low + high) / 2
        low, high = (low, mid) if feasible(mid) else (mid, high)
    softened = dataclasses.replace(solution, infill=dataclasses.replace(
        solution.infill, stiffness_quantised_nmm_per_rad=tuple(k * high * 1.02)))
    points = ruler_check(softened, lambda q: 0.0).points
    assert len(points[0].band_mm) == 9  # a third of the force: every factor is in range
    assert 1 <= len(points[-1].band_mm) < 9  # full force: the softer factors would touch
    tip = np.array(points[-1].fingertip_mm)
    assert np.min(np.linalg.norm(np.array(points[-1].band_mm) - tip, axis=1)) < 1e-6
    assert all(np.isfinite(p.tolerance_mm) for p in points)

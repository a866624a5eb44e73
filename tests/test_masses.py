"""Issue 15 §1: every part's mass from its mesh and print settings, against PrusaSlicer's own filament.

The template is built as a user builds it, and its ABS and TPU plates are sliced
by PrusaSlicer 2.5 with the build's own profiles; each part's filament (the
G-code's extrusion under its object label, 1.75 mm filament) is compared with
the manifest's estimate (``loads.parts[].filament_cm3``, :mod:`fabgen.masses`).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import SIXTH
from gcode import parse_extrusion
from slicers import prusa_slicer, slice_file

from fabgen.design import load_design
from fabgen.fabrication import plan_finger_parts
from fabgen.geometry.fill import FillRules, printed_regions
from fabgen.masses import finger_weights
from fabgen.pipeline import build

FILAMENT_AREA_MM2 = math.pi * (1.75 / 2) ** 2
#: the issue's tolerance on the estimate against the slicer
WITHIN = 0.10


def _built(work, design):
    folder = build(design, work / "out", report=False).out_dir / "sixth"
    return work, folder, json.loads((folder / "manifest.json").read_text())


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return _built(tmp_path_factory.mktemp("masses"), SIXTH)


@pytest.fixture(scope="module")
def built_without_pins(tmp_path_factory):
    work = tmp_path_factory.mktemp("masses-no-pins")
    (work / "design.yaml").write_text(SIXTH.read_text().replace(
        "fingers:", "assembly: {pin: {enabled: false}}\nfingers:", 1))
    for csv in SIXTH.parent.glob("*.csv"):
        (work / csv.name).write_bytes(csv.read_bytes())
    return _built(work, work / "design.yaml")


@pytest.mark.parametrize("plate, profile", [("sixth-abs.3mf", "prusaslicer-abs.ini"),
                                            ("sixth-tpu.3mf", "prusaslicer-tpu-plate.ini")])
@pytest.mark.parametrize("pins", [False, True])
def test_every_parts_filament_is_prusaslicers_within_ten_percent(request, plate, profile, pins):
    prusa_slicer()
    work, folder, manifest = request.getfixturevalue("built" if pins else "built_without_pins")
    text, _ = slice_file(folder / plate, work / f"{plate}.gcode", "--load", str(folder / "profiles" / profile))
    extruded = parse_extrusion(text)
    estimate = {p["part"]: p for p in manifest["loads"]["parts"]}
    assert extruded.objects and extruded.objects <= set(estimate)
    for name in sorted(extruded.objects):
        sliced_cm3 = extruded.of(name) * FILAMENT_AREA_MM2 / 1000.0
        ratio = estimate[name]["filament_cm3"] / sliced_cm3
        assert abs(ratio - 1) < WITHIN, f"{name}: {estimate[name]['filament_cm3']:.3f} cm³ estimated, {sliced_cm3:.3f} sliced"


def test_the_manifest_carries_every_part_and_the_fingers_total(built):
    _, _, manifest = built
    loads = manifest["loads"]
    names = {p["file"].split("/")[-1][:-4] for p in manifest["parts"] if p["role"] != "coupon"}
    assert {p["part"] for p in loads["parts"]} == names
    total = sum(p["mass_g"] for p in loads["parts"])
    assert loads["total_mass_g"] == pytest.approx(total, rel=1e-9)
    part = {p["part"]: p["mass_g"] for p in loads["parts"]}
    held = total - part["link-00-base"] - loads["moving_mass_g"]  # flexure-01's tab in the base
    assert 0.1 * part["flexure-01"] < held < 0.5 * part["flexure-01"]
    assert loads["gravity_m_per_s2"] is None and not any(p["measured"] for p in loads["parts"])


def test_area_and_first_moment_of_sections_with_holes_are_the_closed_form():
    """A 10 x 6 plate at (1, 2) with a 2 x 2 hole at (4, 3) and a separate unit square at (20, 0):
    area and first moment by subtraction and addition of rectangles."""
    from manifold3d import CrossSection

    from fabgen.geometry.fill import area_and_moment

    def box(x, y, w, h):
        return CrossSection.square((w, h)).translate((x, y))

    section = (box(1, 2, 10, 6) - box(4, 3, 2, 2)) + box(20, 0, 1, 1)
    rectangles = [(1, 2, 10, 6, 1), (4, 3, 2, 2, -1), (20, 0, 1, 1, 1)]
    area = sum(sign * w * h for _, _, w, h, sign in rectangles)
    moment = sum(sign * w * h * np.array([x + w / 2, y + h / 2]) for x, y, w, h, sign in rectangles)
    got_area, got_moment = area_and_moment(section)
    assert abs(got_area - area) < 1e-12 and np.allclose(got_moment, moment, rtol=0, atol=1e-10)
    assert area_and_moment(CrossSection()) == (0.0, pytest.approx(np.zeros(2)))


def test_layers_are_told_apart_by_their_outlines_not_by_area_and_bounds():
    """A hole moved inside the same outline keeps area, vertex count and bounds, and is another
    layer; the same outline with a collinear vertex more, started elsewhere, is the same one."""
    from manifold3d import CrossSection

    from fabgen.geometry.fill import SIGNATURE_MM, _signature

    def ring(hole_x: float) -> CrossSection:
        return CrossSection.square((20.0, 10.0)) - CrossSection.square((2.0, 2.0)).translate((hole_x, 4.0))

    assert _signature(ring(4.0)) != _signature(ring(12.0))
    assert _signature(ring(4.0)) != _signature(ring(4.0 + 5 * SIGNATURE_MM))
    square = [(0.0, 0.0), (20.0, 0.0), (20.0, 10.0), (0.0, 10.0)]
    again = [(20.0, 10.0), (10.0, 10.0), (0.0, 10.0), (0.0, 0.0), (20.0, 0.0)]  # a midpoint, another start
    assert _signature(CrossSection([square])) == _signature(CrossSection([again]))


def test_a_solid_box_prints_its_whole_volume_and_its_centroid():
    """Walls, solid and 100 % sparse infill together deposit the mesh's volume, centred where it is."""
    import manifold3d

    box = manifold3d.Manifold.cube((12.0, 7.0, 4.0)).translate((1.0, -2.0, 0.0))
    mesh = box.to_mesh()
    rules = FillRules(layer_height_mm=0.2, line_width_mm=0.45, walls=2, top_layers=3, bottom_layers=3)
    regions = printed_regions(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), np.eye(4), rules)
    assert sum(regions.volume_mm3.values()) == pytest.approx(12 * 7 * 4, rel=1e-9)
    moment = sum(regions.moment_mm4.values())
    assert np.allclose(moment / (12 * 7 * 4), [7.0, 1.5, 2.0], atol=1e-9)
    assert regions.volume_mm3["", "sparse"] > 0 and regions.volume_mm3["", "wall"] > 0


def test_a_measured_mass_replaces_the_estimate_in_the_statics(design_copy):
    path = design_copy(SIXTH, {"fingers:\n": "loads: {masses_g: {link-03: 5.5, flexure-02: 1.2}}\nfingers:\n"})
    design = load_design(path)
    finger = design.fingers[0]
    infill = np.full(finger.n_joints, 20.0)
    plans = tuple(p for p in plan_finger_parts(finger, np.ones(finger.n_joints), design, infill)
                  if p.role != "coupon")
    args = (plans, infill, design.printer.nozzle_mm, finger.flexure_layers.layer_height_mm)
    measured = finger_weights(finger, *args)
    plain = finger_weights(load_design(SIXTH).fingers[0], *args)
    link = measured.parts["link-03-straight"]
    assert link.measured and link.mass_g == 5.5 and link.estimated_g == plain.parts["link-03-straight"].mass_g
    assert measured.parts["flexure-02"].mass_g == 1.2
    gained = 5.5 - plain.parts["link-03-straight"].mass_g + 1.2 - plain.parts["flexure-02"].mass_g
    assert measured.masses.total_g == pytest.approx(plain.masses.total_g + gained, rel=1e-12)
    assert measured.masses.link_mass_g[3] - plain.masses.link_mass_g[3] == pytest.approx(
        5.5 - plain.parts["link-03-straight"].mass_g, rel=1e-12)


def _template_weighing():
    from fabgen import masses

    design = load_design(SIXTH)
    finger = design.fingers[0]
    infill = np.full(finger.n_joints, 20.0)
    plans = tuple(p for p in plan_finger_parts(finger, np.ones(finger.n_joints), design, infill)
                  if p.role != "coupon")
    args = (finger, plans, infill, design.printer.nozzle_mm, finger.flexure_layers.layer_height_mm)
    return masses, args


def test_a_fingers_parts_share_layer_splits_and_weigh_as_each_does_alone(monkeypatch):
    from fabgen.geometry import fill

    masses, args = _template_weighing()
    masses._plain_regions.cache_clear()
    calls = []
    layer = fill._layer
    monkeypatch.setattr(fill, "_layer", lambda *a: calls.append(1) or layer(*a))
    together = masses.finger_weights(*args)
    shared = len(calls)
    weighed = list(dict.fromkeys((masses._plain(p.shape), p.role, masses._rules_key(
        masses.abs_link_fill(args[3]) if p.role != "flexure" else masses.flexure_fill(20.0, args[4], args[3])))
        for p in args[1]))
    calls.clear()
    alone = [masses._plain_regions((key,))[0] for key in weighed]  # each shape with its own splits
    assert len(weighed) == 4 and shared < len(calls)  # the base, links and tip shared splits
    for key, regions in zip(weighed, masses._plain_regions(tuple(weighed))):
        single = alone[weighed.index(key)]
        for name, volume in regions.volume_mm3.items():
            assert volume == pytest.approx(single.volume_mm3[name], rel=1e-9, abs=1e-9)
            assert np.allclose(regions.moment_mm4[name], single.moment_mm4[name], rtol=1e-9, atol=1e-9)
    assert together.masses.total_g > 0


def test_a_finger_weighs_the_same_whatever_was_weighed_before_it():
    masses, args = _template_weighing()
    masses._plain_regions.cache_clear()
    fresh = masses.finger_weights(*args)
    masses._plain_regions.cache_clear()
    masses.finger_weights(args[0], args[1][::-1], *args[2:])  # its parts weighed tip first
    assert masses._plain_regions.cache_info().currsize == 1  # and the reverse order is another key
    after = masses.finger_weights(*args)
    for name, part in fresh.parts.items():
        assert after.parts[name].mass_g == part.mass_g
        assert np.array_equal(after.parts[name].com_mm, part.com_mm)

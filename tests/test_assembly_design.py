"""The design's ``assembly`` block: defaults, one-line refusals naming the field, and designs that build."""

import json
import re

import pytest
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.design import load_design
from fabgen.design.assembly import AssemblySpec
from fabgen.enums import Termination
from fabgen.errors import DesignError
from fabgen.pipeline import build, validate

from conftest import SECOND, SIXTH

runner = CliRunner()


def with_assembly(design_copy, block: str, template=SIXTH):
    path = design_copy(template)
    path.write_text(path.read_text() + f"assembly: {block}\n")
    return path


def test_defaults_are_the_readmes():
    a = load_design(SIXTH).assembly
    assert a == AssemblySpec()
    assert (a.fit.thickness_clearance_mm, a.fit.width_clearance_mm, a.fit.depth_clearance_mm) == (0.0, 0.15, 0.3)
    assert (a.pin.diameter_mm, a.pin.clearance_mm) == (1.75, 0.15)
    assert a.channel.min_bend_radius_mm == 5.0 and a.labels.depth_mm == 0.6
    assert (a.mount.screw, a.mount.count, a.mount.spacing_mm) == ("M3", 2, None)
    assert a.tip.termination is Termination.KNOT and a.knot_diameter_mm(1.0) == 3.0
    assert a.tendon.material == "braided UHMWPE (Dyneema)" and a.termination_allowance_mm == 30.0


@pytest.mark.parametrize("block, field, reason", [
    ("{fit: {thickness_clearance_mm: -0.5}}", "assembly.fit.thickness_clearance_mm", "from -0.1 to 1 mm"),
    ("{fit: {widht_clearance_mm: 0.1}}", "assembly.fit.widht_clearance_mm", "unknown field"),
    ("{pin: {diameter_mm: 0}}", "assembly.pin.diameter_mm", "from 0.5 to 5 mm"),
    ("{pin: {enabled: yes please}}", "assembly.pin.enabled", "must be true or false"),
    ("{channel: {min_bend_radius_mm: 0}}", "assembly.channel.min_bend_radius_mm", "from 0.5 to 100 mm"),
    ("{labels: {depth_mm: 5}}", "assembly.labels.depth_mm", "from 0.2 to 2 mm"),
    ("{mount: {screw: M5}}", "assembly.mount.screw", "must be one of M2, M2.5, M3, M4"),
    ("{mount: {count: 3}}", "assembly.mount.count", "from 1 to 2 screws"),
    ("{tip: {termination: glue}}", "assembly.tip.termination", "must be one of knot, crimp"),
    ("{tendon: {material: ''}}", "assembly.tendon.material", "printable characters"),
    ("{coupon: 1}", "assembly.coupon", "must be true or false"),
    ("[]", "assembly", "must be a mapping"),
])
def test_a_bad_field_is_refused_in_one_line(design_copy, block, field, reason):
    with pytest.raises(DesignError) as caught:
        load_design(with_assembly(design_copy, block))
    assert caught.value.field == field and reason in caught.value.reason


@pytest.mark.parametrize("old, new, field, home", [
    ("width_mm: 25}", "width_mm: 25, pocket_clearance_mm: 0.15}", "module.link.pocket_clearance_mm",
     "moved to assembly.fit"),
    ("clearance_mm: 0.3}", "clearance_mm: 0.3, anchor_diameter_mm: 2.2}", "module.tendon.anchor_diameter_mm",
     "moved to assembly.tip"),
])
def test_fields_that_moved_say_where(design_copy, old, new, field, home):
    with pytest.raises(DesignError, match=home) as caught:
        load_design(design_copy(SIXTH, {old: new}))
    assert caught.value.field == field


@pytest.mark.parametrize("block, field, fragment", [
    ("{pin: {diameter_mm: 3}}", "assembly.pin.diameter_mm", "needs a flexure tab of at least"),
    ("{labels: {depth_mm: 1.2}}", "assembly.labels.depth_mm", "thinner than checks.min_wall_mm"),
    ("{mount: {spacing_mm: 30}}", "assembly.mount.spacing_mm", "through the base's sides"),
    ("{mount: {spacing_mm: 4}}", "assembly.mount.spacing_mm", "into each other"),
    ("{mount: {plate_mm: 14}}", "assembly.mount.screw", "past its flexure pocket"),
    ("{tip: {knot_diameter_mm: 9}}", "assembly.tip.knot_diameter_mm", "no room past its pocket"),
    ("{tip: {knot_diameter_mm: 14}}", "assembly.tip.knot_diameter_mm", "does not fit the tip"),
    ("{tip: {knot_diameter_mm: 6}}", "assembly.channel.min_bend_radius_mm", "to its counterbore in 3.7 mm at a radius"),
    # a jog steep enough to print a bore under the tendon and its margin (the tip prints upright)
    ("{tip: {knot_diameter_mm: 5.5}, channel: {min_bend_radius_mm: 0.5}}", "assembly.tip.knot_diameter_mm",
     "jogs 54° off the print's vertical to reach it; its layers would leave a 1.113 mm bore"),
])
def test_no_room_for_a_feature_is_refused_before_any_mesh_exit_2(design_copy, tmp_path, block, field, fragment):
    path = with_assembly(design_copy, block)
    done = runner.invoke(app, ["build", str(path), "--out", str(tmp_path / "out"), "-q"])
    assert done.exit_code == 2, done.output
    line = done.output.strip()
    assert line.startswith(f"error: {field}: ") and fragment in line and "\n" not in line
    assert not (tmp_path / "out").exists()
    assert runner.invoke(app, ["solve", str(path)]).exit_code == 2  # solve plans the parts: the same refusal


def test_a_crossing_channel_too_tight_for_its_link_names_the_bend_radius(design_copy, tmp_path):
    path = with_assembly(design_copy, "{channel: {min_bend_radius_mm: 9}}", SECOND)
    done = runner.invoke(app, ["build", str(path), "--out", str(tmp_path / "out"), "-q"])
    assert done.exit_code == 2
    assert done.output.startswith("error: assembly.channel.min_bend_radius_mm: link-01-crossing's crossing "
                                  "channel cannot bend at 9 mm")
    assert "at most 5." in done.output  # and the largest radius that fits


@pytest.mark.parametrize("block", [
    "{tip: {termination: crimp, crimp_diameter_mm: 2, crimp_length_mm: 4}}",
    "{pin: {enabled: false}, labels: {enabled: false}, coupon: false}",
    "{fit: {thickness_clearance_mm: -0.05, width_clearance_mm: 0.2}, mount: {screw: M2.5, count: 1}}",
])
def test_other_choices_build_and_validate(design_copy, tmp_path, block):
    result = build(with_assembly(design_copy, block, SECOND), tmp_path, report=False)
    report = validate(result.out_dir)
    assert report.passed, report.failures
    manifest = json.loads((result.out_dir / "sixth" / "manifest.json").read_text())
    checks = {r.check for r in report.results}
    if "crimp" in block:
        assert manifest["tendon"]["termination"] == "crimp"
        assert any(i["kind"] == "sleeve" for i in manifest["bom"])
        tip = next(p["shape"] for p in manifest["parts"] if p["role"] == "tip")
        assert tip["anchor_diameter_mm"] == pytest.approx(2.2) and tip["anchor_depth_mm"] == pytest.approx(4.5)
    if "enabled: false" in block:
        assert not {"fit.pin", "wall.pin", "label.text"} & checks
        assert not any(p["role"] == "coupon" for p in manifest["parts"])
        assert manifest["play"]["pin_limit_per_joint_rad"] is None
    if "count: 1" in block:
        base = next(p["shape"] for p in manifest["parts"] if p["role"] == "base")
        assert base["mount"]["positions_z_mm"] == [0.0] and base["mount"]["screw"] == "M2.5"
        assert manifest["joints"][0]["play_rad"] == 0.0  # an interference fit cannot rock


def test_a_tip_channel_that_jogs_to_its_counterbore_prints_its_bore(design_copy, tmp_path):
    """A 4.5 mm knot sits nearer the mid-plane than the tendon: the tip's channel jogs as gently as the
    tip allows, and its bore as printed (validate's ``tendon.path``) clears the tendon and its margin."""
    from fabgen.geometry.bore import BORE_MARGIN_MM

    path = with_assembly(design_copy, "{tip: {knot_diameter_mm: 4.5}, channel: {min_bend_radius_mm: 1}}")
    result = build(path, tmp_path, report=False)
    manifest = json.loads((result.out_dir / "sixth" / "manifest.json").read_text())
    tip = next(p for p in manifest["parts"] if p["role"] == "tip")
    assert tip["shape"]["exit_offset_mm"] < 6.0 - 1.0  # it jogged toward the mid-plane
    assert tip["shape"]["bend_radius_mm"] > 1.0  # gentler than the least radius allowed
    bore = next(r for r in validate(result.out_dir).results if r.item.endswith("link-07-tip") and r.check == "tendon.path")
    print(f"\ntip jog: exit at {tip['shape']['exit_offset_mm']:.2f} mm, radius {tip['shape']['bend_radius_mm']} mm, "
          f"bore {bore.measured}")
    clear = float(re.search(r"is ([0-9.]+) mm clear", bore.measured).group(1))
    assert bore.passed and clear >= 1.0 + BORE_MARGIN_MM


def test_a_label_deeper_than_half_a_thin_flexure_is_refused_before_any_mesh(design_copy, tmp_path):
    """A 0.6 mm label in a 1 mm flexure would cut its tab apart (found by the property run as a
    mesh of several bodies): refused naming the label depth; half the thickness is allowed."""
    path = design_copy(SIXTH, {"thickness_mm: 2.5": "thickness_mm: 1"})
    done = runner.invoke(app, ["build", str(path), "--out", str(tmp_path / "out"), "-q"])
    assert done.exit_code == 2, done.output
    assert done.output.startswith("error: assembly.labels.depth_mm: 0.6 mm is deeper than half of joint 1's")
    assert not (tmp_path / "out").exists()
    path.write_text(path.read_text() + "assembly: {labels: {depth_mm: 0.5}}\n")
    solved = runner.invoke(app, ["solve", str(path)])
    assert solved.exit_code == 0, solved.output

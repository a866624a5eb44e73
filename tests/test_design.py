"""design.yaml validation: every bad field is named, with the reason."""

import numpy as np
import pytest

from fabgen.design import load_design
from fabgen.errors import DesignError

from conftest import SECOND, SIXTH


def test_templates_load():
    design = load_design(SIXTH)
    finger = design.fingers[0]
    assert design.name == "soft-sixthfinger"
    assert finger.n_joints == 7 and finger.routing == ("auto",) * 7
    assert finger.target.angle_rad.shape == (21, 7)
    assert finger.modules[0].flexure.length_mm == 13 and finger.modules[0].tendon.offset_mm == 6
    assert load_design(SECOND).material.mapping == "proportional"


def test_records_are_frozen():
    design = load_design(SIXTH)
    with pytest.raises(AttributeError):
        design.fingers[0].modules[0].flexure.length_mm = 3  # type: ignore[misc]
    with pytest.raises(ValueError):
        design.fingers[0].target.angle_rad[1, 1] = 0.0


BAD = [
    ({"fingers:\n  - name: sixth\n    modules: 7\n":
      "fingers:\n  - name: sixth\n    modules: 7\n    module: {flexure: {thickness_mm: -2}}\n"},
     "fingers[0].module.flexure.thickness_mm: must be > 0, got -2"),
    ({"width_mm: 21, tab_mm: 4": "width_mm: 21, tab_mm: 4, colour: red"},
     "module.flexure.colour: unknown field; expected one of length_mm, thickness_mm, width_mm, tab_mm"),
    ({"routing: auto": "routing: sideways"},
     "fingers[0].routing: must be one of auto, straight, switched, got 'sideways'"),
    ({"routing: auto": "routing: [auto, auto]"}, "fingers[0].routing: must list 7 joints, got 2"),
    ({"mapping: pchip": "mapping: cubic"}, "material.mapping: must be one of pchip, linear, proportional"),
    ({"modules: 7": "modules: 6"}, "fingers[0].target.joint_trajectory: first-synergy.csv line 4: expected 7 columns"),
    ({"first-synergy.csv": "missing.csv"}, "fingers[0].target.joint_trajectory: file not found"),
    ({"fabgen: 1": "fabgen: 2"}, "fabgen: must be 1"),
    ({"height_mm: 16": "height_mm: 13"}, "module.link.height_mm: must leave a wall outside the tendon channel"),
    ({"offset_mm: 6": "offset_mm: 1.5"}, "module.tendon.offset_mm: the tendon channel must clear the flexure pocket"),
    ({"scale: fit-material}": "scale: fixed-force}", "max_force_n: 1.5, ": ""},
     "fingers[0].actuation.max_force_n: required with scale: fixed-force"),
    ({"max_force_n: 1.5": "max_force_n: yes"}, "fingers[0].actuation.max_force_n: must be a number, got true/false True"),
    ({"name: soft-sixthfinger": "name: ../escape"}, "name: must be a name of letters"),
    ({"tab_mm: 4}": "tab_mm: 4}\n  bogus: [1"}, "not valid YAML at line"),
]


@pytest.mark.parametrize("replace,message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_field_is_named(design_copy, replace, message):
    path = design_copy(SIXTH, replace)
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def trajectory_text(rows):
    return "f_n,q1,q2\n" + "\n".join(",".join(str(v) for v in row) for row in rows) + "\n"


@pytest.mark.parametrize("rows,message", [
    ([[0, 0.1, 0.0], [1, 0.2, 0.3]], "the rest pose is not straight"),
    ([[0.5, 0, 0], [1, 0.2, 0.3]], "must have f_n = 0"),
    ([[0, 0, 0], [1, 0.2, 0.3], [1, 0.3, 0.4]], "f_n must increase"),
    ([[0, 0, 0]], "needs the rest pose and at least one more sample"),
])
def test_bad_trajectory_is_refused(design_copy, tmp_path, rows, message):
    path = design_copy(SIXTH, {"modules: 7": "modules: 2", "first-synergy.csv": "mine.csv"})
    (tmp_path / "mine.csv").write_text(trajectory_text(rows))
    with pytest.raises(DesignError, match=message):
        load_design(path)


def test_per_module_override_and_section_rule(design_copy):
    path = design_copy(SIXTH, {"modules: 7": "modules: [{}, {flexure: {length_mm: 15}}, {}, {}, {}, {}, {}]"})
    finger = load_design(path).fingers[0]
    assert [m.flexure.length_mm for m in finger.modules] == [13, 15, 13, 13, 13, 13, 13]
    path = design_copy(SIXTH, {"modules: 7": "modules: [{}, {flexure: {width_mm: 18}}, {}, {}, {}, {}, {}]"})
    with pytest.raises(DesignError, match=r"fingers\[0\].modules\[1\].flexure.width_mm: must be the same"):
        load_design(path)


def test_custom_table_path(design_copy, tmp_path):
    table = tmp_path / "mine.csv"
    table.write_text("# geometry: length_mm=13 thickness_mm=2.5 width_mm=21\n"
                     "infill_pct,young_modulus_mpa,stiffness_nmm_per_rad,"
                     "lateral_stiffness_nmm_per_rad,torsional_stiffness_nmm_per_rad\n"
                     "10,1,4,300,20\n100,10,50,3000,200\n")
    design = load_design(design_copy(SIXTH, {"flexure: tpu-table1": "flexure: mine.csv"}))
    assert design.material.table.name == "mine.csv"
    assert np.isclose(design.material.table.stiffness_nmm_per_rad[-1], 50)


@pytest.mark.parametrize("replace,message", [
    ({"height_mm: 16": "height_mm: 14.8"},
     "module.link.height_mm: the wall outside the tendon channel is 0.75 mm, thinner than "
     "checks.min_wall_mm = 0.8"),
    ({"width_mm: 25": "width_mm: 22.5"},
     "module.link.width_mm: the wall beside the flexure pocket is 0.6 mm, thinner than "
     "checks.min_wall_mm = 0.8"),
])
def test_thin_walls_are_refused_at_the_default_minimum(design_copy, replace, message):
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, replace))
    assert str(info.value) == message


def test_min_wall_is_a_design_field(design_copy):
    path = design_copy(SIXTH, {"width_mm: 25": "width_mm: 22.5",
                               "name: soft-sixthfinger": "name: thin\nchecks: {min_wall_mm: 0.5}"})
    design = load_design(path)
    assert design.min_wall_mm == 0.5
    assert design.fingers[0].modules[0].link.width_mm == 22.5


FINGERTIP = SIXTH.parent / "fingertip-first-synergy.yaml"


def test_fingertip_target_loads_with_method_and_match():
    finger = load_design(FINGERTIP).fingers[0]
    assert finger.design_method == "fit" and finger.match == "points"
    assert finger.rest_fingertip_mm == (189.0, 0.0)
    assert finger.target.xy_mm.shape == (41, 2) and finger.target.phi_rad is None


@pytest.mark.parametrize("replace,message", [
    ({"design_method: fit": "design_method: magic"}, "fingers[0].design_method: must be one of fit, paper"),
    ({"match: points": "match: roughly"}, "fingers[0].match: must be one of points, path"),
    ({"design_method: fit": "design_method: paper", "match: points": "match: path"},
     "fingers[0].match: path matching applies to design_method: fit only"),
    ({"fingertip_trajectory: first-synergy-fingertip.csv": "fingertip_trajectory: [[0, 180, 0], [1, 170, 20], [2, 150, 40]]"},
     "fingers[0].target.fingertip_trajectory: inline: the first sample must be the straight finger's tip (189, 0)"),
    ({"fingertip_trajectory: first-synergy-fingertip.csv": "fingertip_trajectory: [[0, 189, 0], [1, 170], [2, 150, 40]]"},
     "fingers[0].target.fingertip_trajectory: inline: every row must have 3"),
    ({"fingertip_trajectory: first-synergy-fingertip.csv": "fingertip_trajectory: [[0, 189, 0], [1, 170, x], [2, 150, 40]]"},
     "fingers[0].target.fingertip_trajectory[1][2]: must be a number"),
])
def test_bad_fingertip_design_is_named(design_copy, replace, message):
    with pytest.raises(DesignError) as info:
        load_design(design_copy(FINGERTIP, replace))
    assert message in str(info.value)


def test_design_method_on_a_joint_target_is_refused(design_copy):
    path = design_copy(SIXTH, {"routing: auto": "routing: auto\n    design_method: paper"})
    with pytest.raises(DesignError, match=r"fingers\[0\].design_method: applies to a fingertip_trajectory"):
        load_design(path)


def test_inline_fingertip_rows_with_heading(design_copy):
    rows = "[[0, 189, 0, 0], [0.5, 180, 40, 0.5], [1, 150, 80, 1.1]]"
    path = design_copy(FINGERTIP, {"fingertip_trajectory: first-synergy-fingertip.csv":
                                   f"fingertip_trajectory: {rows}"})
    target = load_design(path).fingers[0].target
    assert target.source == "inline" and np.allclose(target.phi_rad, [0, 0.5, 1.1])

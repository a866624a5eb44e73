"""design.yaml validation: every bad field is named, with the reason."""

import re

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
     "fingers[0].module.flexure.thickness_mm: must be from 0.01 to 500 mm, got -2"),
    ({"width_mm: 21, tab_mm: 4": "width_mm: 21, tab_mm: 4, colour: red"},
     "module.flexure.colour: unknown field; expected one of length_mm, thickness_mm, width_mm, tab_mm"),
    ({"routing: auto": "routing: sideways"},
     "fingers[0].routing: must be one of auto, straight, switched, got 'sideways'"),
    ({"routing: auto": "routing: [auto, auto]"}, "fingers[0].routing: must list 7 joints, got 2"),
    ({"mapping: pchip": "mapping: cubic"}, "material.mapping: must be one of pchip, linear, proportional"),
    ({"modules: 7": "modules: 6"}, "fingers[0].target.joint_trajectory: first-synergy.csv line 3: header "
     "'f_n,q1,q2,q3,q4,q5,q6,q7' not recognised; accepted: f_n,q1..q6 (or no header line)"),
    ({"first-synergy.csv": "missing.csv"}, "fingers[0].target.joint_trajectory: file not found"),
    ({"fabgen: 1": "fabgen: 2"}, "fabgen: must be 1"),
    ({"height_mm: 16": "height_mm: 13"}, "module.link.height_mm: must leave a wall outside the tendon channel"),
    ({"offset_mm: 6": "offset_mm: 1.5"}, "module.tendon.offset_mm: the tendon channel must clear the flexure pocket"),
    ({"scale: fit-material}": "scale: fixed-force}", "max_force_n: 1.5, ": ""},
     "fingers[0].actuation.max_force_n: required with scale: fixed-force"),
    ({"max_force_n: 1.5": "max_force_n: yes"}, "fingers[0].actuation.max_force_n: must be a number, got true"),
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
     "fingers[0].target.fingertip_trajectory[0]: the first sample must be the straight finger's tip (189, 0)"),
    ({"fingertip_trajectory: first-synergy-fingertip.csv": "fingertip_trajectory: [[0, 189, 0], [1, 170], [2, 150, 40]]"},
     "fingers[0].target.fingertip_trajectory[1]: must be a row [f_n, x_mm, y_mm(, phi_rad)] as wide as the first"),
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


# ---------------------------------------------------------------- reach, messages, enums

SHORT = """fabgen: 1
name: short
fingers:
  - name: f
    modules: 3
    actuation: {scale: fit-material}
    target:
      fingertip_trajectory: TARGET
"""


def short_design(tmp_path, target: str, name: str = "short.yaml"):
    path = tmp_path / name
    path.write_text(SHORT.replace("TARGET", target))
    return path


def test_a_target_beyond_the_fingers_reach_is_refused_at_load(tmp_path, monkeypatch):
    import fabgen.mechanics.fit as fit

    monkeypatch.setattr(fit, "fit_stiffness", lambda *a, **k: pytest.fail("fitted"))
    # 3 modules of 13 + 14 mm: the straight finger reaches 81 mm
    path = short_design(tmp_path, "[[0, 81, 0], [0.5, 75, 20], [1, 200, 10], [2, 300, 0]]")
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert str(info.value) == ("fingers[0].target.fingertip_trajectory[2]: (200, 10) is 200.2 mm "
                               "from the origin, beyond the finger's reach of 81 mm (its straight length)")
    (tmp_path / "far.csv").write_text("f_n,x_mm,y_mm\n0,81,0\n0.5,60,40\n# a comment\n1,1e308,1e308\n")
    with pytest.raises(DesignError) as info:
        load_design(short_design(tmp_path, "far.csv"))
    assert str(info.value).startswith("fingers[0].target.fingertip_trajectory: far.csv line 5: "
                                      "(1e+308, 1e+308) is farther from the origin, beyond")


def test_points_just_inside_the_reach_load(tmp_path):
    # on the circle of radius 81 mm (a pose no finger makes exactly, but not beyond the reach)
    target = load_design(short_design(tmp_path, "[[0, 81, 0], [0.5, 0, 81], [1, -81, 0.005]]"))
    assert target.fingers[0].target.xy_mm.shape == (3, 2)


@pytest.mark.parametrize("text,message", [
    ("fabgen: 1\nname: a\nname: b\n", "design.yaml line 3: duplicate key name (first at line 2)"),
    ("fabgen: 1\nname: a\nfingers:\n  - {name: f, modules: 2, modules: 3}\n",
     "design.yaml line 4: duplicate key modules (first at line 4)"),
])
def test_a_duplicate_yaml_key_is_an_error_naming_the_key_and_line(tmp_path, text, message):
    path = tmp_path / "design.yaml"
    path.write_text(text)
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert str(info.value) == message


def test_an_unknown_builtin_table_name_suggests_the_builtin_names(design_copy):
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, {"flexure: tpu-table1": "flexure: tpu-table2"}))
    message = str(info.value)
    assert message.startswith("material.flexure: file not found: ")
    assert message.endswith("tpu-table2; nor is 'tpu-table2' a built-in table (tpu-table1)")


@pytest.mark.parametrize("header,message", [
    ("force,q1,q2", "mine.csv line 1: header 'force,q1,q2' not recognised; accepted: f_n,q1..q2 "
                    "(or no header line)"),
    ("f_n,x_mm,y_mm", "header 'f_n,x_mm,y_mm' not recognised; accepted: f_n,q1..q2"),
])
def test_an_unrecognised_trajectory_header_says_which_are_accepted(design_copy, tmp_path, header,
                                                                    message):
    path = design_copy(SIXTH, {"modules: 7": "modules: 2", "first-synergy.csv": "mine.csv"})
    (tmp_path / "mine.csv").write_text(f"{header}\n0,0,0\n1,0.1,0.2\n")
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert message in str(info.value)


def test_an_unrecognised_fingertip_header_says_which_are_accepted(tmp_path):
    (tmp_path / "tip.csv").write_text("f,x,y\n0,81,0\n1,70,30\n2,50,50\n")
    with pytest.raises(DesignError) as info:
        load_design(short_design(tmp_path, "tip.csv"))
    assert str(info.value) == ("fingers[0].target.fingertip_trajectory: tip.csv line 1: header "
                               "'f,x,y' not recognised; accepted: f_n,x_mm,y_mm or "
                               "f_n,x_mm,y_mm,phi_rad (or no header line)")
    (tmp_path / "tip.csv").write_text("F_N, X_MM, Y_MM\n0,81,0\n1,70,30\n2,50,50\n")
    assert load_design(short_design(tmp_path, "tip.csv")).fingers[0].target.source == "tip.csv"


def test_an_unrecognised_table_header_says_which_columns_are_accepted(design_copy, tmp_path):
    (tmp_path / "mine.csv").write_text("# geometry: length_mm=13 thickness_mm=2.5 width_mm=21\n"
                                       "infill,young_modulus_mpa,stiffness_nmm_per_rad,"
                                       "lateral_stiffness_nmm_per_rad,torsional_stiffness_nmm_per_rad\n"
                                       "10,1,4,300,20\n100,10,50,3000,200\n")
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, {"flexure: tpu-table1": "flexure: mine.csv"}))
    assert str(info.value) == (
        "material.flexure: table 'mine.csv' line 2: header: lacks columns infill_pct; the columns "
        "are infill_pct and stiffness_nmm_per_rad, and optionally young_modulus_mpa, "
        "lateral_stiffness_nmm_per_rad, torsional_stiffness_nmm_per_rad, k_sd, n, method (in any order)")


@pytest.mark.parametrize("target", ["{}", "{joint_trajectory: first-synergy.csv, "
                                          "fingertip_trajectory: first-synergy-fingertip.csv}"])
def test_a_target_must_give_exactly_one_kind(design_copy, target):
    path = design_copy(SIXTH, {"target:\n      joint_trajectory: first-synergy.csv": f"target: {target}"})
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert str(info.value) == ("fingers[0].target: must give exactly one of joint_trajectory or "
                               "fingertip_trajectory")


def test_closed_vocabularies_load_as_enums():
    from fabgen.enums import DesignMethod, InfillMapping, Match, Routing, ScaleMode, TendonModel

    joint, tip = load_design(SECOND), load_design(FINGERTIP)
    finger = joint.fingers[0]
    assert all(type(r) is Routing for r in finger.routing)
    assert type(finger.tendon_model) is TendonModel and type(finger.actuation.scale) is ScaleMode
    assert type(joint.material.mapping) is InfillMapping and joint.material.mapping is InfillMapping.PROPORTIONAL
    assert tip.fingers[0].design_method is DesignMethod.FIT and tip.fingers[0].match is Match.POINTS


@pytest.mark.parametrize("field,replace,enum", [
    ("fingers[0].routing", {"routing: auto": "routing: x"}, "Routing"),
    ("fingers[0].tendon_model", {"tendon_model: exact": "tendon_model: x"}, "TendonModel"),
    ("fingers[0].actuation.scale", {"scale: fit-material": "scale: x"}, "ScaleMode"),
    ("material.mapping", {"mapping: pchip": "mapping: x"}, "InfillMapping"),
])
def test_choices_in_messages_come_from_the_enums(design_copy, field, replace, enum):
    import fabgen.enums as enums

    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, replace))
    values = ", ".join(getattr(enums, enum).values())
    assert str(info.value) == f"{field}: must be one of {values}, got 'x'"


@pytest.mark.parametrize("rows,message", [
    ("[[0, 81, 0], [0, 70, 30], [1, 50, 50]]", "[1]: f_n must increase from sample to sample"),
    ("[[0.5, 81, 0], [1, 70, 30], [2, 50, 50]]", "[0]: the first sample is the rest pose and must have f_n = 0"),
    ("[[0, 81, 0], [1, 70, 30]]", ": inline: needs the rest pose and at least two more samples"),
    ("[[0, 81, 0], [1, .nan, 30], [2, 50, 50]]", "[1][1]: must be a finite number, got nan"),
    ("[[0, 81, 0], [1, 70, 30], [2.0e+300, 50, 50]]", "[2]: f_n must be from 0 to 1e+06, got 2e+300"),
])
def test_fingertip_rows_pass_the_same_trajectory_check(tmp_path, rows, message):
    with pytest.raises(DesignError) as info:
        load_design(short_design(tmp_path, rows))
    assert str(info.value) == f"fingers[0].target.fingertip_trajectory{message}"


def test_joint_rows_pass_the_same_trajectory_check(design_copy, tmp_path):
    path = design_copy(SIXTH, {"modules: 7": "modules: 2", "first-synergy.csv": "mine.csv"})
    for rows, message in (("0,0,0\n0,0.1,0.2\n", "line 2: f_n must increase from sample to sample"),
                          ("0.5,0,0\n1,0.1,0.2\n", "line 1: the first sample is the rest pose"),
                          ("0,0,0\n1,nan,0.2\n", "line 2: q1 must be from -3.14159 to 3.14159, got nan"),
                          ("0,0,0\n1,4,0.2\n", "line 2: q1 must be from -3.14159 to 3.14159, got 4")):
        (tmp_path / "mine.csv").write_text(rows)
        with pytest.raises(DesignError) as info:
            load_design(path)
        assert f"fingers[0].target.joint_trajectory: mine.csv {message}" in str(info.value)


LONG = "x" * 1000  # under libyaml's 1024-character limit on a plain key


@pytest.mark.parametrize("replace,field", [
    ({"routing: auto": f"routing: {LONG}"}, "fingers[0].routing: must be one of"),
    ({"name: soft-sixthfinger": f"name: '{LONG}!'"}, "name: must be a name"),
    ({"routing: auto": f"routing: auto\n    {LONG}: 1"}, "fingers[0].'xxx"),
    ({"length_mm: 13": "length_mm: 1" + "x" * 900}, "module.flexure.length_mm: must be a number"),
    ({"length_mm: 13": "length_mm: 1" + "0" * 900}, "module.flexure.length_mm: must be from"),
    ({"first-synergy.csv": "mine.csv"}, "fingers[0].target.joint_trajectory: mine.csv line 3:"),
    ({"flexure: tpu-table1": "flexure: table.csv"}, "material.flexure: table 'table.csv' line 7:"),
])
def test_messages_quote_at_most_60_characters_of_a_bad_value(design_copy, tmp_path, replace, field):
    (tmp_path / "mine.csv").write_text(f"f_n,q1,q2,q3,q4,q5,q6,q7\n0,0,0,0,0,0,0,0\n1,{LONG},0,0,0,0,0,0\n")
    (tmp_path / "table.csv").write_text(TABLE_TEXT.replace("6.0526", LONG))
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, replace))
    message = str(info.value)
    assert message.startswith(field), message
    assert re.search(r"[x0]{59}", message) and not re.search(r"[x0]{61}", message), message
    assert len(message) < 260, message


TABLE_TEXT = (SIXTH.parent.parent / "fabgen" / "materials" / "data" / "tpu-table1.csv").read_text()


@pytest.mark.parametrize("replace,message", [
    ({"fabgen: 1": "fabgen: true"}, "fabgen: must be 1 (the design file format version), got true"),
    ({"fabgen: 1": "fabgen: 1.0"}, "fabgen: must be 1 (the design file format version), got 1.0"),
    ({"modules: 7": "modules: 7.0"}, "fingers[0].modules: must be a count or a list of modules, got 7.0"),
    ({"modules: 7": "modules: 101"}, "fingers[0].modules: must be from 1 to 100 modules, got 101"),
    ({"length_mm: 14": "length_mm: 1e3"}, "module.link.length_mm: must be from 0.01 to 500 mm, got 1000.0"),
    ({"name: sixth": 'name: "sixth\\n"'}, "fingers[0].name: must be a name of letters"),
])
def test_yaml_types_and_ranges_are_checked(design_copy, replace, message):
    with pytest.raises(DesignError) as info:
        load_design(design_copy(SIXTH, replace))
    assert str(info.value).startswith(message)


TWO = "fabgen: 1\nname: x\nfingers: [{name: f, modules: 2, target: {TARGET}}]\n"


@pytest.mark.parametrize("text,files,message", [
    (TWO.replace("TARGET", "fingertip_trajectory: [[0, 54, 0], [1, 1" + "0" * 400 + ", 0], [2, 1, 1]]"), {},
     "fingers[0].target.fingertip_trajectory[1][1]: must be a finite number, got 1000"),
    (TWO.replace("TARGET", "joint_trajectory: t.csv"), {"t.csv": "f_n,q1,q2\n"},
     "fingers[0].target.joint_trajectory: t.csv: needs the rest pose and at least one more sample"),
    (TWO.replace("TARGET", "joint_trajectory: t.csv"), {"t.csv": ""},
     "t.csv: needs the rest pose and at least one more sample"),
    (TWO.replace("TARGET", "fingertip_trajectory: []"), {},
     "fingers[0].target.fingertip_trajectory: inline: needs the rest pose and at least two more"),
    (TWO.replace("TARGET", 'joint_trajectory: "\\0"'), {},
     "fingers[0].target.joint_trajectory: cannot read"),
    ("[]", {}, "design.yaml: must be a mapping of fabgen, name, checks, printer, module, material, assembly, "
     "fingers, simulation, tolerances, loads, got a list of 0"),
    ("fabgen: 1\nname: x\n? [a, b]\n: 1\n", {}, "design.yaml: not valid YAML at line 3, column 3: found unhashable key"),
    ("fabgen: 1\nname: !!python/object:os.system x\n", {}, "design.yaml: not valid YAML at line 2"),
    ("fabgen: 1\nname: 2001-13-45\n", {}, "design.yaml: a value cannot be read: month must be in 1..12"),
    ("fabgen: 1\nname: x\n---\nfabgen: 1\n", {}, "design.yaml: not valid YAML at line 3, column 1"),
])
def test_careless_inputs_end_in_one_line(tmp_path, text, files, message):
    for name, content in files.items():
        (tmp_path / name).write_text(content)
    (tmp_path / "design.yaml").write_text(text)
    with pytest.raises(DesignError) as info:
        load_design(tmp_path / "design.yaml")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_design_that_is_not_utf8_is_refused(tmp_path):
    (tmp_path / "design.yaml").write_bytes(b"\xff\xfefabgen: 1\n")
    with pytest.raises(DesignError, match=r"design: .*design.yaml is not UTF-8 text \(byte 0\)"):
        load_design(tmp_path / "design.yaml")

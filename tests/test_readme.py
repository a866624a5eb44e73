"""The README says what CI runs and how to start, and states the limits the code enforces."""

import re

from conftest import ROOT

README = (ROOT / "README.md").read_text()


def section(title: str) -> str:
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, re.M | re.S)
    assert match, f"README has no '## {title}' section"
    return match.group(1)


def commands(text: str) -> list[str]:
    """The lines of every fenced code block in ``text``."""
    return [line for block in re.findall(r"^```\n(.*?)^```", text, re.M | re.S)
            for line in block.splitlines() if line.strip()]


def ci_commands() -> list[str]:
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    return [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]


def test_readme_keeps_exactly_its_two_set_up_commands():
    assert commands(section("Set up")) == [
        "python -m pip install -e . && fabgen build templates/soft-sixthfinger.yaml",
        'python -m pip install -q -e ".[test]" && python -m pytest -q',
    ]


def test_the_readme_test_command_is_the_one_ci_runs():
    readme_test = commands(section("Set up"))[1]
    ci = ci_commands()
    runs_tests = [line for line in ci if "pytest" in line]
    assert runs_tests == [readme_test]
    assert ci[-1] == readme_test  # the last thing CI does


def test_the_ci_comment_names_files_that_exist():
    text = (ROOT / ".ci" / "run").read_text()
    for name in re.findall(r"tests/\w+\.py", text):
        assert (ROOT / name).is_file(), name


def test_the_limits_section_states_the_limits_the_code_enforces():
    from fabgen.design import LIMITS

    limits = section("Limits")
    rows = dict(re.findall(r"^\| (.+?) \| (.+?) \|$", limits, re.M))

    def row(name: str) -> str:
        assert name in rows, (name, sorted(rows))
        return rows[name]

    assert f"at most {LIMITS.design_file_bytes} bytes" in row("design file")
    assert f"at most {LIMITS.csv_file_bytes} bytes" in row("trajectory CSV, material table")
    assert "no aliases" in row("YAML") and f"at most {LIMITS.yaml_depth} levels" in row("YAML")
    assert f"integers of at most {LIMITS.int_digits} digits" in row("YAML")
    assert f"at most {LIMITS.name_chars} characters" in row("`name`, `fingers[].name`")
    assert row("`fingers`") == f"1 to {LIMITS.fingers} fingers"
    assert row("`fingers[].modules`") == f"1 to {LIMITS.modules} modules"
    assert f"at most {LIMITS.samples}" in row("trajectory samples")
    assert row("material table rows") == f"2 to {LIMITS.table_rows}"
    low, high = LIMITS.length_mm
    assert row("every length (`*_mm`, `checks.min_wall_mm`)") == f"{low:g} to {high:g} mm"
    low, high = LIMITS.clearance_mm
    assert row("`tendon.clearance_mm`, `tendon.chamfer_mm`") == f"{low:g} to {high:g} mm"
    low, high = LIMITS.force_n
    assert row("`actuation.max_force_n`") == f"{low:g} to {high:g} N"
    low, high = LIMITS.sample_force
    assert row("`f_n` of a trajectory").startswith(f"{low:g} to {high:g}")
    assert row("joint angles `q1..qn`").startswith(f"{-LIMITS.joint_angle_rad:g} to {LIMITS.joint_angle_rad:g}")
    assert f"at most {LIMITS.quoted_chars} characters" in row("a bad value quoted in a message")


def test_the_assembly_section_shows_the_sheet_and_its_defaults():
    """Issue 10: the README shows the assembly sheet (a screenshot in the repository) and explains the fit."""
    from fabgen.design.assembly import FitSpec

    text = section("Assembly")
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert images == ["docs/assembly-sheet.png"]
    data = (ROOT / images[0]).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width >= 800 and height > 2 * width  # the whole page, not a thumbnail
    fit = FitSpec()
    assert (f"thickness_clearance_mm: {fit.thickness_clearance_mm:g}, width_clearance_mm: "
            f"{fit.width_clearance_mm:g}, depth_clearance_mm: {fit.depth_clearance_mm:g}") in text
    for reason in ("slip fit", "zero fit", "ABS shrinks"):
        assert reason in text


def test_the_loads_section_draws_the_orientation_convention():
    """Issue 15: the README explains the orientation convention with a small figure (an SVG in the
    repository that names the three axes and the origin the text describes)."""
    from xml.etree import ElementTree as ET

    text = section("Loads: weight, grasp and actuator")
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert images == ["docs/orientation.svg"]
    root = ET.fromstring((ROOT / images[0]).read_bytes())
    assert root.tag == "{http://www.w3.org/2000/svg}svg" and float(root.get("width")) <= 800
    words = " ".join(t.text or "" for t in root.iter("{http://www.w3.org/2000/svg}text"))
    for axis in ("+x: along the straight finger", "+y: the side straight routing curls",
                 "+z: across the width", "O"):
        assert axis in words
    assert "`O` is on the flexure mid-plane at the base link's distal face" in text

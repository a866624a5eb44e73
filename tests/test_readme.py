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

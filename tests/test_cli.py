"""The fabgen command: through typer's CliRunner and as a real subprocess."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fabgen.cli import app

from conftest import ROOT, SECOND, SIXTH

runner = CliRunner()


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_build_through_clirunner(tmp_path):
    result = runner.invoke(app, ["build", str(SECOND), "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    assert "wrote 36 files" in result.output
    assert (tmp_path / "second-synergy" / "sixth" / "parts" / "link-01-crossing.stl").is_file()


def test_solve_prints_the_joint_table():
    result = runner.invoke(app, ["solve", str(SIXTH)])
    assert result.exit_code == 0, result.output
    lines = [line.split() for line in result.output.splitlines()]
    rows = [cells for cells in lines if cells and cells[0] in "1234567" and len(cells) == 9]
    assert [r[0] for r in rows] == list("1234567")
    assert [r[1] for r in rows] == ["straight"] * 7
    assert float(rows[-1][2]) == pytest.approx(46.052, abs=1e-3)
    assert rows[-1][5] == "100"


def test_build_as_a_subprocess(tmp_path):
    env = {**os.environ, "COLUMNS": "100"}
    done = subprocess.run([sys.executable, "-m", "fabgen", "build", str(SIXTH), "-o", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "wrote 36 files" in done.stdout
    assert (tmp_path / "soft-sixthfinger" / "sixth" / "manifest.json").is_file()


BAD_DESIGNS = {
    "negative thickness": ({"thickness_mm: 2.5": "thickness_mm: -2"},
                           "module.flexure.thickness_mm: must be > 0, got -2"),
    "unknown routing": ({"routing: auto": "routing: [auto, auto, sideways, auto, auto, auto, auto]"},
                        "fingers[0].routing[2]: must be one of auto, straight, switched"),
    "wrong trajectory columns": ({"modules: 7": "modules: 5"},
                                 "fingers[0].target.joint_trajectory: first-synergy.csv line 4"),
    "stiffness span beyond the material": (
        {"infill_step_pct: 1": "infill_step_pct: 1\n", "flexure: tpu-table1": "flexure: narrow.csv"},
        "fingers[0]: stiffness ratios span"),
}


@pytest.mark.parametrize("case", list(BAD_DESIGNS))
def test_bad_design_exits_2_names_the_field_and_writes_nothing(design_copy, tmp_path, case):
    replace, message = BAD_DESIGNS[case]
    (tmp_path / "narrow.csv").write_text(
        "# geometry: length_mm=13 thickness_mm=2.5 width_mm=21\n"
        "infill_pct,young_modulus_mpa,stiffness_nmm_per_rad,lateral_stiffness_nmm_per_rad,"
        "torsional_stiffness_nmm_per_rad\n10,1,20,300,20\n100,2,46,600,40\n")
    path = design_copy(SIXTH, replace)
    out = tmp_path / "out"
    runner.invoke(app, ["build", str(SIXTH), "--out", str(out), "--quiet"])
    before = snapshot(out)
    result = runner.invoke(app, ["build", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 2
    assert message in result.output
    assert "Traceback" not in result.output
    assert len([line for line in result.output.splitlines() if line.strip()]) == 1
    assert snapshot(out) == before


def test_bad_design_as_a_subprocess_has_no_traceback(design_copy, tmp_path):
    path = design_copy(SIXTH, {"thickness_mm: 2.5": "thickness_mm: -2"})
    done = subprocess.run([sys.executable, "-m", "fabgen", "build", str(path), "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "COLUMNS": "200"})
    assert done.returncode == 2
    assert done.stderr.strip() == "error: module.flexure.thickness_mm: must be > 0, got -2"
    assert not (tmp_path / "out").exists()


def test_missing_design_file_exits_2(tmp_path):
    result = runner.invoke(app, ["solve", str(tmp_path / "nope.yaml")])
    assert result.exit_code == 2 and "file not found" in result.output


def test_readme_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = 'python -m pip install -q -e ".[test]" && python -m pytest -q'
    assert command in readme and command in ci
    assert "python -m pip install -e . && fabgen build templates/soft-sixthfinger.yaml" in readme


def test_version_and_help():
    from fabgen import __version__
    assert runner.invoke(app, ["--version"]).output.strip() == f"fabgen {__version__}"
    help_text = runner.invoke(app, ["--help"]).output
    for command in ("build", "solve", "validate", "report"):
        assert command in help_text

"""No numpy RuntimeWarning reaches the user: not from the sources, and the CLI guarantees it."""

import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import fabgen.pipeline as pipeline
from fabgen.cli import app
from fabgen.errors import DesignError

from conftest import ROOT, TEMPLATES

FINGERTIP = TEMPLATES / "fingertip-first-synergy.yaml"
#: (template, replacements, command, exit code): good and bad designs that once warned or might
RUNS = {
    "template fit": (FINGERTIP, {}, "solve", 0),
    "template build": (TEMPLATES / "soft-sixthfinger.yaml", {}, "build", 0),
    "target beyond reach": (FINGERTIP, {"first-synergy-fingertip.csv": "[[0,189,0],[0.5,400,10],[1,60,40]]"},
                            "solve", 2),
    "far point, paper method": (FINGERTIP, {"design_method: fit": "design_method: paper",
                                            "first-synergy-fingertip.csv": "[[0,189,0],[0.5,0,0],[1,0,0.001]]"},
                                "solve", 2),
    "huge length": (TEMPLATES / "soft-sixthfinger.yaml", {"length_mm: 13": "length_mm: 1.0e+300"},
                    "solve", 2),
    "huge tip force": (FINGERTIP, {"first-synergy-fingertip.csv": "[[0,189,0],[1.0e+300,180,10],[1.0e+308,60,40]]"},
                       "solve", 2),
    # a 0.021 mm flexure (the shortest the TPU plate's tab modifiers take) bent as the target asks
    # has a radius far below h: eq. (10) fails (exit 2)
    "shortest flexure": (TEMPLATES / "soft-sixthfinger.yaml", {"length_mm: 13": "length_mm: 0.021"},
                         "solve", 2),
}


def run(design_copy, tmp_path, case, python_options=()):
    template, replace, command, code = RUNS[case]
    path = design_copy(template, replace)
    args = [command, str(path)] + (["-o", str(tmp_path / "out"), "-q"] if command == "build" else [])
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, *python_options, "-m", "fabgen", *args],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == code, done.stderr
    return done


@pytest.mark.parametrize("case", list(RUNS))
def test_no_source_warns_even_when_warnings_are_errors(design_copy, tmp_path, case):
    done = run(design_copy, tmp_path, case, python_options=("-W", "error::RuntimeWarning"))
    assert "Warning" not in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("case", ["target beyond reach", "huge length", "template fit"])
def test_real_runs_print_no_warning(design_copy, tmp_path, case):
    done = run(design_copy, tmp_path, case)
    assert "Warning" not in done.stderr + done.stdout


def test_the_cli_guarantees_it_when_a_source_would_warn(monkeypatch, tmp_path):
    def overflowing_solve(path):
        np.float64(1e308) * np.float64(10)  # RuntimeWarning: overflow encountered
        raise DesignError("fingers[0]", "refused after an overflow")

    monkeypatch.setattr(pipeline, "solve", overflowing_solve)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = CliRunner().invoke(app, ["solve", str(tmp_path / "x.yaml")])
        np.float64(1e308) * np.float64(10)  # outside the command, the warning is there
    assert result.exit_code == 2 and result.output == "error: fingers[0]: refused after an overflow\n"
    assert [w.category for w in caught] == [RuntimeWarning]

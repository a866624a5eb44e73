"""Shared fixtures: template paths and a helper that writes variants of a design."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import tempfile

from hypothesis import settings
from hypothesis.configuration import set_hypothesis_home_dir

# tests never write into the checkout: hypothesis keeps its example database and its constants
# cache in .hypothesis/ of the working directory unless told otherwise
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="fabgen-hypothesis-"))
settings.register_profile("fabgen", database=None)
settings.load_profile("fabgen")

ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = ROOT / "templates"
SIXTH = TEMPLATES / "soft-sixthfinger.yaml"
SECOND = TEMPLATES / "second-synergy.yaml"
PAPER_FIRST_SYNERGY = (6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1)


def plain_flexures(folder: Path) -> Path:
    """The template with plain flexure plates (no pin holes, no labels) and no fit coupon, in ``folder``.

    For the tests of slicer settings, whose figures assume a flexure is a plain
    plate; tests/test_assembly_print.py slices the parts with their features.
    """
    for csv in TEMPLATES.glob("*.csv"):
        shutil.copy(csv, folder / csv.name)
    path = folder / SIXTH.name
    path.write_text(SIXTH.read_text() + PLAIN_ASSEMBLY)
    return path


PLAIN_ASSEMBLY = "assembly: {pin: {enabled: false}, labels: {enabled: false}, coupon: false}\n"


@pytest.fixture
def design_copy(tmp_path):
    """Copy a template (and its trajectories) into tmp_path, optionally editing its text."""

    def make(template: Path = SIXTH, replace: dict[str, str] | None = None,
             name: str = "design.yaml") -> Path:
        for csv in TEMPLATES.glob("*.csv"):
            shutil.copy(csv, tmp_path / csv.name)
        text = template.read_text()
        for old, new in (replace or {}).items():
            assert old in text, f"{old!r} not in template"
            text = text.replace(old, new)
        path = tmp_path / name
        path.write_text(text)
        return path

    return make

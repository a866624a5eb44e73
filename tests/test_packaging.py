"""The wheel carries the data fabgen reads at run time (a user may install it without a checkout)."""

import shutil
import subprocess
import sys
import zipfile

from conftest import ROOT

#: what a build of the checkout needs; build output, caches and git stay behind
SOURCES = ("pyproject.toml", "README.md", "fabgen", "templates")
LEFT_BEHIND = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build")


def test_wheel_ships_the_material_table_and_the_base_profiles(tmp_path):
    source = tmp_path / "source"
    source.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, source / name, ignore=LEFT_BEHIND)
        else:
            shutil.copy2(ROOT / name, source / name)
    before = sorted(p.name for p in ROOT.iterdir())
    wheels = tmp_path / "wheels"
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                           "--no-build-isolation", "-w", str(wheels), str(source)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in ROOT.iterdir()) == before  # nothing written into the checkout
    (wheel,) = wheels.glob("fabgen-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ("fabgen/materials/data/tpu-table1.csv", "fabgen/profiles/prusaslicer-tpu-flexure.ini",
                 "fabgen/profiles/prusaslicer-abs-link.ini", "fabgen/profiles/orcaslicer-tpu-flexure.json",
                 "fabgen/profiles/orcaslicer-abs-link.json", "fabgen/cli/__init__.py", "fabgen/export/threemf.py",
                 "fabgen/design/__init__.py", "fabgen/design/reading.py", "fabgen/manifest/codec.py",
                 "fabgen/validation/__init__.py", "fabgen/simulation/model.py",
                 "fabgen/export/mjcf.py", "fabgen/sweep/engines.py", "fabgen/design/printer.py",
                 "fabgen/export/data/orca_project_settings.json", "fabgen/profiles/cura-tpu-flexure.def.json",
                 "fabgen/profiles/prusaslicer-multi-material.ini", "fabgen/manifest/records.py",
                 "fabgen/validation/plates.py", "fabgen/pipeline/writing.py", "fabgen/cli/calibrate.py",
                 "fabgen/calibration/fit.py", "fabgen/manifest/coupons.py"):
        assert name in names, name
    for package in sorted(ROOT.glob("fabgen/**/__init__.py")):  # every package, however new
        assert str(package.relative_to(ROOT)) in names, package

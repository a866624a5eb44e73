"""The wheel carries the data fabgen reads at run time (a user may install it without a checkout)."""

import subprocess
import sys
import zipfile

from conftest import ROOT


def test_wheel_ships_the_material_table_and_the_base_profiles(tmp_path):
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                           "--no-build-isolation", "-w", str(tmp_path), str(ROOT)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    (wheel,) = tmp_path.glob("fabgen-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in ("fabgen/materials/data/tpu-table1.csv", "fabgen/profiles/prusaslicer-tpu-flexure.ini",
                 "fabgen/profiles/prusaslicer-abs-link.ini", "fabgen/profiles/orcaslicer-tpu-flexure.json",
                 "fabgen/profiles/orcaslicer-abs-link.json", "fabgen/cli.py", "fabgen/export/threemf.py"):
        assert name in names, name

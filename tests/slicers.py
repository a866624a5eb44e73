"""Test helper: find and run the real slicers (PrusaSlicer 2.5, CuraEngine 4.13) headless.

A missing slicer skips its tests, except under ``CI=true``, where it fails:
``bash .ci/run`` installs both (Debian's ``prusa-slicer`` and ``cura-engine``,
and the definitions of Debian's ``cura`` package unpacked without the GUI).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

from optional import missing

TIMEOUT_S = 600
CURA_DEFINITIONS_ENV = "FABGEN_CURA_DEFINITIONS"
"""Directory holding Cura's ``definitions/`` and ``extruders/`` (``.ci/run`` sets it up)."""
CURA_DEFINITION_DIRS = (Path("/usr/share/cura/resources"), Path("/opt/cura-definitions/usr/share/cura/resources"))


def prusa_slicer() -> str:
    path = shutil.which("prusa-slicer")
    if path is None:
        missing("prusa-slicer not installed (apt-get install --no-install-recommends prusa-slicer); "
                 "the 3MF plates were not sliced")
    return path


def slice_file(model, gcode, *extra: str) -> tuple[str, float]:
    """Slice ``model`` headless with PrusaSlicer into ``gcode``; return the G-code text and the run time (s)."""
    command = [prusa_slicer(), "--export-gcode", "--gcode-label-objects=1", "--dont-arrange", "--loglevel", "1",
               *extra, "--output", str(gcode), str(model)]
    start = time.perf_counter()
    run = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    elapsed = time.perf_counter() - start
    assert run.returncode == 0 and Path(gcode).is_file(), (
        f"{' '.join(command)} failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}")
    return Path(gcode).read_text(), elapsed


def cura_resources() -> Path:
    """Cura's resources folder (with ``definitions/fdmprinter.def.json`` and ``extruders/``)."""
    candidates = [Path(os.environ[CURA_DEFINITIONS_ENV])] if os.environ.get(CURA_DEFINITIONS_ENV) else []
    for folder in candidates + list(CURA_DEFINITION_DIRS):
        if (folder / "definitions" / "fdmprinter.def.json").is_file():
            return folder
    missing(f"Cura's definitions not found (set {CURA_DEFINITIONS_ENV}, or unpack Debian's cura package: "
             "apt-get download cura && dpkg -x cura_*.deb DIR)")


def cura_engine() -> str:
    path = shutil.which("CuraEngine")
    if path is None:
        missing("CuraEngine not installed (apt-get install --no-install-recommends cura-engine)")
    return path


def cura_slice(definition: Path, meshes: list[tuple[Path, dict[str, str]]], gcode: Path,
               extruder: dict[str, str] | None = None) -> str:
    """Slice STL meshes with CuraEngine: ``definition`` (a ``.def.json``), per-mesh settings after each ``-l``."""
    resources = cura_resources()
    command = [cura_engine(), "slice", "-j", str(definition), "-e0"]
    for key, value in (extruder or {}).items():
        command += ["-s", f"{key}={value}"]
    for stl, settings in meshes:
        command += ["-l", str(stl)]
        for key, value in settings.items():
            command += ["-s", f"{key}={value}"]
    command += ["-o", str(gcode)]
    env = {**os.environ, "CURA_ENGINE_SEARCH_PATH": os.pathsep.join(
        [str(resources / "definitions"), str(resources / "extruders"), str(Path(definition).parent)])}
    run = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, check=False, env=env)
    assert run.returncode == 0 and gcode.is_file() and gcode.stat().st_size > 0, (
        f"CuraEngine failed ({run.returncode}):\n{run.stderr[-3000:]}")
    return gcode.read_text()

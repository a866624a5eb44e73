"""Hostile and careless design inputs, each written into a folder, for tests and bench/bench_hostile.py.

Every case must be refused at load: exit 2, one line, no traceback, bounded memory
and time, nothing written. :func:`run` runs ``fabgen build`` on one in a child
process with its address space capped (``resource.setrlimit``) and a hang guard.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEMPLATE = (ROOT / "templates" / "soft-sixthfinger.yaml").read_text()
TRAJECTORY = (ROOT / "templates" / "first-synergy.csv").read_text()
TABLE = (ROOT / "fabgen" / "materials" / "data" / "tpu-table1.csv").read_text()
MEMORY_BYTES = 300 * 1024 * 1024
HANG_SECONDS = 60
BIG_BYTES = 50 * 1024 * 1024

#: "billion laughs": 9 levels of 9 aliases inside the name field, 9^9 strings once expanded
LAUGHS = "fabgen: 1\nname:\n  - &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"  - &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi"))


def _design(folder: Path, replace: dict[str, str] | None = None, text: str = TEMPLATE) -> Path:
    for old, new in (replace or {}).items():
        assert old in text, old
        text = text.replace(old, new)
    (folder / "first-synergy.csv").write_text(TRAJECTORY)
    path = folder / "design.yaml"
    path.write_text(text)
    return path


def _special(folder: Path, kind: str) -> Path:
    """A path that is not a regular file: /dev/zero, a FIFO, a folder, or a 50 MB (sparse) file."""
    if kind == "dev-zero":
        return Path("/dev/zero")
    path = folder / f"special-{kind}"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    else:
        with open(path, "wb") as stream:
            stream.write(b"fabgen: 1\n")
            stream.truncate(BIG_BYTES)
    return path


def _file(folder: Path, name: str, text: str) -> Path:
    (folder / name).write_text(text)
    return folder / name


def _table(folder: Path, text: str) -> Path:
    return _design(folder, {"flexure: tpu-table1": f"flexure: {_file(folder, 'mine.csv', text)}"})


SPECIAL = ("dev-zero", "fifo", "folder", "big")
REFUSAL = {"dev-zero": "a device, not a regular file", "fifo": "a FIFO, not a regular file",
           "folder": "a folder, not a regular file", "big": "52428800 bytes, more than the"}

#: name -> (writes the case into a folder and returns the design path, what the message says)
CASES = {}
for _kind in SPECIAL:
    CASES[f"design is {_kind}"] = (lambda f, k=_kind: _special(f, k), REFUSAL[_kind])
    CASES[f"trajectory is {_kind}"] = (
        lambda f, k=_kind: _design(f, {"first-synergy.csv": str(_special(f, k))}), REFUSAL[_kind])
    CASES[f"material table is {_kind}"] = (
        lambda f, k=_kind: _design(f, {"flexure: tpu-table1": f"flexure: {_special(f, k)}"}),
        REFUSAL[_kind])
CASES.update({
    "billion laughs": (lambda f: _design(f, text=LAUGHS), "design.yaml line 4: YAML aliases (*a) are not allowed"),
    "100k-deep nesting": (lambda f: _design(f, text="fabgen: 1\nname: " + "[" * 100_000 + "]" * 100_000),
                          "nested more than 32 levels deep"),
    "a trillion modules": (lambda f: _design(f, {"modules: 7": "modules: 1000000000000"}),
                           "fingers[0].modules: must be from 1 to 100 modules, got 1000000000000"),
    "1 and 400 zeros": (lambda f: _design(f, {"length_mm: 13": "length_mm: 1" + "0" * 400}),
                        "module.flexure.length_mm: must be from 0.01 to 500 mm, got 1000"),
    "5000 digits": (lambda f: _design(f, {"length_mm: 13": "length_mm: 1" + "0" * 5000}),
                    "a number of 5001 digits, longer than any field takes"),
    "an infinite length": (lambda f: _design(f, {"length_mm: 14": "length_mm: .inf"}),
                           "module.link.length_mm: must be from 0.01 to 500 mm, got inf"),
    "a 260 kB list at the size cap": (
        lambda f: _design(f, text="fabgen: 1\nname: [" + "0," * 130_000 + "0]\n"),
        "name: must be a name of letters, digits, '.', '_' or '-' that starts with a letter or "
        "digit, got a list of 130001"),
    "1001 inline samples": (
        lambda f: _design(f, {"joint_trajectory: first-synergy.csv":
                              "fingertip_trajectory: [" + "[0, 189, 0], " * 1001 + "]"}),
        "fingers[0].target.fingertip_trajectory: inline: more than 1000 samples, got 1001"),
    "a 1 MB trajectory": (
        lambda f: _design(f, {"first-synergy.csv": _file(f, "long.csv", "f_n,q1,q2,q3,q4,q5,q6,q7\n"
                                                         + "0,0,0,0,0,0,0,0\n" * 60_000).name}),
        "fingers[0].target.joint_trajectory: long.csv: more than 1000 samples"),
    "a 200 kB value": (lambda f: _design(f, {"routing: auto": "routing: " + "x" * 200_000}),
                       "got 'xxxxxxxxxx"),
    "a name with a trailing newline": (
        lambda f: _design(f, {"name: soft-sixthfinger": 'name: "soft-sixthfinger\\n"'}),
        "name: must be a name of letters"),
    "a design name longer than a file name": (
        lambda f: _design(f, {"name: soft-sixthfinger": "name: " + "a" * 300}),
        "name: must be at most 64 characters (it names folders and files), got 300"),
    "a finger name longer than a file name": (
        lambda f: _design(f, {"name: sixth": "name: " + "f" * 250}),
        "fingers[0].name: must be at most 64 characters"),
    "fabgen: true": (lambda f: _design(f, {"fabgen: 1": "fabgen: true"}),
                     "fabgen: must be 1 (the design file format version), got true"),
    "a duplicate key": (lambda f: _design(f, {"mapping: pchip": "mapping: pchip\n  mapping: linear"}),
                        "design.yaml line 12: duplicate key mapping (first at line 11)"),
    "table: a short row": (lambda f: _table(f, TABLE.replace("30,1.38,6.0526,427.2,32.1", "30,1.38")),
                           "table 'mine.csv' line 7: expected 5 values"),
    "table: length_mm=e": (lambda f: _table(f, TABLE.replace("length_mm=13", "length_mm=e")),
                           "table 'mine.csv' line 3: geometry length_mm: 'e' is not a number"),
    "table: length_mm=0": (lambda f: _table(f, TABLE.replace("length_mm=13", "length_mm=0")),
                           "line 3: geometry length_mm must be a finite number > 0, got '0'"),
    "table: an unknown geometry key": (
        lambda f: _table(f, TABLE.replace("length_mm=13", "lenght_mm=13")),
        "line 3: geometry: unknown entry 'lenght_mm=13'; expected length_mm=<mm>"),
    "table: an unknown column": (
        lambda f: _table(f, TABLE.replace("young_modulus_mpa,", "young_modulus,")),
        "line 5: header: unknown column 'young_modulus'"),
    "table: NaN values": (lambda f: _table(f, TABLE.replace("6.0526", "nan")),
                          "line 7: stiffness_nmm_per_rad must be a finite number > 0, got 'nan'"),
    "table: negative geometry": (lambda f: _table(f, TABLE.replace("width_mm=21", "width_mm=-21")),
                                 "line 3: geometry width_mm must be a finite number > 0, got '-21'"),
})


def _limit_memory() -> None:  # pragma: no cover (runs in the child)
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))


def run(design: Path, folder: Path) -> subprocess.CompletedProcess:
    """``fabgen build design -o folder/out`` under the memory cap; TimeoutExpired if it hangs."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "fabgen", "build", str(design), "-o",
                           str(folder / "out"), "-q"], capture_output=True, text=True, env=env,
                          cwd=folder, timeout=HANG_SECONDS, preexec_fn=_limit_memory)

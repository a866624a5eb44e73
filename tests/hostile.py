"""Hostile and careless inputs, each written into a folder, for tests and bench/bench_hostile.py.

:data:`CASES`: design inputs. Every one must be refused at load: exit 2, one line,
no traceback, bounded memory and time, nothing written. :func:`run` runs
``fabgen build`` on one in a child process with its address space capped
(``resource.setrlimit``) and a hang guard.

:data:`VALIDATE_CASES`: tampered build folders, made from a good build
(:func:`good_build`). ``fabgen validate`` (:func:`run_validate`, capped the same
way) gives exit 2 and one line for a folder it cannot read, or its FAIL lines
and exit 1; never a traceback, never more memory than the cap (200 MB for the
3MF of 3 x 2 GiB of zeros).
"""

from __future__ import annotations

import io
import json
import os
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
import zlib
from pathlib import Path

import numpy as np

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


def _limited(memory_bytes: int):
    def limit() -> None:  # pragma: no cover (runs in the child)
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    return limit


ENV = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def run(design: Path, folder: Path) -> subprocess.CompletedProcess:
    """``fabgen build design -o folder/out`` under the memory cap; TimeoutExpired if it hangs."""
    return subprocess.run([sys.executable, "-m", "fabgen", "build", str(design), "-o",
                           str(folder / "out"), "-q"], capture_output=True, text=True, env=ENV,
                          cwd=folder, timeout=HANG_SECONDS, preexec_fn=_limited(MEMORY_BYTES))


# ---------------------------------------------------------------- tampered build folders

BOMB_MEMORY_BYTES = 200 * 1024 * 1024  # issue 14: the zip bomb within 200 MB
GIB = 1 << 30
#: zlib.crc32(bytes(2 * GIB)): the CRC of 2 GiB of zeros (3 s to compute, so written out)
CRC_2GIB_ZEROS = 0x4DBDF21C


def good_build(folder: Path, template: str = "soft-sixthfinger") -> Path:
    """A template built into ``folder`` (in this process): the folder every validate case tampers."""
    from fabgen.pipeline import build

    return build(ROOT / "templates" / f"{template}.yaml", folder, report=False).out_dir


def _zeros_deflated(size: int) -> bytes:
    """``size`` zero bytes (a multiple of 1 MiB) as a raw deflate stream, without deflating them all:
    after a full flush each MiB deflates to the same bytes, so the stream is those bytes repeated."""
    mib = bytes(1 << 20)
    deflate = zlib.compressobj(9, zlib.DEFLATED, -15)
    block = deflate.compress(mib) + deflate.flush(zlib.Z_FULL_FLUSH)
    return block * (size >> 20) + deflate.flush()


def _zip(entries: list[tuple[str, bytes, int, int]]) -> bytes:
    """A zip of (name, raw deflate data, CRC-32, declared size) entries, written by hand so that the
    declared sizes and CRCs are whatever the case says."""
    out, central = io.BytesIO(), []
    for name, data, crc, size in entries:
        raw = name.encode()
        central.append(struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 0x21, crc,
                                   len(data), size, len(raw), 0, 0, 0, 0, 0, out.tell()) + raw)
        out.write(struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0x21, crc, len(data), size,
                              len(raw), 0) + raw + data)
    start = out.tell()
    out.write(b"".join(central))
    out.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(entries), len(entries),
                          out.tell() - start, start, 0))
    return out.getvalue()


def _entries(data: bytes) -> list[tuple[str, bytes, int, int]]:
    """A 3MF's entries as :func:`_zip` takes them."""
    source = zipfile.ZipFile(io.BytesIO(data))
    out = []
    for info in source.infolist():
        text = source.read(info)
        deflate = zlib.compressobj(6, zlib.DEFLATED, -15)
        out.append((info.filename, deflate.compress(text) + deflate.flush(), zlib.crc32(text), len(text)))
    return out


def _tampered(folder: Path, good: Path, change) -> Path:
    target = folder / "tampered"
    shutil.copytree(good, target, symlinks=True)
    change(target / "sixth")
    return target


def _zip_bomb(finger: Path) -> None:
    plate = finger / "sixth-tpu.3mf"
    bombs = [(f"Metadata/zeros-{i}.bin", _zeros_deflated(2 * GIB), CRC_2GIB_ZEROS, 2 * GIB) for i in (1, 2, 3)]
    plate.write_bytes(_zip(_entries(plate.read_bytes()) + bombs))


def _config_bomb(finger: Path) -> None:
    """The plate's print config (read for its layer heights) replaced by 2 GiB of zeros."""
    plate = finger / "sixth-tpu.3mf"
    entries = [e if e[0] != "Metadata/Slic3r_PE.config" else
               (e[0], _zeros_deflated(2 * GIB), CRC_2GIB_ZEROS, 2 * GIB) for e in _entries(plate.read_bytes())]
    assert any(e[0] == "Metadata/Slic3r_PE.config" for e in entries)
    plate.write_bytes(_zip(entries))


def _lying_model(finger: Path) -> None:
    """The model entry says 1000 bytes but its stream inflates to 1 GiB of zeros."""
    plate = finger / "sixth-tpu.3mf"
    entries = [e if e[0] != "3D/3dmodel.model" else (e[0], _zeros_deflated(GIB), e[2], 1000)
               for e in _entries(plate.read_bytes())]
    plate.write_bytes(_zip(entries))


def _sparse(path: Path, size: int, start: bytes = b"") -> None:
    path.unlink(missing_ok=True)
    with open(path, "wb") as stream:
        stream.write(start)
        stream.truncate(size)


def _fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


def _link(path: Path, to: str) -> None:
    path.unlink()
    path.symlink_to(to)


def _manifest(finger: Path, edit) -> None:
    path = finger / "manifest.json"
    document = json.loads(path.read_text())
    edit(document)
    path.write_text(json.dumps(document))


def _many_files(finger: Path) -> None:
    crowd = finger / "crowd"
    crowd.mkdir()
    for i in range(20_001):
        (crowd / f"{i}").touch()


def _deep(finger: Path) -> None:
    (finger / "/".join(["d"] * 10)).mkdir(parents=True)


def _outside(folder: Path) -> str:
    secret = folder / "secret.stl"
    secret.write_bytes(b"not yours")
    return str(secret)


#: name -> (makes the folder to validate from (case folder, good build), extra CLI arguments,
#: exit code, what the one line (exit 2) or a FAIL line (exit 1) says, memory cap)
VALIDATE_CASES = {
    "3MF holding 3 x 2 GiB of zeros": (
        lambda f, g: _tampered(f, g, _zip_bomb), (), 1,
        "plate.objects: zip entry Metadata/zeros-1.bin declares 2147483648 bytes, more than the 4194304",
        BOMB_MEMORY_BYTES),
    "3MF triangle index beyond 64 bits": (
        lambda f, g: _tampered(f, g, _huge_index), (), 1,
        "a triangle refers to a vertex index beyond 64 bits", MEMORY_BYTES),
    "3MF whose print config is 2 GiB of zeros": (
        lambda f, g: _tampered(f, g, _config_bomb), (), 1,
        "plate.objects: zip entry Metadata/Slic3r_PE.config declares 2147483648 bytes", BOMB_MEMORY_BYTES),
    "3MF model that inflates past its declared size": (
        lambda f, g: _tampered(f, g, _lying_model), (), 1,
        "plate.objects: zip entry 3D/3dmodel.model", BOMB_MEMORY_BYTES),
    "a 50 MB STL": (
        lambda f, g: _tampered(f, g, lambda d: _sparse(d / "parts" / "flexure-01.stl", BIG_BYTES)), (), 2,
        "sixth/parts/flexure-01.stl has 52428800 bytes, more than the 1048576 validate reads", MEMORY_BYTES),
    "a 50 MB manifest": (
        lambda f, g: _tampered(f, g, lambda d: _sparse(d / "manifest.json", BIG_BYTES, b"{")), (), 2,
        "sixth/manifest.json has 52428800 bytes, more than the 16777216 validate reads", MEMORY_BYTES),
    "a manifest nested 100k deep": (
        lambda f, g: _tampered(f, g, lambda d: (d / "manifest.json").write_text("[" * 100_000)), (), 2,
        "sixth/manifest.json: not a fabgen manifest", MEMORY_BYTES),
    "a part that is a FIFO": (
        lambda f, g: _tampered(f, g, lambda d: _fifo(d / "parts" / "link-02-straight.stl")), (), 2,
        "sixth/parts/link-02-straight.stl: not a regular file", MEMORY_BYTES),
    "a part linked to /dev/zero": (
        lambda f, g: _tampered(f, g, lambda d: _link(d / "parts" / "flexure-02.stl", "/dev/zero")), (), 2,
        "sixth/parts/flexure-02.stl: a symbolic link out of", MEMORY_BYTES),
    "a part linked out of the folder": (
        lambda f, g: _tampered(f, g, lambda d: _link(d / "parts" / "flexure-02.stl", _outside(f))), (), 2,
        "validate does not follow links out of the folder it is given", MEMORY_BYTES),
    "a finger folder linked from elsewhere": (
        lambda f, g: _tampered(f, g, lambda d: (shutil.move(str(d), str(f / "elsewhere")),
                                                d.symlink_to(f / "elsewhere"))), (), 2,
        "no manifest.json found: not a fabgen build output", MEMORY_BYTES),
    "a part at an absolute path": (
        lambda f, g: _tampered(f, g, lambda d: _manifest(d, lambda m: m["parts"][1].update(
            file="/etc/passwd"))), (), 2,
        "sixth/manifest.json: parts[1].file: '/etc/passwd' is not a path inside the finger's folder",
        MEMORY_BYTES),
    "a plate up the tree": (
        lambda f, g: _tampered(f, g, lambda d: _manifest(d, lambda m: m["plates"][0].update(
            file="../../secret.3mf"))), (), 2,
        "sixth/manifest.json: plates[0].file: '../../secret.3mf' is not a path inside", MEMORY_BYTES),
    "20001 files": (lambda f, g: _tampered(f, g, _many_files), (), 2,
                    "more than 20000 files and folders: not a fabgen build output", MEMORY_BYTES),
    "folders 10 deep": (lambda f, g: _tampered(f, g, _deep), (), 2,
                        "folders nested more than 8 deep: not a fabgen build output", MEMORY_BYTES),
    "an unlisted part, --strict": (
        lambda f, g: _tampered(f, g, lambda d: shutil.copy(d / "parts" / "link-03-straight.stl",
                                                           d / "parts" / "link-99-evil.stl")),
        ("--strict",), 1, "FAIL sixth/parts/link-99-evil.stl files.unlisted: its manifest does not list it",
        MEMORY_BYTES),
}


def _dense_stl(size: int) -> bytes:
    """A binary STL of ``size`` bytes at most: as many facets of a fine sphere as fit."""
    count = (size - 84) // 50
    rings = int(np.sqrt(count / 2)) + 2
    theta, phi = np.meshgrid(np.linspace(0, np.pi, rings), np.linspace(0, 2 * np.pi, rings))
    grid = np.stack([7 + 7 * np.sin(theta) * np.cos(phi), 7 * np.sin(theta) * np.sin(phi),
                     7 * np.cos(theta)], axis=-1)
    a, b, c, d = grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]
    corners = np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3),
                              np.stack([a, c, d], -2).reshape(-1, 3, 3)])[:count]
    facets = np.zeros(len(corners), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    facets["v"] = corners
    return b"dense".ljust(80) + struct.pack("<I", len(facets)) + facets.tobytes()


def _dense_parts(finger: Path) -> None:
    data = _dense_stl(1024 * 1024)
    for part in (finger / "parts").glob("*.stl"):
        part.write_bytes(data)


def _big_model(finger: Path) -> None:
    """The TPU plate's model entry grown to its 4 MiB cap with vertices no triangle uses."""
    plate = finger / "sixth-tpu.3mf"
    entries = []
    for name, data, crc, size in _entries(plate.read_bytes()):
        if name == "3D/3dmodel.model":
            text = zlib.decompressobj(-15).decompress(data)
            rows = b"".join(b'     <vertex x="%d.234567" y="%d.2" z="2.345678"/>\n' % (i, i % 97)
                            for i in range(80_000))
            at = text.index(b"</vertices>")
            text = text[:at] + rows[: 4 * 1024 * 1024 - len(text) - 100].rpartition(b"\n")[0] + b"\n" + text[at:]
            deflate = zlib.compressobj(6, zlib.DEFLATED, -15)
            data, crc, size = deflate.compress(text) + deflate.flush(), zlib.crc32(text), len(text)
        entries.append((name, data, crc, size))
    plate.write_bytes(_zip(entries))


def _huge_index(finger: Path) -> None:
    """A triangle of the TPU plate names vertex 10^30 (a whole number, but beyond 64 bits)."""
    plate = finger / "sixth-tpu.3mf"
    entries = []
    for name, data, crc, size in _entries(plate.read_bytes()):
        if name == "3D/3dmodel.model":
            text = zlib.decompressobj(-15).decompress(data).replace(b'v1="0"', b'v1="1' + b"0" * 30 + b'"', 1)
            deflate = zlib.compressobj(6, zlib.DEFLATED, -15)
            data, crc, size = deflate.compress(text) + deflate.flush(), zlib.crc32(text), len(text)
        entries.append((name, data, crc, size))
    plate.write_bytes(_zip(entries))


def _big_manifest(finger: Path) -> None:
    """The manifest grown to its 16 MiB cap: one per-sample list of ~800 000 forces."""
    def grow(document):
        document["prediction"]["force_n"] = [0.123456789 + i * 1e-9 for i in range(780_000)]
    _manifest(finger, grow)


#: inputs at validate's caps: read and checked, not refused, so their time grows with them
#: (not held to the 2 s of a refusal); their memory stays under the 300 MB cap
AT_CAPS = {
    "every part an STL at its 1 MiB cap": (
        lambda f, g: _tampered(f, g, _dense_parts), (), 1, "FAIL sixth/flexure-01 dimensions.bounds",
        MEMORY_BYTES),
    "a plate model entry at its 4 MiB cap": (
        lambda f, g: _tampered(f, g, _big_model), (), 0, "checks, 0 failed", MEMORY_BYTES),
    "a manifest at its 16 MiB cap": (
        lambda f, g: _tampered(f, g, _big_manifest), (), 2,
        "sixth/manifest.json: prediction.target_fingertip_mm: must have 780000 samples", MEMORY_BYTES),
}


#: forks argv[2:], waits, writes the child's own peak RSS (KiB) to the file argv[1], exits as it did
_MEASURE = """import os, sys
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as peak:
    peak.write(str(usage.ru_maxrss))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_validate(folder: Path, arguments=(), memory_bytes: int = MEMORY_BYTES) -> subprocess.CompletedProcess:
    """``fabgen validate folder`` under an address-space cap; TimeoutExpired if it hangs.

    The answer's ``peak_rss_bytes`` is fabgen's own peak resident memory (``wait4``'s
    ``ru_maxrss``): the figure the zip-bomb cases hold under 200 MB. fabgen is forked by a small
    Python process (:data:`_MEASURE`) that reports it, because Linux carries the peak of the
    process that forks over ``exec`` (the test process's, hundreds of MB), and a child of a
    fresh interpreter starts from that interpreter's few MB. The cap itself stays the
    corpus's 300 MB of address space: numpy's OpenBLAS reserves address space it never touches,
    and a 200 MB cap on that makes the answer depend on the loader, not on validate."""
    command = [sys.executable, "-m", "fabgen", "validate", str(folder), *arguments]
    with (tempfile.NamedTemporaryFile("r") as peak, tempfile.TemporaryFile() as out,
          tempfile.TemporaryFile() as err):
        child = subprocess.Popen([sys.executable, "-c", _MEASURE, peak.name, *command], stdout=out,
                                 stderr=err, env=ENV, cwd=folder.parent, start_new_session=True,
                                 preexec_fn=_limited(max(memory_bytes, MEMORY_BYTES)))
        deadline = time.monotonic() + HANG_SECONDS
        while True:
            pid, status, _ = os.wait4(child.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                os.killpg(child.pid, 9)
                os.wait4(child.pid, 0)
                raise subprocess.TimeoutExpired(command, HANG_SECONDS)
            time.sleep(0.02)
        child.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        done = subprocess.CompletedProcess(command, child.returncode, out.read().decode(),
                                           err.read().decode())
        done.peak_rss_bytes = int(peak.read() or 0) * 1024  # Linux reports kibibytes
    return done

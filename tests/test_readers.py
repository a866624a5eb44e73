"""The bounded readers of what validate reads: zip packages (fabgen/export/zipread.py) and STL, binary or ASCII."""

from __future__ import annotations

import io
import struct
import zipfile
import zlib

import numpy as np
import pytest
import trimesh

from fabgen.errors import ExportError
from fabgen.export.stl import read_stl
from fabgen.export.zipread import ZIP_LIMITS, ZipLimits, read_entries

from hostile import _zeros_deflated, _zip


def package(entries: dict[str, bytes], method=zipfile.ZIP_DEFLATED) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data, compress_type=method)
    return buffer.getvalue()


def test_entries_are_read_as_written_and_only_those_asked_for():
    data = package({"a.txt": b"alpha" * 100, "b.txt": b"beta", "c/d.xml": b"<x/>"})
    assert read_entries(data, ("a.txt", "c/d.xml", "missing")) == {"a.txt": b"alpha" * 100,
                                                                   "c/d.xml": b"<x/>"}
    assert read_entries(package({"s": b"stored"}, zipfile.ZIP_STORED), ("s",)) == {"s": b"stored"}


@pytest.mark.parametrize("limits, message", [
    (ZipLimits(entries=2), "zip holds 3 entries, more than the 2 allowed"),
    (ZipLimits(entry_bytes=400), "zip entry a.txt declares 500 bytes, more than the 400 an entry may have"),
    (ZipLimits(total_bytes=503), "zip entries declare more than the 503 bytes a package may hold together"),
    (ZipLimits(ratio=10), "zip entry a.txt inflates"),
])
def test_declared_sizes_and_ratios_are_refused_before_inflating(limits, message):
    data = package({"a.txt": b"alpha" * 100, "b.txt": b"beta", "c": b"c"})
    with pytest.raises(ExportError, match=message):
        read_entries(data, ("b.txt",), limits)  # checked for every entry, not only those read


def test_a_gigabyte_of_zeros_is_refused_unread():
    bomb = _zip([("zeros", _zeros_deflated(1 << 30), 0, 1 << 30)])
    assert len(bomb) < 2 << 20
    with pytest.raises(ExportError, match=r"zip entry zeros declares 1073741824 bytes"):
        read_entries(bomb, ("zeros",))
    assert ZIP_LIMITS.ratio < 1000  # deflated zeros reach about 1030:1


def test_an_entry_inflating_past_its_declared_size_or_crc_is_refused():
    text = b"<model>" + b"x" * 5000 + b"</model>"
    deflate = zlib.compressobj(6, zlib.DEFLATED, -15)
    stream = deflate.compress(text) + deflate.flush()
    short = _zip([("m", stream, zlib.crc32(text), 100)])
    with pytest.raises(ExportError, match=r"zip entry m cannot be inflated \(Bad CRC-32"):
        read_entries(short, ("m",), ZipLimits(ratio=1e9))
    corrupt = bytearray(_zip([("m", stream, zlib.crc32(text), len(text))]))
    corrupt[40] ^= 0xFF
    with pytest.raises(ExportError, match=r"zip entry m cannot be inflated"):
        read_entries(bytes(corrupt), ("m",))


def test_odd_packages_are_one_line_errors():
    with pytest.raises(ExportError, match=r"not a readable zip package"):
        read_entries(b"PK\x03\x04 not really", ("m",))
    twice = _zip([("m", b"\x03\x00", 0, 0), ("m", b"\x03\x00", 0, 0)])
    with pytest.raises(ExportError, match=r"zip holds two entries named m"):
        read_entries(twice, ("m",))
    data = bytearray(package({"m": b"data"}))
    central = data.rindex(b"PK\x01\x02")
    data[central + 8] |= 0x1  # the encrypted flag
    with pytest.raises(ExportError, match=r"zip entry m is encrypted"):
        read_entries(bytes(data), ("m",))
    bzip = package({"m": b"data"}, zipfile.ZIP_BZIP2)
    with pytest.raises(ExportError, match=r"uses compression method 12; only stored and deflated"):
        read_entries(bzip, ("m",))


# ---------------------------------------------------------------- STL

@pytest.fixture(scope="module")
def sphere():
    return trimesh.creation.icosphere(subdivisions=2, radius=3.0)


def test_an_ascii_stl_reads_as_its_binary_twin(sphere):
    ascii_data = trimesh.exchange.stl.export_stl_ascii(sphere).encode()
    binary = trimesh.exchange.stl.export_stl(sphere)
    va, fa = read_stl(ascii_data)
    vb, fb = read_stl(binary)
    assert fa.shape == fb.shape == sphere.faces.shape
    assert np.allclose(va[fa], vb[fb], atol=1e-6)  # the same triangles, corner by corner


def test_a_binary_stl_whose_header_says_solid_is_binary(sphere):
    binary = bytearray(trimesh.exchange.stl.export_stl(sphere))
    binary[:5] = b"solid"
    assert read_stl(bytes(binary))[1].shape == sphere.faces.shape


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("vertex", "vertx", 1), r"ASCII STL line 4: expected 'vertex' and 3 numbers"),
    (lambda t: t.replace("outer loop", "outer", 1), r"ASCII STL line 3: expected 'outer loop'"),
    (lambda t: t[: t.rindex("endsolid")], r"ASCII STL ends without 'endsolid'"),
    (lambda t: t[: t.index("endloop")], r"ASCII STL ends inside a facet"),
    (lambda t: "solid x\nendsolid x\n", r"not a usable STL: it has no facets"),
    (lambda t: t.replace("vertex ", "vertex 1 ", 1), r"ASCII STL line 4: expected 'vertex' and 3 numbers"),
])
def test_a_damaged_ascii_stl_names_its_line(sphere, edit, message):
    text = trimesh.exchange.stl.export_stl_ascii(sphere)
    with pytest.raises(ExportError, match=message):
        read_stl(edit(text).encode())


def test_neither_binary_nor_ascii_is_one_line(sphere):
    with pytest.raises(ExportError, match=r"not a binary STL \(10 bytes\) nor an ASCII one"):
        read_stl(b"0123456789")
    nan = bytearray(trimesh.exchange.stl.export_stl(sphere))
    nan[84 + 12: 84 + 16] = struct.pack("<f", float("nan"))
    with pytest.raises(ExportError, match=r"facet 1 has a coordinate that is not a finite number"):
        read_stl(bytes(nan))

"""The 3MF reader's lifted mesh blocks read exactly as ElementTree reads them, element by element.

The independent fact is the slow reader itself: every package here is read
both ways (with :func:`~fabgen.export.threemf_mesh.lift_meshes` and with it
turned off) and the objects must be equal, array for array and setting for
setting, or fail with the same message.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest
from conftest import SIXTH

from fabgen.errors import ExportError
from fabgen.export import threemf_mesh, threemf_read
from fabgen.export.memo import SizedMemo
from fabgen.export.threemf import MODEL_PATH
from fabgen.export.threemf_mesh import lift_meshes
from fabgen.pipeline import build


def _cube(size: float = 10.0):
    v = np.array([[x, y, z] for x in (0, size) for y in (0, size) for z in (0, size)], dtype=float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def _package(model: bytes) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("[Content_Types].xml", "<Types/>")
        archive.writestr(MODEL_PATH, model)
    return buffer.getvalue()


def _model(vertices_block: str, triangles_block: str, extra: str = "") -> bytes:
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<model unit="millimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">'
            f'{extra}<resources><object id="1" type="model"><mesh><vertices>{vertices_block}</vertices>'
            f'<triangles>{triangles_block}</triangles></mesh></object></resources>'
            '<build><item objectid="1"/></build></model>').encode()


def _cube_blocks(vertex: str = '<vertex x="{}" y="{}" z="{}"/>', triangle: str = '<triangle v1="{}" v2="{}" v3="{}"/>'):
    v, f = _cube()
    return ("\n".join(vertex.format(*(repr(float(c)) for c in row)) for row in v),
            "\n".join(triangle.format(*row) for row in f))


def _both(data: bytes, monkeypatch):
    """The objects (or the error) read with lifting, then element by element."""
    def read():
        try:
            return threemf_read.read_3mf(data)
        except ExportError as error:
            return str(error)

    fast = read()
    with monkeypatch.context() as patch:
        patch.setattr(threemf_mesh, "lift_meshes", lambda model: (model, []))
        slow = read()
    return fast, slow


def _assert_same(fast, slow):
    if isinstance(slow, str):
        assert fast == slow
        return
    assert len(fast) == len(slow) > 0
    for a, b in zip(fast, slow):
        assert a.name == b.name and a.settings == b.settings and a.infill == b.infill
        for x, y in ((a.vertices_mm, b.vertices_mm), (a.faces, b.faces), (a.transform, b.transform)):
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y)
        assert len(a.modifiers) == len(b.modifiers)
        for p, q in zip(a.modifiers, b.modifiers):
            assert p.name == q.name and p.settings == q.settings
            assert np.array_equal(p.vertices_mm, q.vertices_mm) and np.array_equal(p.faces, q.faces)


@pytest.fixture(scope="module")
def template_plates(tmp_path_factory):
    folder = build(SIXTH, tmp_path_factory.mktemp("lifted")).out_dir / "sixth"
    return {path.name: path.read_bytes() for path in sorted(folder.glob("*.3mf"))}


def test_fabgens_own_plates_are_lifted_whole_and_read_as_element_by_element(template_plates, monkeypatch):
    assert {name.endswith("-orca.3mf") for name in template_plates} == {True, False}  # both layouts
    for name, data in template_plates.items():
        model = zipfile.ZipFile(io.BytesIO(data)).read(MODEL_PATH)
        skeleton, blocks = lift_meshes(model)
        assert len(blocks) >= 2 and b"<vertex " not in skeleton and b"<triangle " not in skeleton, name
        fast, slow = _both(data, monkeypatch)
        _assert_same(fast, slow)
        assert any(o.modifiers for o in fast) == ("tpu" in name or "multi" in name), name


@pytest.mark.parametrize("vertex, triangle, lifted", [
    ('<vertex x="{}" y="{}" z="{}"/>', '<triangle v1="{}" v2="{}" v3="{}"/>', 2),
    ("<vertex x='{}' y='{}' z='{}'/>", '<triangle v1="{}" v2="{}" v3="{}"/>', 1),  # quotes of another kind
    ('<vertex z="{2}" y="{1}" x="{0}"/>', '<triangle v1="{}" v2="{}" v3="{}" pid="1"/>', 0),  # order, extra
    ('<vertex x="{}" y="{}" z="{}" ></vertex>', '<triangle\tv1="{}"\r\nv2="{}" v3="{}" />', 1),  # end tag
    ('<!-- a -->\n<vertex x="{}" y="{}" z="{}"/>', '<triangle v1="{}" v2="{}" v3="{}"/><!---->', 0),
    ('<vertex x=" {}" y="{}" z="{}"/>', '<triangle v1="+{}" v2="{}" v3="{}"/>', 0),  # not plain numbers
])
def test_a_block_in_any_other_form_stays_and_reads_the_same(vertex, triangle, lifted, monkeypatch):
    data = _model(*_cube_blocks(vertex, triangle))
    assert len(lift_meshes(data)[1]) == lifted
    _assert_same(*_both(_package(data), monkeypatch))


@pytest.mark.parametrize("change", [
    lambda m: m.replace(b'x="10.0"', b'x="1e999"', 1),  # overflows to infinity
    lambda m: m.replace(b'v1="4"', b'v1="99999999999999999999999"', 1),  # beyond 64 bits
    lambda m: m.replace(b'v1="4"', b'v1="12"', 1),  # a vertex that is not there
    lambda m: m.replace(b"</mesh>", b"</mseh>", 1),  # does not parse: the error names the file's own line
    lambda m: m.replace(b"<resources>", b"<resources><![CDATA[<vertices></vertices>]]>", 1),
    lambda m: m.replace(b"<resources>", b'<resources fabgen-block="0">', 1),  # the mark itself
    lambda m: m.replace(b'encoding="UTF-8"', b'encoding="ISO-8859-1"', 1),
])
def test_bad_or_unusual_models_fail_or_read_as_element_by_element(change, monkeypatch):
    data = change(_model(*_cube_blocks()))
    fast, slow = _both(_package(data), monkeypatch)
    _assert_same(fast, slow)


def test_the_error_of_a_model_that_does_not_parse_gives_its_own_line_and_column(monkeypatch):
    lines = _model(*_cube_blocks()).replace(b"</mesh>", b"</mseh>", 1)
    fast, _ = _both(_package(lines), monkeypatch)
    line = next(i for i, text in enumerate(lines.split(b"\n"), 1) if b"</mseh>" in text)
    assert isinstance(fast, str) and f"line {line}," in fast


def test_a_block_seen_before_is_converted_once_and_the_cache_is_bounded(monkeypatch):
    calls = []
    convert = threemf_mesh._convert
    monkeypatch.setattr(threemf_mesh, "_convert", lambda kind, body: calls.append(kind) or convert(kind, body))
    monkeypatch.setattr(threemf_mesh, "_cache", SizedMemo(threemf_mesh.CACHE_BYTES, lambda key, array: len(key)))
    data = _model(*_cube_blocks())
    first, second = lift_meshes(data)[1], lift_meshes(data)[1]
    assert len(calls) == 2 and all(a is b for a, b in zip(first, second))
    assert not first[0].flags.writeable  # shared: nobody may change it in place
    threemf_mesh._cache.limit = 4 * len(data)
    for scale in range(2, 40):
        lift_meshes(_model(*_cube_blocks()).replace(b'"10.0"', f'"{scale}.0"'.encode()))
    kept = threemf_mesh._cache.entries
    assert threemf_mesh._cache.held == sum(map(len, kept)) <= threemf_mesh._cache.limit
    assert 0 < len(kept) < 2 * 38

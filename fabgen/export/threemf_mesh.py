"""The mesh blocks of a 3MF model, read without building an element per vertex.

``fabgen validate`` reads every plate a build writes: six packages, 88 mesh
blocks, 2.8 MB of ``<vertex>`` and ``<triangle>`` elements for the template,
of which only 24 blocks differ (each part sits on its material's plate, on the
multi-material plate and in both layouts). ElementTree made an element for each
of them: 43 ms for the 1.6 MB multi-material model (measured), most of validate's reading.

:func:`lift_meshes` takes each ``<vertices>…</vertices>`` and
``<triangles>…</triangles>`` block whose whole content is in the strict form
fabgen writes (each element alone, its attributes in order, each a plain
decimal number in double quotes) and puts an empty element with a block number
in its place; the rest of the document goes to ElementTree unchanged. A block
in any other form stays where it is and is read element by element as before,
so the document means what it meant. The numbers in a block are converted in
one pass, and a block seen before in this process (by its exact bytes) is not
converted again. A block whose numbers do not convert to finite floats or to
64-bit indices is left in place too, so the element-by-element reader names the
bad attribute.

A package whose model holds the block marker itself, a CDATA section (whose
text could look like a block) or a declared encoding other than UTF-8 is read
entirely element by element.
"""

from __future__ import annotations

import re

import numpy as np

from fabgen.export.memo import SizedMemo

#: the attribute that marks a lifted block; a model that holds it is not lifted
MARK = "fabgen-block"

_SPACE = rb"[ \t\r\n]"
_NUMBER = rb'"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"'
_INDEX = rb'"[0-9]+"'
_OPEN = re.compile(rb"<(vertices|triangles)>")
_CONTENT = {
    b"vertices": re.compile(rb"(?:%s*<vertex%s+x=%s%s+y=%s%s+z=%s%s*/>)*%s*" % (
        _SPACE, _SPACE, _NUMBER, _SPACE, _NUMBER, _SPACE, _NUMBER, _SPACE, _SPACE)),
    b"triangles": re.compile(rb"(?:%s*<triangle%s+v1=%s%s+v2=%s%s+v3=%s%s*/>)*%s*" % (
        _SPACE, _SPACE, _INDEX, _SPACE, _INDEX, _SPACE, _INDEX, _SPACE, _SPACE)),
}
_UTF8 = re.compile(rb'<\?xml[^>]*encoding=["\']utf-8["\']', re.I)

#: blocks kept by their bytes: at most this many bytes of blocks, each at most a quarter of it
CACHE_BYTES = 32 << 20
_cache: SizedMemo[np.ndarray] = SizedMemo(CACHE_BYTES, lambda key, array: len(key))


def _convert(kind: bytes, body: bytes) -> np.ndarray | None:
    """A block's numbers as an (N, 3) array, or None when they are not all finite / 64-bit."""
    if not _CONTENT[kind].fullmatch(body):
        return None
    texts = body.split(b'"')[1::2]
    try:
        if kind == b"vertices":
            array = np.array(list(map(float, texts)), dtype=np.float64)
            if not np.all(np.isfinite(array)):
                return None
        else:
            array = np.array(list(map(int, texts)), dtype=np.int64)
    except OverflowError:
        return None
    array = array.reshape(-1, 3)
    array.flags.writeable = False  # shared between the reads of one process
    return array


def _block(kind: bytes, body: bytes) -> np.ndarray | None:
    return _cache.get(kind + b":" + body, lambda: _convert(kind, body))


def lift_meshes(data: bytes) -> tuple[bytes, list[np.ndarray]]:
    """The model with its strict mesh blocks replaced by numbered marks, and those blocks' arrays."""
    if MARK.encode() in data or b"<![CDATA[" in data:
        return data, []
    if b"encoding" in data[:200] and not _UTF8.match(data):
        return data, []
    blocks: list[np.ndarray] = []
    out, done = [], 0
    for match in _OPEN.finditer(data):  # each block ends at the first closing tag after it
        if match.start() < done:
            continue
        kind = match.group(1)
        end = data.find(b"</%s>" % kind, match.end())
        if end < 0:
            break
        array = _block(kind, data[match.end():end])
        if array is not None:
            out += [data[done:match.start()], b'<%s %s="%d"/>' % (kind, MARK.encode(), len(blocks))]
            blocks.append(array)
            done = end + len(kind) + 3
    return b"".join(out + [data[done:]]), blocks

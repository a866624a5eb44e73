"""A plate's thumbnail: a top view of its parts as a PNG, written with numpy and zlib.

PrusaSlicer shows ``Metadata/thumbnail.png`` of a 3MF in its file dialogs;
Orca and Bambu Studio show ``Metadata/plate_N.png`` on the plate. Written by
hand rather than with matplotlib or Pillow: matplotlib's import costs about
0.6 s on every build (measured for the report) and Pillow is not a
dependency; a top view needs only a z-buffer over the upward-facing
triangles. The PNG is 8-bit RGBA, filter 0, deflate level 9, no time or text
chunks, so equal plates give equal bytes.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from fabgen.export.plate import PlateItem

BACKGROUND = (236, 236, 236, 255)
BED = (205, 205, 205, 255)
COLOURS = {"TPU": np.array([231, 120, 40]), "ABS": np.array([90, 110, 130])}
"""Flexures (an object with its own infill) orange, links slate."""


def png_bytes(rgba: np.ndarray) -> bytes:
    """An (H, W, 4) uint8 image as PNG bytes (8-bit RGBA, no filtering)."""
    image = np.ascontiguousarray(rgba, dtype=np.uint8)
    height, width = image.shape[:2]
    raw = b"".join(b"\x00" + image[row].tobytes() for row in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


BATCH_PIXELS = 1 << 18
"""At most this many candidate pixels (triangles x span²) are tested in one numpy pass."""


def _batches(chosen: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, int, int]]:
    """Triangles in batches of one box each: their extent in columns and rows, each rounded up to a power of two.

    One numpy pass per batch, over every part of the plate, rather than one
    per part and triangle: one pass per larger triangle of a part made the ABS
    plate's view 28 ms (measured), and square boxes test four times the pixels
    of these (a link's faces are long thin triangles). A box wider than a
    triangle needs only adds pixels outside it, which are dropped.
    """
    if len(chosen) == 0:
        return []
    spans = 1 << np.ceil(np.log2(hi[chosen] - lo[chosen] + 1)).astype(int)  # (n, 2): columns, rows
    batches = []
    keys = spans[:, 0] * (1 << 32) + spans[:, 1]  # one whole number per box: unique over rows sorts records
    for key in np.unique(keys, return_index=True)[0]:
        span_x, span_y = int(key) >> 32, int(key) & 0xFFFFFFFF
        members = chosen[keys == key]
        step = max(1, BATCH_PIXELS // int(span_x * span_y))
        batches += [(members[i:i + step], int(span_x), int(span_y)) for i in range(0, len(members), step)]
    return batches


def _rasterise(depth: np.ndarray, owner: np.ndarray, corners: np.ndarray, index: np.ndarray) -> None:
    """Write the upward-facing triangles (image column, row and z) into the z-buffer, each as its ``index``."""
    size = depth.shape[0]
    x, y, z = corners[:, :, 0], corners[:, :, 1], corners[:, :, 2]
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    upward = area < -1e-12  # rows grow downwards, so an upward face is clockwise here
    lo = np.floor(np.stack([x.min(axis=1), y.min(axis=1)], axis=1)).astype(int)
    hi = np.ceil(np.stack([x.max(axis=1), y.max(axis=1)], axis=1)).astype(int)
    for chosen, span_x, span_y in _batches(np.flatnonzero(upward), lo, hi):
        px = lo[chosen, 0, None, None] + np.arange(span_x)[None, None, :] + 0.5  # (n, 1, span_x): columns
        py = lo[chosen, 1, None, None] + np.arange(span_y)[None, :, None] + 0.5  # (n, span_y, 1): rows
        cx, cy, cz, a = x[chosen, :, None, None], y[chosen, :, None, None], z[chosen, :, None, None], area[chosen]
        w0 = ((cx[:, 1] - px) * (cy[:, 2] - py) - (cx[:, 2] - px) * (cy[:, 1] - py)) / a[:, None, None]
        w1 = ((cx[:, 2] - px) * (cy[:, 0] - py) - (cx[:, 0] - px) * (cy[:, 2] - py)) / a[:, None, None]
        w2 = 1.0 - w0 - w1
        col = np.broadcast_to(px - 0.5, w0.shape).astype(int)
        row = np.broadcast_to(py - 0.5, w0.shape).astype(int)
        inside = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9) & (col >= 0) & (col < size) & (row >= 0) & (row < size)
        inside &= (col <= hi[chosen, 0, None, None]) & (row <= hi[chosen, 1, None, None])
        height = w0 * cz[:, 0] + w1 * cz[:, 1] + w2 * cz[:, 2]
        which = np.broadcast_to(index[chosen][:, None, None], w0.shape)
        r, c, h, k = row[inside], col[inside], height[inside], which[inside]
        order = np.argsort(h, kind="stable")  # the highest last, so it wins the assignment
        r, c, h, k = r[order], c[order], h[order], k[order]
        nearer = h > depth[r, c]
        depth[r[nearer], c[nearer]] = h[nearer]
        owner[r[nearer], c[nearer]] = k[nearer]


RENDER_SIZE = 256
"""Pixels of the one top view each plate is rendered at; smaller thumbnails are averaged down from it."""


def plate_thumbnail(items: Sequence[PlateItem], bed_mm: tuple[float, float] = (200.0, 200.0), size: int = 256) -> bytes:
    """A ``size`` × ``size`` top view of the plate: the bed, and each part shaded by its height.

    The bed fills the image (y up, as seen from above the printer); a pixel's
    colour is its part's (flexure or link) scaled from 55 % at the bed to
    100 % at the tallest part. ``size`` must divide :data:`RENDER_SIZE`: the
    plate is rendered once (cached for the plate's items) and averaged down.
    """
    if size <= 0 or RENDER_SIZE % size:
        raise ValueError(f"thumbnail size {size} must divide {RENDER_SIZE}")
    image = _render(tuple(items), (float(bed_mm[0]), float(bed_mm[1])))
    step = RENDER_SIZE // size
    if step == 1:
        return png_bytes(image)
    total = image.reshape(size, step, size, step, 4).sum(axis=(1, 3), dtype=np.int64)
    count = step * step  # the mean rounded half to even, as np.round does, in integers
    whole, rest = np.divmod(total, count)
    up = (2 * rest > count) | ((2 * rest == count) & (whole % 2 == 1))
    return png_bytes((whole + up).astype(np.uint8))


@lru_cache(maxsize=4)
def _render(items: tuple[PlateItem, ...], bed_mm: tuple[float, float]) -> np.ndarray:
    size = RENDER_SIZE
    bed = np.asarray(bed_mm, dtype=float)
    scale = (size - 1) / float(bed.max())
    depth = np.full((size, size), -np.inf)
    owner = np.full((size, size), -1, dtype=np.int64)
    corners, index = [], []
    for number, item in enumerate(items):
        placed = item.placed_vertices_mm()
        pixels = np.column_stack([placed[:, 0] * scale, (bed[1] - placed[:, 1]) * scale, placed[:, 2]])
        corners.append(pixels[np.asarray(item.faces)])
        index.append(np.full(len(item.faces), number, dtype=np.int64))
    if corners:
        _rasterise(depth, owner, np.concatenate(corners), np.concatenate(index))
    image = np.empty((size, size, 4), dtype=np.uint8)
    image[:] = BACKGROUND
    ys, xs = np.mgrid[0:size, 0:size]
    on_bed = (xs <= bed[0] * scale) & (ys <= bed[1] * scale)
    image[on_bed] = BED
    covered = owner >= 0
    if covered.any():
        top = max(float(depth[covered].max()), 1e-9)
        shade = 0.55 + 0.45 * np.clip(depth / top, 0.0, 1.0)
        colours = np.array([COLOURS["TPU" if item.settings.infill_pct is not None and item.settings.walls == 1
                                    else "ABS"] for item in items])
        rgb = colours[owner[covered]] * shade[covered][:, None]
        image[covered, :3] = np.clip(np.round(rgb), 0, 255).astype(np.uint8)
        image[covered, 3] = 255
    image.setflags(write=False)
    return image

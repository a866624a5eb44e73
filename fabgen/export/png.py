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


BATCH_PX = 16
"""Triangles whose bounding box fits this many pixels are rasterised together, one numpy pass for all."""


def _rasterise(depth: np.ndarray, owner: np.ndarray, corners: np.ndarray, index: int) -> None:
    """Write the upward-facing triangles (image column, row and z) into the z-buffer."""
    size = depth.shape[0]
    x, y, z = corners[:, :, 0], corners[:, :, 1], corners[:, :, 2]
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    upward = area < -1e-12  # rows grow downwards, so an upward face is clockwise here
    lo = np.floor(np.stack([x.min(axis=1), y.min(axis=1)], axis=1)).astype(int)
    hi = np.ceil(np.stack([x.max(axis=1), y.max(axis=1)], axis=1)).astype(int)
    small = upward & np.all(hi - lo < BATCH_PX, axis=1)
    for chosen, extent in ((np.flatnonzero(small), BATCH_PX), *(([i], None) for i in np.flatnonzero(upward & ~small))):
        if len(chosen) == 0:
            continue
        chosen = np.asarray(chosen)
        span = extent or int(np.max(hi[chosen] - lo[chosen])) + 1
        offsets = np.arange(span)
        px = lo[chosen, 0, None, None] + offsets[None, None, :] + 0.5  # (n, 1, span): columns
        py = lo[chosen, 1, None, None] + offsets[None, :, None] + 0.5  # (n, span, 1): rows
        cx, cy, cz, a = x[chosen, :, None, None], y[chosen, :, None, None], z[chosen, :, None, None], area[chosen]
        w0 = ((cx[:, 1] - px) * (cy[:, 2] - py) - (cx[:, 2] - px) * (cy[:, 1] - py)) / a[:, None, None]
        w1 = ((cx[:, 2] - px) * (cy[:, 0] - py) - (cx[:, 0] - px) * (cy[:, 2] - py)) / a[:, None, None]
        w2 = 1.0 - w0 - w1
        col = np.broadcast_to(px - 0.5, w0.shape).astype(int)
        row = np.broadcast_to(py - 0.5, w0.shape).astype(int)
        inside = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9) & (col >= 0) & (col < size) & (row >= 0) & (row < size)
        inside &= (col <= hi[chosen, 0, None, None]) & (row <= hi[chosen, 1, None, None])
        height = w0 * cz[:, 0] + w1 * cz[:, 1] + w2 * cz[:, 2]
        r, c, h = row[inside], col[inside], height[inside]
        order = np.argsort(h, kind="stable")  # the highest last, so it wins the assignment
        r, c, h = r[order], c[order], h[order]
        nearer = h > depth[r, c]
        depth[r[nearer], c[nearer]] = h[nearer]
        owner[r[nearer], c[nearer]] = index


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
    small = image.reshape(size, step, size, step, 4).astype(np.float64).mean(axis=(1, 3))
    return png_bytes(np.round(small).astype(np.uint8))


@lru_cache(maxsize=4)
def _render(items: tuple[PlateItem, ...], bed_mm: tuple[float, float]) -> np.ndarray:
    size = RENDER_SIZE
    bed = np.asarray(bed_mm, dtype=float)
    scale = (size - 1) / float(bed.max())
    depth = np.full((size, size), -np.inf)
    owner = np.full((size, size), -1, dtype=np.int64)
    for index, item in enumerate(items):
        placed = item.placed_vertices_mm()
        pixels = np.column_stack([placed[:, 0] * scale, (bed[1] - placed[:, 1]) * scale, placed[:, 2]])
        _rasterise(depth, owner, pixels[np.asarray(item.faces)], index)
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

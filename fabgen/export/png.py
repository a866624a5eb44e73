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


def _rasterise(depth: np.ndarray, owner: np.ndarray, corners: np.ndarray, index: int) -> None:
    """Write the upward-facing triangles (image column, row and z) into the z-buffer."""
    size = depth.shape[0]
    for (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) in corners:
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area >= -1e-12:  # rows grow downwards, so an upward face is clockwise here
            continue
        lo_x, hi_x = max(int(np.floor(min(x0, x1, x2))), 0), min(int(np.ceil(max(x0, x1, x2))), size - 1)
        lo_y, hi_y = max(int(np.floor(min(y0, y1, y2))), 0), min(int(np.ceil(max(y0, y1, y2))), size - 1)
        if lo_x > hi_x or lo_y > hi_y:
            continue
        px, py = np.meshgrid(np.arange(lo_x, hi_x + 1) + 0.5, np.arange(lo_y, hi_y + 1) + 0.5)
        w0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) / area
        w1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) / area
        w2 = 1.0 - w0 - w1
        inside = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
        z = w0 * z0 + w1 * z1 + w2 * z2
        window = depth[lo_y:hi_y + 1, lo_x:hi_x + 1]
        nearer = inside & (z > window)
        window[nearer] = z[nearer]
        owner[lo_y:hi_y + 1, lo_x:hi_x + 1][nearer] = index


def plate_thumbnail(items: Sequence[PlateItem], bed_mm: tuple[float, float] = (200.0, 200.0), size: int = 256) -> bytes:
    """A ``size`` × ``size`` top view of the plate: the bed, and each part shaded by its height.

    The bed fills the image (y up, as seen from above the printer); a pixel's
    colour is its part's (flexure or link) scaled from 55 % at the bed to
    100 % at the tallest part.
    """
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
    return png_bytes(image)

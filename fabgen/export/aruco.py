"""ArUco markers of OpenCV's ``DICT_4X4_50`` as cells and as SVG, without OpenCV.

The instruction sheet prints the markers the photo route reads; making the
sheet must not need the optional ``opencv`` extra, so the dictionary's 50 codes
are written here. Each is the marker's 4 × 4 inner bits, row by row from the
top left, most significant bit first, 1 = white; a marker is those bits inside
a one-cell black border (6 × 6 cells). The codes were read from OpenCV
(``cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)``), and a test
compares every one with OpenCV's own ``generateImageMarker``.
"""

from __future__ import annotations

import numpy as np

DICTIONARY = "DICT_4X4_50"
CODES = (
    0xB532, 0x0F9A, 0x332D, 0x9946, 0x549E, 0x79CD, 0x9E2E, 0xC4F2, 0xFEDA, 0xCF56,
    0xF991, 0x11A7, 0x0EB7, 0x2A0F, 0x24B1, 0x263E, 0x4665, 0x6600, 0x6C5E, 0x76AF,
    0x868B, 0xB02B, 0xCCD5, 0xDD82, 0xFE47, 0x9471, 0xACE4, 0xA554, 0x2123, 0x346F,
    0x4415, 0x57B2, 0x9ECF, 0xF0CB, 0x08AE, 0x0929, 0x1875, 0x04FF, 0x0DF6, 0x1C5A,
    0x1718, 0x2A28, 0x328C, 0x38B2, 0x24E8, 0x2EEB, 0x2D3F, 0x4B64, 0x502E, 0x5013,
)
CELLS = 6
"""Cells across a marker, its black border included."""
QUIET_CELLS = 1
"""White cells around a marker on the sheet (the detector needs a white margin)."""


def marker_cells(marker_id: int) -> np.ndarray:
    """The 6 × 6 cells of marker ``marker_id`` (uint8, 1 = white, 0 = black)."""
    if not 0 <= marker_id < len(CODES):
        raise ValueError(f"marker id {marker_id} is not in {DICTIONARY} (0-{len(CODES) - 1})")
    code = CODES[marker_id]
    bits = np.array([(code >> (15 - i)) & 1 for i in range(16)], dtype=np.uint8).reshape(4, 4)
    cells = np.zeros((CELLS, CELLS), dtype=np.uint8)
    cells[1:5, 1:5] = bits
    return cells


def marker_svg(marker_id: int, marker_mm: float) -> str:
    """An SVG of the marker, ``marker_mm`` across its black square, with its white quiet zone.

    Sized in millimetres, so that a sheet printed at 100 % scale gives markers
    of the stated size.
    """
    cells = marker_cells(marker_id)
    side = CELLS + 2 * QUIET_CELLS
    size = marker_mm * side / CELLS
    rects = "".join(f'<rect x="{c + QUIET_CELLS}" y="{r + QUIET_CELLS}" width="1" height="1"/>'
                    for r in range(CELLS) for c in range(CELLS) if not cells[r, c])
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{size:g}mm" height="{size:g}mm" '
            f'viewBox="0 0 {side} {side}" shape-rendering="crispEdges">'
            f'<rect width="{side}" height="{side}" fill="#fff" stroke="#bbb" stroke-width="0.02"/>'
            f'<g fill="#000">{rects}</g></svg>')

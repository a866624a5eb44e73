"""Mesh helpers shared by the tests (no rtree needed)."""

from __future__ import annotations

import numpy as np


def winding_number(vertices: np.ndarray, faces: np.ndarray, point) -> float:
    """Generalised winding number of a closed mesh around a point (1 inside, 0 outside)."""
    a, b, c = (np.asarray(vertices)[np.asarray(faces)[:, i]] - np.asarray(point) for i in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la \
        + np.einsum("ij,ij->i", c, a) * lb
    return float(np.sum(2 * np.arctan2(det, den)) / (4 * np.pi))


def is_solid(vertices: np.ndarray, faces: np.ndarray, point) -> bool:
    """Is ``point`` inside the closed mesh (asserting it is not on the surface)?"""
    w = winding_number(vertices, faces, point)
    assert abs(w - round(w)) < 1e-6, f"point {point} lies on the surface"
    return round(w) == 1

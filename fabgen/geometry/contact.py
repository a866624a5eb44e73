"""When two neighbouring links first touch as their joint bends: 2-D hulls and a separating axis.

The links move in the bending plane (x along the finger, y the bending
direction) and both span z = 0, so two links overlap in 3-D exactly when
their outlines projected on the x-y plane overlap. The first contact of their
outer shapes is found on the convex hulls of those outlines: a hull contains
every point of its link, so the hulls touch no later than the links do, and
for the box-shaped links fabgen builds they touch at the same angle.

Two convex polygons are disjoint exactly when some edge normal of one of them
separates them (separating axis theorem). A test costs a few dozen vector
operations, so the touch angle is bracketed on a grid and refined by bisection
with no mesh boolean at all; the caller confirms the contact with one boolean
of the real meshes at the angle found (:func:`fabgen.geometry.measure.overlap_volume_mm3`).
Measured on the template: the bisection with manifold3d booleans it replaces
took 161 boolean evaluations and 0.16 s for 7 joints; this takes about 2 ms.

Closed form for two box links of height ``H`` on a flexure of length ``l``
(the test's independent fact): the flexure's ends are radial lines of its
arc, of radius ``r = l / q``; the links' inner corners sit ``H / 2`` from the
mid-plane, at radius ``r - H / 2`` on those lines, and meet at the centre when
``r = H / 2``, that is at ``q = 2 l / H``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: overlap depth along the separating axis below which two hulls count as touching (mm)
TOUCH_TOLERANCE_MM = 1e-9


def outline_hull_xy(vertices_mm: np.ndarray) -> np.ndarray:
    """Convex hull of the x-y projection of ``vertices_mm``, counter-clockwise (K × 2).

    Andrew's monotone chain; written out because the hulls have a few hundred
    points and scipy.spatial would add its import (about 0.3 s) to every build.
    """
    # return_index: numpy 2.4's plain unique imports numpy.ma (20 ms, see mesh.distinct_rows)
    points, _ = np.unique(np.round(np.asarray(vertices_mm, dtype=float)[:, :2], 9), axis=0,
                          return_index=True)
    if len(points) < 3:
        return points

    def half(sequence: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(points), half(points[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _unit_normals(polygons: np.ndarray) -> np.ndarray:
    """Outward unit edge normals of counter-clockwise polygons (... × K × 2)."""
    edges = np.roll(polygons, -1, axis=-2) - polygons
    normals = np.stack([edges[..., 1], -edges[..., 0]], axis=-1)
    return normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def overlap_depths_mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest overlap along the separating axes of polygon ``a`` (K × 2) and each polygon of ``b``.

    ``b`` is one polygon (M × 2) or a batch (S × M × 2); the result is one depth
    per polygon of ``b``, positive when the two overlap (no axis separates
    them), zero or negative when they are apart by that much.
    """
    batch = np.asarray(b, dtype=float)
    single = batch.ndim == 2
    batch = batch[None] if single else batch
    axes = np.concatenate([np.broadcast_to(_unit_normals(a), (batch.shape[0], *a.shape)),
                           _unit_normals(batch)], axis=1)  # S × (K + M) × 2
    pa = np.einsum("kc,sac->sak", a, axes)
    pb = np.einsum("smc,sac->sam", batch, axes)
    depth = np.minimum(pa.max(axis=2), pb.max(axis=2)) - np.maximum(pa.min(axis=2), pb.min(axis=2))
    result = depth.min(axis=1)
    return result[0] if single else result


def hulls_overlap(a: np.ndarray, b: np.ndarray, tolerance_mm: float = TOUCH_TOLERANCE_MM) -> bool:
    """Do two convex polygons (K × 2, counter-clockwise) overlap by more than ``tolerance_mm``?"""
    return bool(overlap_depths_mm(a, b) > tolerance_mm)


def place(polygon: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """A polygon moved by planar poses: 3 × 3 (or 4 × 4, x-y part) homogeneous transforms, or a batch."""
    m = np.asarray(pose, dtype=float)
    shift = m[..., :2, 2] if m.shape[-1] == 3 else m[..., :2, 3]
    return np.einsum("kc,...dc->...kd", polygon, m[..., :2, :2]) + shift[..., None, :]


def first_touch_angle_rad(proximal_hull: np.ndarray, distal_hull: np.ndarray,
                          pose_at: Callable[[np.ndarray], np.ndarray], side: int,
                          limit_rad: float = np.pi, grid: int = 32, refinements: int = 5,
                          tolerance_mm: float = TOUCH_TOLERANCE_MM) -> float:
    """Smallest angle ``|q|`` (bending toward ``side``) at which the hulls overlap; inf below ``limit_rad``.

    ``pose_at(q)`` gives the distal link's pose in the proximal link's frame at
    joint angles ``q`` (an array; the arc of the flexure, from the mechanics),
    one 3 × 3 or 4 × 4 transform per angle. A grid of ``grid`` angles is tested
    in one batch; the first bracket that touches is then cut into ``grid``
    again, ``refinements`` times (to ``limit / grid**(refinements + 1)``, about
    3e-9 rad by default): six batched tests instead of some thirty single ones.
    """
    def touching(theta: np.ndarray) -> np.ndarray:
        return overlap_depths_mm(proximal_hull, place(distal_hull, pose_at(side * theta))) > tolerance_mm

    lo, hi = 0.0, float(limit_rad)
    for level in range(refinements + 1):
        steps = np.linspace(lo, hi, grid + 1)[1:]
        hits = np.flatnonzero(touching(steps))
        if not hits.size:
            if level == 0:
                return float("inf")
            break  # the bracket's far end touched at the coarser level; keep it
        first = int(hits[0])
        lo, hi = (steps[first - 1] if first else lo), steps[first]
    return float(hi)

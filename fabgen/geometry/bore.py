"""The clear bore of a channel through a part as its print's layers make it.

A slicer cuts each layer at its middle height and prints that contour over
the whole layer (PrusaSlicer slices at ``print_z - h/2``): the printed part is
a stack of prisms ``S_k × [z_k, z_k + h]``, ``S_k`` the section at the layer's
middle. A horizontal round hole loses up to half a layer at its top and bottom
that way (the 1.3 mm kinked channel printed upright came out 1.11 mm clear); a
teardrop stretched by one layer
(:func:`fabgen.geometry.features.section_polygon`) loses nothing.

The largest round tendon that passes along a route without touching that
stack has, at each point ``q`` of the route, the radius of the distance from
``q`` to the nearest prism: ``sqrt(D_k(q)² + dz_k(q)²)`` with ``D_k`` the
distance in the plane from ``q`` to ``S_k`` (0 inside it) and ``dz_k`` the
height from ``q`` to the layer (0 within it). :func:`clear_bore_mm` takes the
least over dense samples of the route, less half their spacing (the distance
is 1-Lipschitz along the route), so it never overstates the bore. All of it is
2-D arithmetic on the layers' sections: the 3-D booleans of a tube against
the stacked prisms took 0.15 s each (measured), this about 5 ms per link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from manifold3d import Manifold

from .channel import SEGMENTS
from .fill import joined_contours
from .measure import transform_points
from .shapes import BORE_MARGIN_MM, BORE_SPACING_MM  # noqa: F401  (kept in shapes: the design stage reads them)


@dataclass(frozen=True, eq=False)
class Layer:
    """One printed layer near a route: its height range and its section's edges (E × 2 × 2)."""

    z_low: float
    z_high: float
    edges: np.ndarray


def layer_sections(solid: Manifold, to_print: np.ndarray, layer_mm: float, region) -> tuple[Layer, ...]:
    """The layers of ``solid`` (local frame; ``to_print`` 4 × 4) within ``region`` (print coordinates).

    The first layer starts at z = 0 and is ``layer_mm`` high like every other.
    """
    m = np.asarray(to_print, dtype=float)
    low, high = (np.asarray(c, dtype=float) for c in region)
    printed = solid.transform(m[:3, :4]) ^ Manifold.cube(tuple(high - low)).translate(tuple(low))
    if printed.is_empty():
        return ()
    box = printed.bounding_box()
    layers = []
    for k in range(int(math.floor(box[2] / layer_mm)), int(math.ceil(box[5] / layer_mm))):
        polygons = [p for p in printed.slice((k + 0.5) * layer_mm).to_polygons() if len(p) >= 2]
        if polygons:
            layers.append(Layer(k * layer_mm, (k + 1) * layer_mm, _edges(polygons)))
    return tuple(layers)


def _edges(polygons: list) -> np.ndarray:
    """Every contour's edges (E × 2 × 2), each point to its successor, in one pass: a roll and a
    stack per contour were half of :func:`layer_sections` (0.13 of 0.26 s, 50 modules)."""
    points, following = joined_contours(polygons)
    return np.stack([points, points[following]], axis=1)


def _plane_distance(points: np.ndarray, edges: np.ndarray, within: float = math.inf) -> np.ndarray:
    """Per point (P × 2), its distance in the plane to the region the edges bound (0 inside; even-odd).

    A distance over ``within`` may come out as any larger value (inf): the edges whose box
    lies farther than that from the points' box are left out of the distances, and the
    edges that cannot cross a point's ray to +x out of the parity. Written out per coordinate
    on P × E arrays: einsum and norm over a last axis of 2 took 2.6 times as long (measured on
    the template's 586 layer calls, 0.18 s against 0.07 s). A point is inside when that ray
    crosses an odd number of edges; the edge from ``a`` to ``b`` spanning the point's y is
    crossed to its right when ``((p - a) × (b - a))_z`` has the sign of ``b_y - a_y``.
    """
    low, high = points.min(axis=0), points.max(axis=0)
    e_low, e_high = np.minimum(edges[:, 0], edges[:, 1]), np.maximum(edges[:, 0], edges[:, 1])
    gap = np.maximum(np.maximum(e_low - high, low - e_high), 0.0)
    near = edges[np.hypot(gap[:, 0], gap[:, 1]) <= within]
    distance = np.full(len(points), math.inf)
    if len(near):
        ax, ay = near[:, 0, 0], near[:, 0, 1]
        dx, dy = near[:, 1, 0] - ax, near[:, 1, 1] - ay
        inv = 1.0 / np.maximum(dx * dx + dy * dy, 1e-300)
        apx, apy = points[:, :1] - ax, points[:, 1:2] - ay
        t = np.clip((apx * dx + apy * dy) * inv, 0.0, 1.0)
        ex, ey = apx - t * dx, apy - t * dy
        distance = np.sqrt((ex * ex + ey * ey).min(axis=1))
    ray = edges[(e_high[:, 0] > low[0]) & (e_high[:, 1] > low[1]) & (e_low[:, 1] <= high[1])]
    ax, ay = ray[:, 0, 0], ray[:, 0, 1]
    dx, dy = ray[:, 1, 0] - ax, ray[:, 1, 1] - ay
    px, py = points[:, :1], points[:, 1:2]
    spans = (ay > py) != (ray[:, 1, 1] > py)
    right = ((py - ay) * dx - (px - ax) * dy) * dy > 0
    inside = np.count_nonzero(spans & right, axis=1) % 2 == 1
    return np.where(inside, 0.0, distance)


def resample(route_mm: np.ndarray, spacing_mm: float) -> np.ndarray:
    """Points along a polyline at most ``spacing_mm`` apart, its vertices included."""
    route = np.asarray(route_mm, dtype=float)
    out = [route[:1]]
    for p, q in zip(route[:-1], route[1:]):
        steps = max(1, int(math.ceil(np.linalg.norm(q - p) / spacing_mm)))
        out.append(p + (q - p) * (np.arange(1, steps + 1) / steps)[:, None])
    return np.vstack(out)


def clear_bore_mm(layers: tuple[Layer, ...], route_print_mm: np.ndarray, largest_mm: float,
                  spacing_mm: float = BORE_SPACING_MM) -> float:
    """Diameter of the largest round tendon along the route (print coordinates) that touches no layer.

    At most ``largest_mm`` (layers farther than that are not looked at).
    """
    samples = resample(route_print_mm, spacing_mm)
    radius = largest_mm / 2 + spacing_mm  # the least clearance so far, over every sample
    for layer in layers:
        dz = np.maximum(np.maximum(layer.z_low - samples[:, 2], samples[:, 2] - layer.z_high), 0.0)
        near = dz < radius
        if not np.any(near):
            continue
        d = _plane_distance(samples[near, :2], layer.edges, radius)
        radius = min(radius, float(np.min(np.hypot(d, dz[near]))))
    return float(max(0.0, min(2 * (radius - spacing_mm / 2), largest_mm)))


def route_in_print(route_mm: np.ndarray, to_print: np.ndarray) -> np.ndarray:
    """A route (K × 3, the part's frame) in print coordinates."""
    return transform_points(np.asarray(route_mm, dtype=float), to_print)


def route_region(route_print_mm: np.ndarray, margin_mm: float):
    """The box (print coordinates) around a route, ``margin_mm`` beyond it on every side."""
    return route_print_mm.min(axis=0) - margin_mm, route_print_mm.max(axis=0) + margin_mm


def tilted_bore_mm(channel_diameter_mm: float, tilt_rad: float, layer_mm: float, segments: int = SEGMENTS) -> float:
    """The bore a round channel keeps when printed ``tilt_rad`` off the vertical in ``layer_mm`` layers.

    Each layer prints its middle's section, an ellipse of semi-axes ``r`` and
    ``r / cos φ``; over the layer the axis moves ``(h / 2) tan φ`` along the
    long one, so a tendon of radius ``ρ`` clears it while ``ρ / cos φ + (h / 2)
    tan φ <= r / cos φ``: ``ρ = r - (h / 2) sin φ``. Less the faceting of a
    ``segments``-gon and what :func:`clear_bore_mm` keeps on the safe side.
    """
    r = channel_diameter_mm / 2 * math.cos(math.pi / segments)
    return 2 * (r - layer_mm / 2 * math.sin(abs(tilt_rad))) - BORE_SPACING_MM

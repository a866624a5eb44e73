"""The channels' geometry: the smooth S of a crossing channel, its section as printed, its mouths.

Pure numpy. A crossing channel (and the tip's jog to its anchor) is a
symmetric S of two arcs and straight runs (:func:`s_curve`) whose arcs turn
as much as the kinked diagonal it replaces; its section
(:func:`section_polygon`) is a teardrop stretched by one layer where it runs
level in print. Functions taking ``s`` read a
:class:`~fabgen.geometry.shapes.LinkShape`'s fields (duck-typed: the shape
records import this module).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: facets of every round cutter (the builders use it; fixed for deterministic output)
SEGMENTS = 32


@dataclass(frozen=True)
class ChannelPath:
    """A channel's axis in the bending plane: points (K × 2, x ascending) and what it turns."""

    points_mm: np.ndarray
    turning_rad: float  # the sum of |heading changes|: what the capstan effect sees
    radius_mm: float  # of its arcs
    run_mm: float  # straight run at each end before the first arc


def _arc_points(centre, radius: float, start: float, stop: float) -> np.ndarray:
    steps = max(2, int(math.ceil(abs(stop - start) / math.radians(5.0))) + 1)
    angles = np.linspace(start, stop, steps)
    return np.stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles)], axis=1)


def _s_angle(half_x: float, half_y: float, radius: float, run: float) -> float | None:
    """Least arc angle α of a symmetric S with straight runs ``run`` at both ends (None: impossible).

    Half of it: ``run + R sin α + d cos α = X/2`` and ``R (1 - cos α) + d sin α = Y/2``
    with the middle straight ``2 d``; eliminating ``d`` gives
    ``(X/2 - run) sin α - R (1 - cos α) = (Y/2) cos α``. Its first root on
    (0, π/2] (a grid, then bisection) is the least turning S; the caller
    checks ``d >= 0``.
    """
    def residual(alpha: float) -> float:
        return (half_x - run) * math.sin(alpha) - radius * (1 - math.cos(alpha)) - half_y * math.cos(alpha)

    grid = np.linspace(0.0, math.pi / 2, 91)
    above = [i for i, a in enumerate(grid) if residual(float(a)) >= 0]
    if not above:
        return None
    low, high = float(grid[above[0] - 1]), float(grid[above[0]])
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if residual(middle) < 0 else (low, middle)
    return high


def s_curve(x0: float, x1: float, y0: float, y1: float, radius_mm: float, alpha_rad: float | None,
            min_run_mm: float) -> ChannelPath:
    """A smooth S from ``(x0, y0)`` to ``(x1, y1)``, leaving and arriving along +x.

    Straight run, arc of ``radius_mm`` turning by α, straight, arc back by -α,
    straight run: symmetric about the middle. ``alpha_rad`` asks for the arc
    angle (the crossing channel keeps its kinked predecessor's, so its total
    turning 2α, which sets the capstan loss, does not grow); when the runs that
    angle leaves would be shorter than ``min_run_mm`` (or ``alpha_rad`` is
    None), the runs are ``min_run_mm`` and α is the least that reaches.
    Raises ValueError when no S of that radius fits.
    """
    half_x, half_y = (x1 - x0) / 2, abs(y1 - y0) / 2
    sign = 1.0 if y1 >= y0 else -1.0
    R = radius_mm
    alpha = run = None
    if half_y == 0:
        return ChannelPath(np.array([[x0, y0], [x1, y1]], dtype=float), 0.0, R, half_x)
    if alpha_rad is not None:
        d = (half_y - R * (1 - math.cos(alpha_rad))) / math.sin(alpha_rad)
        run_here = half_x - R * math.sin(alpha_rad) - d * math.cos(alpha_rad)
        if d >= 0 and run_here >= min_run_mm:
            alpha, run = alpha_rad, run_here
    if alpha is None:
        alpha, run = _s_angle(half_x, half_y, R, min_run_mm), min_run_mm
        if alpha is not None and half_x - run - R * math.sin(alpha) < 0:
            # the arcs alone rise enough: no middle straight, longer runs
            alpha = math.acos(1 - half_y / R) if half_y <= R else None
            run = half_x - R * math.sin(alpha) if alpha is not None else -1.0
        if alpha is None or run < min_run_mm - 1e-9:
            raise ValueError(f"no S-curve of radius {R:g} mm rises {2 * half_y:g} mm in {2 * half_x:g} mm "
                             f"with {min_run_mm:g} mm straight at each end")
    first = _arc_points((x0 + run, y0 + sign * R), R, -sign * math.pi / 2, -sign * math.pi / 2 + sign * alpha)
    second = np.array([x0 + x1, y0 + y1]) - first[::-1]  # point symmetry about the middle
    points = np.vstack([[[x0, y0]], first, second, [[x1, y1]]])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
    points = points[keep]
    points.setflags(write=False)
    return ChannelPath(points, float(polyline_turning_rad(points)), R, float(run))


def polyline_turning_rad(points: np.ndarray) -> float:
    """Total turning of a polyline: the sum of the absolute changes of heading at its vertices."""
    steps = np.diff(np.asarray(points, dtype=float)[:, :2], axis=0)
    heading = np.arctan2(steps[:, 1], steps[:, 0])
    change = np.diff(heading)
    return float(np.sum(np.abs((change + np.pi) % (2 * np.pi) - np.pi)))


def polyline_length_mm(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(points, dtype=float), axis=0), axis=1)))


#: flank of a level channel's teardrop, from the horizontal. At 60° each layer leans in by 0.58 of its
#: height, and the slit the last layer closes is at most 2 h / tan 60° = 0.23 mm at 0.2 mm layers: under
#: one bead's width, so the closing bead rests on both edges (at 45° it would span up to 0.4 mm bare)
CHANNEL_FLANK_DEG = 60.0


def section_polygon(radius_mm: float, stretch_mm: float = 0.0, flank_deg: float = 0.0,
                    segments: int = SEGMENTS) -> np.ndarray:
    """A channel's or hole's section (u across, v up in print), counter-clockwise.

    The convex hull of two circles of ``radius_mm`` at ``v = ±stretch/2`` and,
    for a teardrop (``flank_deg`` > 0), the point where lines at ``flank_deg``
    from the horizontal, tangent to the upper circle, meet: ``v = stretch/2 +
    r / cos(flank)``. Flanks of 45° or steeper print without support.
    Stretched by one layer height, the section's contour at any layer's middle
    covers the whole circle over that layer, so quantising to layers leaves
    the round bore clear. Every vertex lies on the circles (the tangent points
    exactly).
    """
    r, s = radius_mm, stretch_mm / 2
    angles = 2 * np.pi * np.arange(segments) / segments
    low = [(r * math.cos(a), -s + r * math.sin(a)) for a in angles if a >= math.pi - 1e-12]
    high = [(r * math.cos(a), s + r * math.sin(a)) for a in angles if a <= math.pi + 1e-12]
    if flank_deg > 0:
        tangent = math.pi / 2 - math.radians(flank_deg)  # the tangent points' polar angle (and 180° - it)
        cap = [(u, v) for u, v in high if abs(u) >= r * math.cos(tangent) - 1e-12]
        right = [(u, v) for u, v in cap if u > 0] + [(r * math.cos(tangent), s + r * math.sin(tangent))]
        left = [(-r * math.cos(tangent), s + r * math.sin(tangent))] + [(u, v) for u, v in cap if u < 0]
        high = right + [(0.0, s + r / math.cos(math.radians(flank_deg)))] + left
    points = np.array(low + [(r, s)] + high[1:] if s > 0 else low + high, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-12])
    points = points[keep]
    if np.linalg.norm(points[0] - points[-1]) < 1e-12:
        points = points[:-1]
    return points


def _cap(flank_deg: float) -> float:
    """A teardrop's area beyond its circle, per r²: ``tan θ - θ`` (the kite less the sector between)."""
    theta = math.radians(flank_deg)
    return math.tan(theta) - theta if flank_deg > 0 else 0.0


def section_area_mm2(radius_mm: float, stretch_mm: float = 0.0, flank_deg: float = 0.0) -> float:
    """Area of :func:`section_polygon`'s exact shape: ``π r² + 2 r s`` (+ ``r² (tan θ - θ)`` for a teardrop)."""
    r = radius_mm
    return math.pi * r * r + 2 * r * stretch_mm + r * r * _cap(flank_deg)


def chamfer_extra_mm3(radius_mm: float, chamfer_mm: float, stretch_mm: float = 0.0,
                      flank_deg: float = 0.0) -> float:
    """Volume a 45° chamfer of depth ``k`` adds to a channel of this section at a face.

    The chamfer's section at depth x is the channel's at radius ``r + k - x``;
    sections are ``c ρ² + 2 s ρ`` in area, so the extra is
    ``∫_r^{r+k} A(ρ) dρ - A(r) k``.
    """
    r, k, s = radius_mm, chamfer_mm, stretch_mm
    c = math.pi + _cap(flank_deg)
    integral = c * ((r + k) ** 3 - r ** 3) / 3 + s * ((r + k) ** 2 - r ** 2)
    return integral - section_area_mm2(r, s, flank_deg) * k


def trumpet_profile_mm(channel_radius_mm: float, guide_radius_mm: float, growth_mm: float,
                       steps: int = 24) -> np.ndarray:
    """The rounded tendon exit's profile: (x from the face, radius) from the mouth to the bore.

    A circular arc of ``guide_radius_mm`` tangent to the bore where it ends:
    radius ``r + growth`` at the face, ``r`` at depth ``D = sqrt(R² - (R - growth)²)``.
    A tendon leaving the bore by up to ``asin(D / R)`` from the axis wraps
    the arc, never an edge.
    """
    R, g = guide_radius_mm, growth_mm
    depth = math.sqrt(max(R * R - (R - g) ** 2, 0.0))
    x = np.linspace(0.0, depth, steps)
    radius = channel_radius_mm + R - np.sqrt(np.maximum(R * R - (depth - x) ** 2, 0.0))
    return np.stack([x, radius], axis=1)


def trumpet_extra_mm3(channel_radius_mm: float, guide_radius_mm: float, growth_mm: float) -> float:
    """Volume the rounded exit removes beyond the bore (the profile's solid of revolution, Simpson)."""
    profile = trumpet_profile_mm(channel_radius_mm, guide_radius_mm, growth_mm, steps=401)
    x, r = profile[:, 0], profile[:, 1]
    f = math.pi * (r * r - channel_radius_mm ** 2)
    h = (x[-1] - x[0]) / (len(x) - 1)
    return float(h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


def exit_angle_rad(guide_radius_mm: float, growth_mm: float) -> float:
    """How far from the finger's axis the tendon may leave the rounded exit without an edge."""
    if guide_radius_mm <= 0 or growth_mm <= 0:
        return 0.0
    return float(math.acos(max(-1.0, 1 - growth_mm / guide_radius_mm)))




# ---------------------------------------------------------------- a link's channel (duck-typed LinkShape)

#: straight run a smooth channel keeps at each end (plus its mouth chamfer), mm
MIN_RUN_MM = 0.5


def channel_run_mm(s) -> float:
    """Straight run a changing channel keeps at each open end: its mouth chamfer fits on it."""
    return MIN_RUN_MM + s.chamfer_mm + s.channel_diameter_mm / 8


def channel_path_mm(s) -> np.ndarray:
    """The channel's axis of a link ``s`` in the bending plane, (K × 2), from x = 0 to its end.

    Straight: one segment. A crossing channel (or the tip's jog to its anchor):
    with ``bend_radius_mm`` > 0 a smooth S (:func:`s_curve`) whose arcs turn
    as much as the kinked diagonal between the pockets did; with 0 that
    kinked polyline. Raises ValueError when no S of that radius fits.
    """
    h, a, end = s.tendon_offset_mm, s.pocket_depth_mm, s.channel_end_x_mm
    y0, y1 = s.entry_side * h, s.exit_y_mm
    crossing = s.entry_side != s.exit_side
    if y0 == y1:
        points = np.array([(0.0, y0), (end, y1)])
    elif s.bend_radius_mm <= 0:
        points = np.array([(0.0, y0), (a, y0), (s.length_mm - a, y1), (end, y1)] if crossing
                          else [(0.0, y0), (a, y0), (end, y1)])
    elif crossing:
        alpha = math.atan2(abs(y1 - y0), s.length_mm - 2 * a)
        points = s_curve(0.0, end, y0, y1, s.bend_radius_mm, alpha, channel_run_mm(s)).points_mm
    else:
        jog = s_curve(a, end, y0, y1, s.bend_radius_mm, None, MIN_RUN_MM).points_mm
        points = np.vstack([[(0.0, y0)], jog])
    points = np.array(points, dtype=float)
    points.setflags(write=False)
    return points


def channel_section(s) -> tuple[float, float, float]:
    """(radius, stretch, flank) of a link's channel section as printed (:func:`section_polygon`).

    A channel that runs level in print (a crossing link on its side) is a
    teardrop of :data:`CHANNEL_FLANK_DEG` stretched by one layer; any other is round.
    """
    level = s.printed_on_side and s.entry_side != s.exit_side
    return s.channel_diameter_mm / 2, (s.layer_mm if level else 0.0), (CHANNEL_FLANK_DEG if level else 0.0)


def channel_reach_z_mm(radius_mm: float, chamfer_mm: float, layer_mm: float) -> float:
    """How far above its axis a level channel's mouth reaches (its chamfered teardrop's apex)."""
    return (radius_mm + chamfer_mm) / math.cos(math.radians(CHANNEL_FLANK_DEG)) + layer_mm / 2


def channel_fits(s) -> bool:
    """Whether the link's channel path can be made (no ValueError from :func:`channel_path_mm`)."""
    try:
        channel_path_mm(s)
    except ValueError:
        return False
    return True



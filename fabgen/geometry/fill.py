"""A part's printed fill, layer by layer: the regions a slicer fills with walls, solid and sparse infill.

The mesh-dependent half of the mass estimate (the fill model with its densities
and print settings is :mod:`fabgen.export.print_fill`). The part, in its print
orientation, is cut at the middle of every layer as a slicer cuts it
(``Manifold.slice``), and each layer's section is split the way PrusaSlicer's
perimeter and infill generators split it:

- **walls**: the band between the outline and its inward offset by ``walls``
  extrusion spacings. An extrusion of width ``w`` and height ``h`` has the
  cross-section of a rectangle with round ends, ``h (w - h (1 - pi / 4))``, and
  neighbouring lines sit one spacing ``s = w - h (1 - pi / 4)`` apart, so the
  band is deposited full: its volume is its area times ``h``;
- **solid**: the part of the rest (the infill region) that is not covered by the
  sections of the ``top_layers`` layers above and the ``bottom_layers`` below
  (a layer beyond the part covers nothing), and every island smaller than
  ``solid_below_area_mm2`` (PrusaSlicer's ``solid_infill_below_area``) of the
  layer's own internal region, the infill region inside the layers just above and
  below: PrusaSlicer judges the islands before it spreads the top and bottom
  shells (``prepare_fill_surfaces`` runs before ``discover_horizontal_shells``),
  so the bands the shells cut do not make islands (judged after the spread,
  the template's pinned links came out 12 % heavy): deposited full;
- **sparse**: the rest, at the infill density (:mod:`fabgen.export.print_fill`);
  and every region is split by ``zones`` (boxes in the part's frame: a modifier's
  region, where the sparse infill has a density of its own, e.g. a flexure's tabs
  at 100 %, and a piece weighed apart).

Each region's volume and first moment (its centroid times its volume) are
summed over the layers and returned in the part's own frame: the mass and
centre of mass of the printed part are then linear in the densities.
Deterministic: the same mesh gives the same figures.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from manifold3d import CrossSection, JoinType, OpType

#: PrusaSlicer's flow model: the round ends of an extrusion take h (1 - pi/4) off its width
ROUND_END = 1.0 - np.pi / 4.0


@dataclass(frozen=True)
class FillRules:
    """How a slicer fills one part (only what moves material between regions)."""

    layer_height_mm: float
    line_width_mm: float
    walls: int
    top_layers: int
    bottom_layers: int
    solid_below_area_mm2: float = 0.0
    solid_margin_mm: float = 0.0  # how far a top or bottom surface's solid reaches into the infill

    @property
    def spacing_mm(self) -> float:
        """Distance between neighbouring lines: ``w - h (1 - pi / 4)``."""
        return self.line_width_mm - self.layer_height_mm * ROUND_END


#: the kinds of region a layer is split into
KINDS = ("wall", "solid", "bridge", "sparse")


@dataclass(frozen=True, eq=False)
class FillRegions:
    """Volume (mm³) and first moment (mm⁴, in the part's frame) of each region of a printed part.

    Keyed by ``(zone, kind)``: ``zone`` a zone's name, or ``""`` outside every zone;
    ``kind`` one of :data:`KINDS`.
    """

    volume_mm3: dict[tuple[str, str], float]
    moment_mm4: dict[tuple[str, str], np.ndarray]
    layers: int

    @property
    def zones(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(zone for zone, _ in self.volume_mm3))


def joined_contours(contours: list) -> tuple[np.ndarray, np.ndarray]:
    """Every contour's points in one array, and each point's successor (a contour closes on its
    first point): a pass per contour (``np.roll``) took four times as long (measured)."""
    points = np.concatenate([np.asarray(c, dtype=float) for c in contours])
    lengths = np.array([len(c) for c in contours])
    ends = np.cumsum(lengths)
    following = np.arange(1, len(points) + 1)
    following[ends - 1] = ends - lengths
    return points, following


def area_and_moment(section: CrossSection) -> tuple[float, np.ndarray]:
    """Area and (x, y) first moment of a cross-section (shoelace over its contours, holes negative).

    All contours in one numpy pass (:func:`joined_contours`), on the template's 802 sections."""
    contours = [c for c in section.to_polygons() if len(c) >= 3]
    if not contours:
        return 0.0, np.zeros(2)
    p, following = joined_contours(contours)
    x, y = p[:, 0], p[:, 1]
    xn, yn = x[following], y[following]
    cross = x * yn - xn * y
    return 0.5 * float(np.sum(cross)), np.array([float(np.sum((x + xn) * cross)) / 6.0,
                                                 float(np.sum((y + yn) * cross)) / 6.0])


def _intersection(sections: list[CrossSection]) -> CrossSection:
    out = sections[0]
    for s in sections[1:]:
        out = out ^ s
    return out


#: two layers' sections are split alike when their outlines agree to this (mm): a thousandth of
#: a line; a stretch of the same outline makes different vertices on its flat faces' diagonals
SIGNATURE_MM = 1e-3


def _signature(section: CrossSection) -> tuple:
    """What tells two layers' sections apart: their contours without collinear vertices, each
    started at its least vertex, to :data:`SIGNATURE_MM`.

    Not their area, vertex count and bounds: a hole that moves inside the outline from layer to
    layer (a channel across the layers) keeps all three, and layers with the same signature
    are split once (:func:`printed_regions`).
    """
    contours = []
    for contour in section.simplify(SIGNATURE_MM / 10).to_polygons():
        c = np.round(np.asarray(contour, dtype=float) / SIGNATURE_MM).astype(np.int64)
        first = int(np.lexsort(c.T[::-1])[0])
        contours.append(np.roll(c, -first, axis=0))
    contours.sort(key=lambda c: (len(c), c[0].tolist()))
    return (tuple(len(c) for c in contours), hashlib.blake2b(b"".join(c.tobytes() for c in contours),
                                                             digest_size=16).digest())


def _layer(sections: list[CrossSection], k: int, rules: FillRules, zones, supported: CrossSection):
    """Layer ``k``'s regions as (area, xy first moment) by name, and what it deposits full."""
    count, section = len(sections), sections[k]
    empty = CrossSection()
    inner = section.offset(-rules.walls * rules.spacing_mm, JoinType.Miter) if rules.walls else section
    above = [sections[j] if j < count else empty for j in range(k + 1, k + 1 + rules.top_layers)]
    below = [sections[j] if j >= 0 else empty for j in range(k - rules.bottom_layers, k)]
    exposed = section - _intersection(above + below) if above or below else empty
    if not exposed.is_empty():  # slivers thinner than a line are no surface (an opening)
        half = 0.5 * rules.spacing_mm
        exposed = exposed.offset(-half, JoinType.Miter).offset(half + rules.solid_margin_mm,
                                                               JoinType.Miter)
    solid = inner ^ exposed
    sparse = inner - solid
    if rules.solid_below_area_mm2 > 0:
        # the islands judged by area are the layer's own internal surfaces (inside the layers
        # just above and below), before the shells spread: as PrusaSlicer orders it
        own = inner ^ _intersection(above[:1] + below[-1:]) if above and below else inner
        small = [p for p in own.decompose() if p.area() < rules.solid_below_area_mm2]
        if small:
            tiny = CrossSection.batch_boolean(small, OpType.Add) ^ sparse
            solid, sparse = solid + tiny, sparse - tiny
    bridge = solid - supported if k > 0 else empty
    pieces = {"wall": section - inner, "solid": solid - bridge, "bridge": bridge, "sparse": sparse}
    out = {}
    z = (k + 0.5) * rules.layer_height_mm
    for name, z_lo, z_hi, box in zones:
        inside = z_lo <= z <= z_hi
        for kind in KINDS:
            out[name, kind] = area_and_moment(pieces[kind] ^ box) if inside else (0.0, np.zeros(2))
            if inside:
                pieces[kind] = pieces[kind] - box
    for kind in KINDS:
        out["", kind] = area_and_moment(pieces[kind])
    return out, (section - inner) + solid


def printed_regions(vertices_mm: np.ndarray, faces: np.ndarray, print_transform: np.ndarray,
                    rules: FillRules, zones: tuple[tuple[str, np.ndarray, np.ndarray], ...] = (),
                    splits: dict | None = None) -> FillRegions:
    """The wall, solid, bridge, sparse and zone regions of a part printed at ``print_transform``.

    ``vertices_mm`` are in the part's frame; ``print_transform`` (4 × 4) takes them to
    the print's (z up, the part on z = 0). ``zones`` are ``(name, low, high)`` boxes
    in the part's frame (a modifier's region, or a piece to weigh apart): every
    region inside one is counted under its name. Layers whose
    neighbourhood of sections repeats (a prismatic stretch) are split once; ``splits``, a dict
    handed to the calls for several parts, shares them between those parts too (the parts of
    one finger: :mod:`fabgen.masses`).
    """
    from .measure import to_manifold, transform_points

    t = np.asarray(print_transform, dtype=float)
    points = transform_points(vertices_mm, t)
    solid = to_manifold(points, faces)
    h = rules.layer_height_mm
    count = max(int(round(float(np.max(points[:, 2])) / h)), 1)
    heights = (np.arange(count) + 0.5) * h
    sections = [solid.slice(float(z)) for z in heights]
    boxes = []
    for name, low, high in zones:
        corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                            for z in (low[2], high[2])]) @ t[:3, :3].T + t[:3, 3]
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        boxes.append((name, lo[2], hi[2], CrossSection.square(
            (float(hi[0] - lo[0]), float(hi[1] - lo[1]))).translate((float(lo[0]), float(lo[1])))))
    keys = [(zone, kind) for zone in ("",) + tuple(name for name, *_ in zones) for kind in KINDS]
    volume = dict.fromkeys(keys, 0.0)
    moment = {key: np.zeros(3) for key in keys}
    signatures = [_signature(section) for section in sections]
    done = {} if splits is None else splits
    zoning = (rules,) + tuple((name, float(z_lo), float(z_hi), box.bounds()) for name, z_lo, z_hi, box in boxes)
    supported = CrossSection()
    for k, z in enumerate(heights):
        key = tuple(signatures[j] if 0 <= j < count else None
                    for j in range(k - rules.bottom_layers - 1, k + rules.top_layers + 1))
        key += tuple(bool(z_lo <= z <= z_hi) for _, z_lo, z_hi, _ in boxes) + (k == 0, zoning)
        if key not in done:  # its own neighbourhood, and the previous layer's: the same split
            done[key] = _layer(sections, k, rules, boxes, supported)
        regions, supported = done[key]
        for name, (area, m_xy) in regions.items():
            volume[name] += area * h
            moment[name] += np.array([m_xy[0], m_xy[1], area * z]) * h
    inverse = np.linalg.inv(t)
    local = {key: inverse[:3, :3] @ m + inverse[:3, 3] * volume[key] for key, m in moment.items()}
    return FillRegions(volume_mm3=volume, moment_mm4=local, layers=count)

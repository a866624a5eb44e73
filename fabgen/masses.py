"""Every printed part's mass and centre of mass, and the finger's bodies the statics weigh.

A part's mesh in its print orientation is split into the regions a slicer fills
(:mod:`fabgen.geometry.fill`), and its print settings say how much of each is
deposited (:mod:`fabgen.export.print_fill`): the ABS links' profile, each
flexure's own infill with solid tabs. A flexure is weighed in three pieces: its
proximal tab, its free length and its distal tab, so that each tab rides with the
link that holds it and the free length spreads along the bending arc
(:class:`fabgen.mechanics.gravity.FingerMasses`). A design's ``loads.masses_g``
replaces a part's estimated mass by a measured one (its centre of mass stays the
estimate's; a flexure's pieces scale together).

The regions depend on the shapes only, so they are computed once per distinct
shape of a finger, its shapes together (:func:`_plain_regions`, cached per
finger): a finger's middle links share one, and its parts share layer splits.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .enums import PartRole
from .export.plate import ROTATION
from .export.print_fill import PieceMass, PrintFill, abs_link_fill, deposited, flexure_fill
from .mechanics.gravity import FingerMasses


def orientation_of(shape) -> str:
    """How a part lies in print: flexures flat (a coupon's tab too), links upright, a crossing
    link on its side (:func:`fabgen.fabrication.orientation_of` lays it so on its plate)."""
    from .geometry.shapes import FlexureShape

    if isinstance(shape, FlexureShape):
        return "flat-flexure"
    return "link-side" if getattr(shape, "printed_on_side", False) else "link-upright"


#: a flexure's pieces (zones of :mod:`fabgen.geometry.fill`): tabs and the free length ("")
PROXIMAL_TAB, FREE, DISTAL_TAB = "proximal-tab", "", "distal-tab"


def print_transform(vertices: np.ndarray, orientation: str) -> np.ndarray:
    """4 × 4 transform from a part's local frame to its print orientation, resting on z = 0."""
    transform = np.eye(4)
    transform[:3, :3] = ROTATION[orientation]
    transform[2, 3] = -float(np.min(np.asarray(vertices) @ ROTATION[orientation][2]))
    return transform


@dataclass(frozen=True, eq=False)
class PartWeight:
    """One part: its mass (g), centre of mass (mm, its own frame), filament (cm³), the estimate
    and whether the mass was measured; a flexure's pieces by name (tabs and free length)."""

    mass_g: float
    com_mm: np.ndarray
    filament_cm3: float
    estimated_g: float
    measured: bool
    pieces: dict[str, PieceMass] | None = None


@dataclass(frozen=True, eq=False)
class FingerWeights:
    """Every part's weight by name, and the bodies the statics weigh."""

    parts: dict[str, PartWeight]
    masses: FingerMasses


def _labels(shape) -> tuple:
    return tuple(getattr(shape, "labels", ())) or ((shape.label,) if getattr(shape, "label", None) else ())


def _unlabelled(shape):
    return dataclasses.replace(shape, labels=()) if hasattr(shape, "labels") else \
        dataclasses.replace(shape, label=None)


def _zones(shape, role: PartRole) -> tuple:
    if role is not PartRole.FLEXURE:
        return ()
    far, length = 1e3, shape.total_length_mm
    return ((PROXIMAL_TAB, np.array([-far, -far, -far]), np.array([shape.tab_mm, far, far])),
            (DISTAL_TAB, np.array([length - shape.tab_mm, -far, -far]), np.array([far, far, far])))


def _regions(shape, role: PartRole, plain):
    """The fill regions of one shape, from those of its label-less shape (``plain``).

    A label is debossed 0.6 mm into a wall or a solid tab, deposited full, so it removes its
    own volume (:func:`fabgen.geometry.parts.label_cut`) from the walls of its zone. The
    parts of a finger that differ only in their labels (its middle links, its flexures) are
    then sliced once: weighing was about a third of the template's build.
    """
    from .geometry.fill import FillRegions
    from .geometry.parts import label_cut

    labels = _labels(shape)
    if not labels:
        return plain
    volume, moment = dict(plain.volume_mm3), {k: np.array(v) for k, v in plain.moment_mm4.items()}
    for label in labels:
        cut, centroid = label_cut(label)
        zone = next((name for name, low, high in _zones(shape, role)
                     if np.all(centroid >= low) and np.all(centroid <= high)), "")
        volume[zone, "wall"] -= cut
        moment[zone, "wall"] = moment[zone, "wall"] - cut * centroid
    return FillRegions(volume_mm3=volume, moment_mm4=moment, layers=plain.layers)


def _plain(shape):
    return _unlabelled(shape) if _labels(shape) else shape


@lru_cache(maxsize=16)
def _plain_regions(weighed: tuple) -> tuple:
    """The fill regions of each label-less ``(shape, role, rules_key)`` of ``weighed``, in order.

    One finger's shapes at once, sharing their layer splits (:func:`~fabgen.geometry.fill.
    printed_regions`): the template's base, link and tip share 45 of their 199 (measured). The
    split of each is a function of this whole tuple only, so a finger weighs the same whatever
    was weighed before it in the process (kept: a hand's equal fingers are weighed once).
    """
    from .geometry import build_flexure, build_link
    from .geometry.fill import FillRules, printed_regions

    splits: dict = {}
    out = []
    for shape, role, rules_key in weighed:
        part = build_flexure(shape, "weighed") if role is PartRole.FLEXURE else build_link(shape, "weighed")
        transform = print_transform(part.vertices_mm, orientation_of(shape))
        out.append(printed_regions(part.vertices_mm, part.faces, transform, FillRules(*rules_key),
                                   _zones(shape, role), splits))
    return tuple(out)


def _rules_key(fill: PrintFill) -> tuple:
    r = fill.rules
    return (r["layer_height_mm"], r["line_width_mm"], r["walls"], r["top_layers"],
            r["bottom_layers"], r["solid_below_area_mm2"], r["solid_margin_mm"])


def weigh_part(shape, role: PartRole, fill: PrintFill, plain) -> PartWeight:
    """A part's estimated weight (a flexure's three pieces at 100 % tabs) from ``plain``, the
    regions of its label-less shape (:func:`_plain_regions`)."""
    regions = _regions(shape, role, plain)
    if role is not PartRole.FLEXURE:
        whole = deposited(regions.volume_mm3, regions.moment_mm4, fill)
        return PartWeight(whole.mass_g, whole.com_mm, whole.filament_cm3, whole.mass_g, False)
    tabs = {PROXIMAL_TAB: 100.0, DISTAL_TAB: 100.0}
    pieces = {zone: deposited(regions.volume_mm3, regions.moment_mm4, fill, tabs, (zone,))
              for zone in (PROXIMAL_TAB, FREE, DISTAL_TAB)}
    whole = deposited(regions.volume_mm3, regions.moment_mm4, fill, tabs,
                      (PROXIMAL_TAB, FREE, DISTAL_TAB))
    return PartWeight(whole.mass_g, whole.com_mm, whole.filament_cm3, whole.mass_g, False, pieces)


def _measured(weight: PartWeight, grams: float | None) -> PartWeight:
    if grams is None:
        return weight
    ratio = grams / weight.mass_g if weight.mass_g > 0 else 0.0
    pieces = None if weight.pieces is None else {
        k: PieceMass(p.filament_cm3, p.mass_g * ratio, p.com_mm) for k, p in weight.pieces.items()}
    return PartWeight(grams, weight.com_mm, weight.filament_cm3, weight.estimated_g, True, pieces)


def _key(plan) -> str:
    return f"{'flexure' if plan.role is PartRole.FLEXURE else 'link'}-{plan.index:02d}"


def finger_weights(finger, plans, infill_pct, nozzle_mm: float, layer_height_mm: float) -> FingerWeights:
    """Every part of ``plans`` (:func:`fabgen.fabrication.plan_finger_parts`) weighed, the flexures at
    ``infill_pct`` (n,), and the bodies they make (module docstring)."""
    links = abs_link_fill(nozzle_mm)
    fills = [links if plan.role is not PartRole.FLEXURE else flexure_fill(
        float(infill_pct[plan.index - 1]), layer_height_mm, nozzle_mm) for plan in plans]
    weighed = [(_plain(plan.shape), plan.role, _rules_key(fill)) for plan, fill in zip(plans, fills)]
    distinct = tuple(dict.fromkeys(weighed))
    regions = dict(zip(distinct, _plain_regions(distinct)))
    parts = {}
    for plan, fill, key in zip(plans, fills, weighed):
        parts[plan.name] = _measured(weigh_part(plan.shape, plan.role, fill, regions[key]),
                                     finger.loads.measured_g(_key(plan)))
    return FingerWeights(parts=parts, masses=_bodies(plans, parts))


def _bodies(plans, parts: dict[str, PartWeight]) -> FingerMasses:
    """Links with the tabs they hold (the base's in the finger frame), and the free arcs."""
    link_plans = sorted((p for p in plans if p.role is not PartRole.FLEXURE), key=lambda p: p.index)
    flexure_plans = sorted((p for p in plans if p.role is PartRole.FLEXURE), key=lambda p: p.index)
    length = [p.shape.length_mm for p in link_plans]
    mass = [parts[p.name].mass_g for p in link_plans]
    moment = [parts[p.name].mass_g * np.asarray(parts[p.name].com_mm) for p in link_plans]
    arcs = []
    for plan in flexure_plans:
        i, pieces, shape = plan.index, parts[plan.name].pieces, plan.shape
        tab_in = pieces[PROXIMAL_TAB]  # in link i - 1's distal pocket
        mass[i - 1] += tab_in.mass_g
        moment[i - 1] = moment[i - 1] + tab_in.mass_g * (
            np.asarray(tab_in.com_mm) + [length[i - 1] - shape.tab_mm, 0.0, 0.0])
        tab_out = pieces[DISTAL_TAB]  # in link i's proximal pocket
        mass[i] += tab_out.mass_g
        moment[i] = moment[i] + tab_out.mass_g * (
            np.asarray(tab_out.com_mm) - [shape.length_mm + shape.tab_mm, 0.0, 0.0])
        arcs.append(pieces[FREE].mass_g)
    com = np.array([m / w if w > 0 else np.zeros(3) for m, w in zip(moment, mass)])
    com[0, 0] -= length[0]  # the base is fixed: its centre of mass in the finger frame
    return FingerMasses(link_mass_g=np.array(mass), link_com_mm=com, arc_mass_g=np.array(arcs))

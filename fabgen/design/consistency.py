"""Whether a finger's parts can be built and pass the build's own checks, decided before any mesh.

Issue 14 §3: a design either builds with every check passing, or is refused
with one line naming the field. What the build and ``fabgen validate`` would
find on the meshes is refused here from the same rules:

- :func:`check_module`: the relations between one module's fields and the
  walls of at least ``checks.min_wall_mm`` that the ``wall.*`` checks measure
  (the printer's rules, whole layers and the bed, are :mod:`.printer`'s);
- :func:`check_finger` (at load): the values that must be the same along a
  finger, the channel clearance a tendon needs to pass its faceted bore (the
  ``tendon.path`` check), and every link's :class:`~fabgen.geometry.shapes.LinkShape`
  for the routing the design fixes;
- :func:`check_routed` (at solve, once ``routing: auto`` has picked each
  joint's side): the links whose channel crosses the mid-plane.

A link's problem is named by the design field that fixes it first, with the
smallest (or largest) value that works, found by searching that field with the
same checks (:func:`_working_value`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Sequence

from ..enums import ChannelKind
from ..errors import DesignError
from ..geometry.shapes import (CIRCULAR_SEGMENTS, LinkShape, channel_bore_radius_mm,
                               channel_sides)
from .records import LIMITS, NON_NEGATIVE, FingerSpec, ModuleSpec

#: a LinkShape parameter -> the design field (part, name) that sets it
DESIGN_FIELD = {
    "length_mm": ("link", "length_mm"), "height_mm": ("link", "height_mm"),
    "width_mm": ("link", "width_mm"), "pocket_clearance_mm": ("link", "pocket_clearance_mm"),
    "flexure_thickness_mm": ("flexure", "thickness_mm"), "flexure_width_mm": ("flexure", "width_mm"),
    "tab_mm": ("flexure", "tab_mm"), "tendon_offset_mm": ("tendon", "offset_mm"),
    "channel_diameter_mm": ("tendon", "clearance_mm"), "chamfer_mm": ("tendon", "chamfer_mm"),
    "anchor_diameter_mm": ("tendon", "anchor_diameter_mm"),
    "anchor_depth_mm": ("tendon", "anchor_depth_mm"),
}
#: fields one tendon fixes for the whole finger, and why
SAME_ALONG_FINGER = {
    "diameter_mm": "one tendon runs through every link",
    "offset_mm": ("the tendon crosses each flexure from one link's channel to the next, and eq. (10) "
                  "holds only when both channel mouths are at the same offset h"),
}


#: how far the TPU plate's tab modifiers stay inside a flexure's faces (``fabgen.export.plate.TAB_INSET_MM``;
#: design may not import export, so it is restated and tests/test_refusals.py keeps the two equal)
TAB_INSET_MM = 0.01


def check_module(m: ModuleSpec, where: str, min_wall_mm: float, tip: bool = True) -> None:
    """Relations between one module's fields that the geometry needs, walls of at least ``min_wall_mm``.

    ``tip``: the module may be a finger's tip, whose link holds the tendon's
    anchor pocket (the defaults and a finger's ``module`` may be; an entry of a
    ``modules`` list only when it is the last).
    """
    f, k, t = m.flexure, m.link, m.tendon
    for key in ("length_mm", "tab_mm", "thickness_mm", "width_mm"):
        if getattr(f, key) <= 2 * TAB_INSET_MM:
            raise DesignError(f"{where}.flexure.{key}", (
                f"must be more than {2 * TAB_INSET_MM:g} mm (the TPU plate's tab modifiers stay "
                f"{TAB_INSET_MM:g} mm inside the flexure's faces), got {getattr(f, key):g}"))
    if f.width_mm + 2 * k.pocket_clearance_mm >= k.width_mm:
        raise DesignError(f"{where}.link.width_mm", (
            f"must exceed the flexure pocket ({f.width_mm:g} + 2 × {k.pocket_clearance_mm:g} mm), "
            f"got {k.width_mm:g}"))
    if f.thickness_mm / 2 + k.pocket_clearance_mm >= t.offset_mm - t.channel_diameter_mm / 2:
        raise DesignError(f"{where}.tendon.offset_mm", (
            f"the tendon channel must clear the flexure pocket: need > "
            f"{f.thickness_mm / 2 + k.pocket_clearance_mm + t.channel_diameter_mm / 2:g}, "
            f"got {t.offset_mm:g}"))
    if t.offset_mm + t.channel_diameter_mm / 2 + t.chamfer_mm >= k.height_mm / 2:
        raise DesignError(f"{where}.link.height_mm", (
            f"must leave a wall outside the tendon channel: need > "
            f"{2 * (t.offset_mm + t.channel_diameter_mm / 2 + t.chamfer_mm):g}, got {k.height_mm:g}"))
    if tip:
        _check_anchor(m, where)
    _check_clearance(m, where, ChannelKind.STRAIGHT)
    if k.length_mm <= 2 * (f.tab_mm + k.pocket_clearance_mm):
        raise DesignError(f"{where}.link.length_mm", (
            f"must be longer than two flexure pockets (2 × {f.tab_mm + k.pocket_clearance_mm:g} mm),"
            f" got {k.length_mm:g}"))
    walls = [
        ("link.width_mm", (k.width_mm - f.width_mm) / 2 - k.pocket_clearance_mm,
         "the wall beside the flexure pocket"),
        ("link.height_mm", k.height_mm / 2 - t.offset_mm - t.channel_diameter_mm / 2,
         "the wall outside the tendon channel"),
        ("tendon.offset_mm", t.offset_mm - t.channel_diameter_mm / 2 - t.chamfer_mm
         - f.thickness_mm / 2 - k.pocket_clearance_mm,
         "the wall between the tendon channel's mouth and the flexure pocket"),
        ("link.width_mm", k.width_mm / 2 - t.channel_diameter_mm / 2, "the wall beside the tendon channel"),
    ]
    if tip:
        walls += [
            ("tendon.anchor_diameter_mm", k.height_mm / 2 - t.offset_mm - t.anchor_diameter_mm / 2,
             "the wall outside the tip's anchor pocket"),
            ("link.width_mm", k.width_mm / 2 - t.anchor_diameter_mm / 2,
             "the wall beside the tip's anchor pocket"),
        ]
    for field, wall, what in walls:
        if wall < min_wall_mm:
            raise DesignError(f"{where}.{field}", (
                f"{what} is {wall:.3g} mm, thinner than checks.min_wall_mm = {min_wall_mm:g}"))


def _check_anchor(m: ModuleSpec, where: str) -> None:
    k, t = m.link, m.tendon
    if t.anchor_diameter_mm <= t.channel_diameter_mm:
        raise DesignError(f"{where}.tendon.anchor_diameter_mm", (
            f"must exceed the channel diameter {t.channel_diameter_mm:g}, got {t.anchor_diameter_mm:g}"))
    if t.offset_mm + t.anchor_diameter_mm / 2 >= k.height_mm / 2:
        raise DesignError(f"{where}.tendon.anchor_diameter_mm", (
            f"the anchor pocket breaks through the link: need < "
            f"{k.height_mm - 2 * t.offset_mm:g}, got {t.anchor_diameter_mm:g}"))
    if t.anchor_depth_mm >= k.length_mm:
        raise DesignError(f"{where}.tendon.anchor_depth_mm", (
            f"must be shorter than the link ({k.length_mm:g}), got {t.anchor_depth_mm:g}"))


# ---------------------------------------------------------------- a finger's links

def _location(finger: FingerSpec, module: int) -> str:
    """Where module ``module`` (0-based) of ``finger`` is set in the design file."""
    fields = getattr(finger, "module_fields", ())
    return fields[module] if fields else f"{finger.field}.module"


def link_shape_fields(finger: FingerSpec, sides: Sequence[int]) -> list[tuple[str, dict]]:
    """Each link's file stem and its :class:`LinkShape` fields (as fabrication's ``plan_parts``).

    Link 0 is the base (the finger's ``module.link``, module 1's tendon), link
    ``i`` module ``i``'s, the last the tip with the tendon's anchor.
    """
    n, section = finger.n_joints, finger.modules[0].flexure
    out = []
    for i in range(n + 1):
        link = finger.base_link if i == 0 else finger.modules[i - 1].link
        tendon = finger.modules[max(i - 1, 0)].tendon
        entry, exit_ = channel_sides(sides, i)
        values = dict(
            length_mm=link.length_mm, height_mm=link.height_mm, width_mm=link.width_mm,
            flexure_thickness_mm=section.thickness_mm, flexure_width_mm=section.width_mm,
            tab_mm=section.tab_mm, pocket_clearance_mm=link.pocket_clearance_mm,
            tendon_offset_mm=tendon.offset_mm, channel_diameter_mm=tendon.channel_diameter_mm,
            chamfer_mm=tendon.chamfer_mm, entry_side=entry, exit_side=exit_,
            has_proximal_pocket=i > 0, has_distal_pocket=i < n, has_anchor=i == n,
            anchor_diameter_mm=tendon.anchor_diameter_mm, anchor_depth_mm=tendon.anchor_depth_mm)
        kind = "base" if i == 0 else "tip" if i == n else \
            ("straight" if entry == exit_ else "crossing")
        out.append((f"link-{i:02d}-{kind}", values))
    return out


def _sides_at_load(finger: FingerSpec) -> tuple[int, ...]:
    """The routing the design fixes; ``auto`` joints as straight (a switched straight link is its mirror)."""
    return tuple(-1 if r == "switched" else 1 for r in finger.routing)


def check_finger(finger: FingerSpec, min_wall_mm: float) -> None:
    """At load: what must be the same along the finger, each channel's clearance, every link's shape."""
    first = finger.modules[0].tendon
    for i, m in enumerate(finger.modules[1:], start=1):
        for key, why in SAME_ALONG_FINGER.items():
            if getattr(m.tendon, key) != getattr(first, key):
                raise DesignError(f"{_location(finger, i)}.tendon.{key}", (
                    f"must be the same along the finger ({why}): {getattr(m.tendon, key):g} here, "
                    f"{getattr(first, key):g} in the first module"))
    _check_links(finger, _sides_at_load(finger), min_wall_mm)


def check_routed(finger: FingerSpec, sides: Sequence[int], min_wall_mm: float) -> None:
    """At solve, once every joint's side is known: the links whose channel crosses the mid-plane."""
    sides = tuple(int(s) for s in sides)
    for i, (stem, values) in enumerate(link_shape_fields(finger, sides)):
        if values["entry_side"] != values["exit_side"]:
            _check_clearance(finger.modules[i - 1], _location(finger, i - 1), ChannelKind.CROSSING, stem)
    _check_links(finger, sides, min_wall_mm)


def min_clearance_mm(tendon_diameter_mm: float, kind: ChannelKind) -> float:
    """Smallest ``tendon.clearance_mm`` whose bore passes the tendon (:func:`channel_bore_radius_mm`)."""
    unit = channel_bore_radius_mm(2.0, kind)  # bore radius per unit of channel radius
    return tendon_diameter_mm / unit - tendon_diameter_mm


def _check_clearance(m: ModuleSpec, where: str, kind: ChannelKind, stem: str = "") -> None:
    """The channel must pass the tendon: ``tendon.clearance_mm`` of at least :func:`min_clearance_mm`."""
    t = m.tendon
    need = min_clearance_mm(t.diameter_mm, kind)
    if t.clearance_mm >= need:
        return
    bore = (f"the {CIRCULAR_SEGMENTS}-sided bore of a straight channel" if kind is ChannelKind.STRAIGHT
            else f"{stem}'s crossing channel, a tube of faceted spheres,")
    raise DesignError(f"{where}.tendon.clearance_mm", (
        f"a {t.diameter_mm:g} mm tendon needs at least {_rounded(need, up=True):g} mm to pass {bore} "
        f"without touching it (the tendon.path check), got {t.clearance_mm:g}"))


def _link_failure(finger: FingerSpec, sides: Sequence[int], min_wall_mm: float):
    """The first (module check or link shape) problem of ``finger``, as (link index, problem), or None."""
    last = finger.n_joints - 1
    first = finger.modules[0]
    base = dataclasses.replace(first, link=finger.base_link)  # the base: the finger's link, module 1's tendon
    for i, m in [(0, base)] + list(enumerate(finger.modules)):
        try:
            where = f"{finger.field}.module" if m is base else _location(finger, i)
            check_module(m, where, min_wall_mm, tip=i == last and m is not base)
        except DesignError as error:
            return None, error
    for i, (stem, values) in enumerate(link_shape_fields(finger, sides)):
        problems = LinkShape.problems_of(**values)
        if problems:
            return i, (stem, problems[0])
    return None


def _check_links(finger: FingerSpec, sides: Sequence[int], min_wall_mm: float) -> None:
    failure = _link_failure(finger, sides, min_wall_mm)
    if failure is None:
        return
    index, problem = failure
    if index is None:
        raise problem
    stem, link_problem = problem
    module = max(index - 1, 0)
    names = [p for p in link_problem.parameters if p in DESIGN_FIELD]
    if not names:
        raise DesignError(f"{_location(finger, module)}", f"{stem}: {link_problem.message}")
    fixes = []
    for parameter in names[:2]:
        part, key = DESIGN_FIELD[parameter]
        where = _field_location(finger, index, part)
        fixes.append((f"{where}.{part}.{key}", part, key,
                      _working_value(finger, sides, min_wall_mm, index, part, key)))
    field, part, key, (bound, value) = fixes[0]
    text = f"{stem}: {link_problem.message}; " + _fix_text(f"{part}.{key}", bound, value)
    if len(fixes) > 1 and fixes[1][3][1] is not None:
        _, part2, key2, (bound2, value2) = fixes[1]
        text += f" (or {_fix_text(f'{part2}.{key2}', bound2, value2)})"
    raise DesignError(field, text)


def _fix_text(name: str, bound: str, value: float | None) -> str:
    if value is None:
        return f"no {name} in its range works"
    return f"the {bound} {name} that works is {value:g}"


def _per_module(finger: FingerSpec) -> bool:
    """Whether the finger's modules come from a ``modules`` list (each set in its own entry)."""
    fields = getattr(finger, "module_fields", ())
    return bool(fields) and fields[0] != f"{finger.field}.module"


def _field_location(finger: FingerSpec, link: int, part: str) -> str:
    """Where the value of ``part`` that link ``link`` uses is set."""
    if part == "flexure" or (part == "link" and link == 0):
        return f"{finger.field}.module"  # one section per finger; the base link is the finger's
    return _location(finger, max(link - 1, 0))


def _spec(finger: FingerSpec, link: int, part: str):
    """The record (flexure, link or tendon) that link ``link`` takes ``part`` from."""
    if part == "link" and link == 0:
        return finger.base_link
    return getattr(finger.modules[max(link - 1, 0)], part)


def _replaced(finger: FingerSpec, link: int, part: str, key: str, value: float) -> FingerSpec:
    """``finger`` with ``part.key`` set to ``value`` where :func:`_field_location` says it is set."""
    def swap(module: ModuleSpec) -> ModuleSpec:
        return dataclasses.replace(module, **{part: dataclasses.replace(getattr(module, part), **{key: value})})

    everywhere = part == "flexure" or not _per_module(finger)
    target = max(link - 1, 0) if not (part == "link" and link == 0) else None
    modules = tuple(swap(m) if everywhere or i == target else m for i, m in enumerate(finger.modules))
    base = finger.base_link
    if part == "link" and (link == 0 or everywhere):
        base = dataclasses.replace(base, **{key: value})
    return dataclasses.replace(finger, modules=modules, base_link=base)


def _working_value(finger: FingerSpec, sides, min_wall_mm: float, link: int, part: str,
                   key: str) -> tuple[str, float | None]:
    """The value of ``part.key`` nearest its current one at which every check of the finger passes.

    Searched on a geometric grid across the field's range, then bisected
    (every rule is monotone in one field near the boundary); the result is
    rounded outward to 4 significant digits and checked again.
    """
    current = getattr(_spec(finger, link, part), key)
    low, high = LIMITS.clearance_mm if key in NON_NEGATIVE else LIMITS.length_mm

    def works(value: float) -> bool:
        return _link_failure(_replaced(finger, link, part, key, value), sides, min_wall_mm) is None

    for bound, end in (("smallest", high), ("largest", low)):
        good = next((v for v in _grid(current, end) if works(v)), None)
        if good is None:
            continue
        bad = current
        for _ in range(50):
            mid = 0.5 * (bad + good)
            bad, good = (bad, mid) if works(mid) else (mid, good)
        rounded = _rounded(good, up=bound == "smallest")
        return bound, rounded if low <= rounded <= high and works(rounded) else good
    return "smallest", None


def _grid(start: float, end: float, points: int = 48) -> list[float]:
    """Values from ``start`` (excluded) to ``end`` (included), geometrically spaced where possible."""
    if start > 0 and end > 0:
        ratio = (end / start) ** (1 / points)
        return [start * ratio ** i for i in range(1, points + 1)]
    return [start + (end - start) * i / points for i in range(1, points + 1)]


def _rounded(value: float, up: bool) -> float:
    """``value`` rounded to 4 significant digits, up or down."""
    if value == 0 or not math.isfinite(value):
        return value
    step = 10.0 ** (math.floor(math.log10(abs(value))) - 3)
    rounder: Callable[[float], float] = math.ceil if up else math.floor
    return rounder(value / step - (1e-9 if up else -1e-9)) * step


__all__ = ["DESIGN_FIELD", "SAME_ALONG_FINGER", "check_finger", "check_module", "check_routed",
           "link_shape_fields", "min_clearance_mm"]

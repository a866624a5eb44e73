"""design.yaml's ``assembly`` block: how the printed parts go together (all fields optional).

::

    assembly:
      fit:                  # clearance per side of a flexure tab in a link pocket, per axis
        thickness_clearance_mm: 0     # across the 2.5 mm thickness: a zero fit (negative: interference)
        width_clearance_mm: 0.15      # across the width: a slip fit
        depth_clearance_mm: 0.3       # pocket deeper than the tab (the pin, not the floor, locates it)
      pin: {enabled: true, diameter_mm: 1.75, clearance_mm: 0.15}   # a length of 1.75 mm filament
      channel: {min_bend_radius_mm: 5}        # the crossing channel's arcs
      labels: {enabled: true, depth_mm: 0.6}  # joint number and infill on each flexure, index on each link
      mount: {screw: M3, count: 2, spacing_mm: 15, plate_mm: 3, exit_radius_mm: 5}
      tip: {termination: knot, knot_diameter_mm: 3}   # or termination: crimp, crimp_diameter_mm, crimp_length_mm
      tendon: {material: braided UHMWPE (Dyneema), actuator_allowance_mm: 100, termination_allowance_mm: 30}
      coupon: true          # write the fit-test pocket and tab

The README explains the defaults. The records here are what the design file
says; where each feature goes on each part is :mod:`fabgen.geometry.layout`'s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..enums import Termination
from ..errors import DesignError

# .fields is imported where it is used: it reads .records, which holds AssemblySpec as Design's default

#: the screws the mount knows (ISO metric; fabgen.geometry.features.SCREWS holds their sizes)
SCREW_NAMES = ("M2", "M2.5", "M3", "M4")
MATERIAL_CHARS = 60


@dataclass(frozen=True)
class FitSpec:
    thickness_clearance_mm: float = 0.0
    width_clearance_mm: float = 0.15
    depth_clearance_mm: float = 0.3


@dataclass(frozen=True)
class PinSpec:
    enabled: bool = True
    diameter_mm: float = 1.75
    clearance_mm: float = 0.15  # the hole is this much wider than the pin (on the diameter)


@dataclass(frozen=True)
class ChannelSpec:
    min_bend_radius_mm: float = 5.0


@dataclass(frozen=True)
class LabelSpec:
    enabled: bool = True
    depth_mm: float = 0.6


@dataclass(frozen=True)
class MountSpec:
    screw: str = "M3"
    count: int = 2
    spacing_mm: float | None = None  # None: as wide as the base allows
    plate_mm: float = 3.0  # the user's mount plate, which the screws pass first
    exit_radius_mm: float = 5.0  # the rounded tendon exit's arc


@dataclass(frozen=True)
class TipSpec:
    termination: Termination = Termination.KNOT
    knot_diameter_mm: float | None = None  # None: 3 × the tendon's diameter (an overhand knot)
    crimp_diameter_mm: float = 2.0
    crimp_length_mm: float = 4.0


@dataclass(frozen=True)
class LineSpec:
    material: str = "braided UHMWPE (Dyneema)"
    actuator_allowance_mm: float = 100.0  # from the base to the actuator and onto its spool
    termination_allowance_mm: float | None = None  # None: 30 mm for a knot, 20 mm for a crimp


@dataclass(frozen=True)
class AssemblySpec:
    fit: FitSpec = FitSpec()
    pin: PinSpec = PinSpec()
    channel: ChannelSpec = ChannelSpec()
    labels: LabelSpec = LabelSpec()
    mount: MountSpec = MountSpec()
    tip: TipSpec = TipSpec()
    tendon: LineSpec = LineSpec()
    coupon: bool = True

    def knot_diameter_mm(self, tendon_diameter_mm: float) -> float:
        """The stopper knot's size: as given, or 3 × the line (field facts: 2.5-3 mm in 1 mm line)."""
        given = self.tip.knot_diameter_mm
        return 3.0 * tendon_diameter_mm if given is None else given

    @property
    def termination_allowance_mm(self) -> float:
        given = self.tendon.termination_allowance_mm
        if given is not None:
            return given
        return 30.0 if self.tip.termination is Termination.KNOT else 20.0


#: where each field's range comes from: (low, high, low open) in mm
RANGES = {
    "fit.thickness_clearance_mm": (-0.1, 1.0, False),
    "fit.width_clearance_mm": (0.0, 1.0, False),
    "fit.depth_clearance_mm": (0.0, 2.0, False),
    "pin.diameter_mm": (0.5, 5.0, False),
    "pin.clearance_mm": (0.0, 1.0, False),
    "channel.min_bend_radius_mm": (0.5, 100.0, False),
    "labels.depth_mm": (0.2, 2.0, False),
    "mount.spacing_mm": (1.0, 500.0, False),
    "mount.plate_mm": (0.0, 100.0, False),
    "mount.exit_radius_mm": (0.5, 100.0, False),
    "tip.knot_diameter_mm": (0.5, 50.0, False),
    "tip.crimp_diameter_mm": (0.5, 50.0, False),
    "tip.crimp_length_mm": (0.5, 100.0, False),
    "tendon.actuator_allowance_mm": (0.0, 10000.0, False),
    "tendon.termination_allowance_mm": (0.0, 1000.0, False),
}


def _flag(value: Any, where: str) -> bool:
    from .fields import shown

    if not isinstance(value, bool):
        raise DesignError(where, f"must be true or false, got {shown(value)}")
    return value


def _material(value: Any, where: str) -> str:
    from .fields import quoted, shown

    if not isinstance(value, str) or not value.strip() or len(value) > MATERIAL_CHARS \
            or not value.isprintable():
        raise DesignError(where, f"must name the line in at most {MATERIAL_CHARS} printable characters, "
                                 f"got {quoted(value) if isinstance(value, str) else shown(value)}")
    return value.strip()


def _block(cls, raw: Any, where: str, name: str):
    """A record of ``cls`` with the fields ``raw`` gives (each checked by its kind)."""
    from .fields import choice, count, mapping, number, quoted, shown

    base = cls()
    names = tuple(f.name for f in dataclasses.fields(cls))
    raw = mapping(raw, where, names)
    values = {}
    for key, value in raw.items():
        field, path = f"{where}.{key}", f"{name}.{key}"
        current = getattr(base, key)
        if path in RANGES:
            low, high, low_open = RANGES[path]
            values[key] = number(value, field, low, high, low_open=low_open, unit=" mm")
        elif isinstance(current, bool):
            values[key] = _flag(value, field)
        elif key == "screw":
            if not isinstance(value, str) or value not in SCREW_NAMES:
                got = quoted(value) if isinstance(value, str) else shown(value)
                raise DesignError(field, f"must be one of {', '.join(SCREW_NAMES)}, got {got}")
            values[key] = value
        elif key == "count":
            values[key] = count(value, field, 1, 2, "screws")
        elif key == "termination":
            values[key] = choice(value, field, Termination)
        elif key == "material":
            values[key] = _material(value, field)
        else:  # pragma: no cover - every field has a kind above
            raise AssertionError(path)
    return dataclasses.replace(base, **values)


def parse_assembly(raw: Any) -> AssemblySpec:
    """The ``assembly`` block (every field optional; unknown fields refused, naming them)."""
    from .fields import mapping

    blocks = {"fit": FitSpec, "pin": PinSpec, "channel": ChannelSpec, "labels": LabelSpec,
              "mount": MountSpec, "tip": TipSpec, "tendon": LineSpec}
    raw = mapping(raw, "assembly", tuple(blocks) + ("coupon",))
    values = {key: _block(cls, raw.get(key), f"assembly.{key}", key) for key, cls in blocks.items()}
    coupon = _flag(raw.get("coupon", True), "assembly.coupon")
    return AssemblySpec(**values, coupon=coupon)


#: fields that moved into ``assembly`` (a design that still gives them is told where they went)
MOVED = {
    ("link", "pocket_clearance_mm"): "assembly.fit (thickness_clearance_mm, width_clearance_mm, "
                                     "depth_clearance_mm: a clearance per axis)",
    ("tendon", "anchor_diameter_mm"): "assembly.tip (termination: knot or crimp sizes the tip's pocket)",
    ("tendon", "anchor_depth_mm"): "assembly.tip (termination: knot or crimp sizes the tip's pocket)",
}


def refuse_moved(raw: Any, where: str) -> None:
    """Refuse a module block (``module``, an entry of ``modules``) that gives a field that moved."""
    if not isinstance(raw, dict):
        return
    for (part, key), home in MOVED.items():
        block = raw.get(part)
        if isinstance(block, dict) and key in block:
            raise DesignError(f"{where}.{part}.{key}", f"moved to {home}")


__all__ = ["AssemblySpec", "ChannelSpec", "FitSpec", "LabelSpec", "LineSpec", "MountSpec", "PinSpec",
           "SCREW_NAMES", "TipSpec", "parse_assembly", "refuse_moved"]

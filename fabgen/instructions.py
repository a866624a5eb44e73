"""The bill of materials and the numbered assembly steps of one finger, as manifest records.

Written from what the build decided (the parts' shapes, the plates, the
tendon's cut length, the ruler check), so the sheet and the manifest say the
same thing. Each step names the drawing of ``assembly.html`` that shows it.
"""

from __future__ import annotations

import math
from collections import Counter

from .design.assembly import AssemblySpec
from .enums import PartRole, Side, Termination
from .geometry.features import Mount
from .geometry.shapes import FlexureShape, LinkShape
from .manifest import AssemblyStep, BomItem, PartRecord, PlateRecord, RulerCheck, TendonRecord

ROLE_TEXT = {PartRole.BASE: "base link (mounts to your hand or arm)", PartRole.LINK: "link",
             PartRole.TIP: "tip link (holds the tendon's end)", PartRole.FLEXURE: "flexure (the joint's spring)",
             PartRole.COUPON: "fit-test coupon"}


def _printed(part: PartRecord, plates: dict[str, str]) -> BomItem:
    shape = part.shape
    text = ROLE_TEXT[part.role]
    if part.role is PartRole.LINK and isinstance(shape, LinkShape) and shape.entry_side != shape.exit_side:
        text = "crossing link (its channel changes side; prints on its side)"
    if isinstance(shape, FlexureShape) and shape.labels:
        text += f", labelled {shape.labels[0].text} and {shape.labels[1].text}"
    elif isinstance(shape, LinkShape) and shape.label is not None:
        text += f", labelled {shape.label.text}"
    return BomItem(item=part.stem, kind="printed", quantity=1, description=text, material=str(part.material),
                   plate=plates.get(part.stem), infill_pct=part.infill_pct, print_time_s=None, length_mm=None)


def bill_of_materials(parts: tuple[PartRecord, ...], plates: tuple[PlateRecord, ...], tendon: TendonRecord,
                      assembly: AssemblySpec) -> tuple[BomItem, ...]:
    """Every printed part (with its plate), the pins, the screws and nuts, the tendon (and its sleeve)."""
    # its own material's plate, PrusaSlicer's file (the first that holds it): the multi-material
    # plate and the Orca/Cura files hold the same parts
    ordered = sorted(plates, key=lambda p: ("+" in p.material, p.layout != "prusaslicer"))
    on_plate: dict[str, str] = {}
    for plate in ordered:
        for o in plate.objects:
            on_plate.setdefault(o.name, plate.file)
    items = [_printed(p, on_plate) for p in parts]
    links = [p.shape for p in parts if p.role in (PartRole.BASE, PartRole.LINK, PartRole.TIP)]
    pins = Counter(round(s.height_mm, 3) for s in links if s.pins is not None for _ in range(s.pocket_count))
    for length, count in sorted(pins.items()):
        d = next(s.pins.pin_diameter_mm for s in links if s.pins is not None)
        items.append(BomItem(item="pin", kind="pin", quantity=count,
                             description=f"{d:g} mm filament (ABS or PLA), cut to {length:g} mm",
                             material="filament", plate=None, infill_pct=None, print_time_s=None,
                             length_mm=float(length)))
    mount = next((s.mount for s in links if s.mount is not None), None)
    if mount is not None:
        items += [BomItem(item="screw", kind="screw", quantity=len(mount.positions_z_mm),
                          description=f"{mount.screw} × {mount.screw_length_mm:g} socket head cap screw (ISO 4762)",
                          material="steel", plate=None, infill_pct=None, print_time_s=None,
                          length_mm=mount.screw_length_mm),
                  BomItem(item="nut", kind="nut", quantity=len(mount.positions_z_mm),
                          description=f"{mount.screw} hex nut (ISO 4032)", material="steel", plate=None,
                          infill_pct=None, print_time_s=None, length_mm=None)]
    items.append(BomItem(item="tendon", kind="tendon", quantity=1,
                         description=f"{tendon.material}, {tendon.diameter_mm:g} mm, cut to "
                                     f"{tendon.cut_length_mm:.0f} mm", material=tendon.material, plate=None,
                         infill_pct=None, print_time_s=None, length_mm=tendon.cut_length_mm))
    if tendon.termination is Termination.CRIMP:
        items.append(BomItem(item="crimp sleeve", kind="sleeve", quantity=1,
                             description=f"crimp sleeve {assembly.tip.crimp_diameter_mm:g} mm × "
                                         f"{assembly.tip.crimp_length_mm:g} mm", material="copper or aluminium",
                             plate=None, infill_pct=None, print_time_s=None,
                             length_mm=assembly.tip.crimp_length_mm))
    return tuple(items)


def _joined(numbers, word: str = "") -> str:
    """``joint 1``, ``joints 2, 3`` (or ``none``)."""
    numbers = list(numbers)
    if not numbers:
        return f"no {word}s" if word else "none"
    listed = ", ".join(str(n) for n in numbers)
    return f"{word}{'s' if len(numbers) > 1 else ''} {listed}" if word else listed


def assembly_steps(parts: tuple[PartRecord, ...], sides: tuple[Side, ...], tendon: TendonRecord,
                   ruler: RulerCheck, assembly: AssemblySpec) -> tuple[AssemblyStep, ...]:
    """The numbered steps, each with the drawing that shows it."""
    links = sorted((p for p in parts if p.role in (PartRole.BASE, PartRole.LINK, PartRole.TIP)),
                   key=lambda p: p.module)
    flexures = sorted((p for p in parts if p.role is PartRole.FLEXURE), key=lambda p: p.module)
    coupons = [p for p in parts if p.role is PartRole.COUPON]
    pins = links[0].shape.pins
    steps = []

    def step(title: str, text: str, used, drawing: str) -> None:
        steps.append(AssemblyStep(number=len(steps) + 1, title=title, text=text,
                                  parts=tuple(p.stem for p in used), drawing=drawing))

    pin_text = f" A {pins.pin_diameter_mm:g} mm filament pin must pass its holes." if pins else ""
    if coupons:
        step("Check the fit first",
             "Print the coupon's pocket in ABS (standing on its open face, as the links print) and its tab in "
             "TPU (flat). Push the tab into the pocket: across its thickness it should need a firm push, "
             f"across its width it should slide.{pin_text} Too tight: raise assembly.fit's clearance on that "
             "axis by 0.05 mm and rebuild; loose: lower it.", coupons, "coupon")
    order = "; ".join(f"joint {f.module}: flexure {f.shape.labels[0].text if f.shape.labels else f.module} "
                      f"({f.infill_pct:g} %) from link {f.module - 1} to link {f.module}" for f in flexures)
    step("Flexures into their joints",
         "The number on a flexure's tab is its joint, the percentage on its other tab its infill. Joint 1 is "
         "next to the base (link 0). Lay the links in order, numbered faces up, arrows toward the tip. Push "
         f"each flexure's numbered tab into the link before it and its other tab into the link after it: "
         f"{order}.", links + flexures, "flexures")
    if pins:
        length = ", ".join(f"{p.shape.height_mm:g}" for p in links[:1])
        step("Pin every pocket",
             f"Push a {pins.pin_diameter_mm:g} mm filament pin, cut to {length} mm, across each link through its "
             f"pin hole and the flexure tab inside ({2 * len(flexures)} pins). Trim them flush. The flexure's "
             "second hole stays empty: it lets the flexure go in either way up.", links + flexures, "pins")
    crossing = [p.module for p in links if p.channel is not None and p.channel.value == "crossing"]
    straight = [i + 1 for i, s in enumerate(sides) if s is Side.STRAIGHT]
    switched = [i + 1 for i, s in enumerate(sides) if s is Side.SWITCHED]
    step("Check the tendon's side at each joint",
         f"The tendon runs on the straight side (+y, the side the finger curls to) at {_joined(straight, 'joint')} "
         f"and on the switched side (-y) at {_joined(switched, 'joint')}. Crossing links (their channel changes "
         f"side): {_joined(crossing)}. Hold the finger straight and look through each channel into the next.",
         links, "routing")
    mount: Mount | None = links[0].shape.mount
    if mount is not None:
        face = "-y" if mount.slot_side < 0 else "+y"
        guide = links[0].shape.exit_guide
        exit_text = (f" The tendon leaves through the rounded exit: lead it to your actuator within "
                     f"{math.degrees(guide.angle_rad):.0f}° of the finger's axis." if guide else "")
        step("Mount the base",
             f"Slide a {mount.screw} nut into each trap through its slot in the base's {face} face (the side away "
             f"from the tendon). Screw the base to your mount with {len(mount.positions_z_mm)} × "
             f"{mount.screw} × {mount.screw_length_mm:g} screws through a {assembly.mount.plate_mm:g} mm plate."
             + exit_text, links[:1], "mount")
    if tendon.termination is Termination.KNOT:
        knot = assembly.knot_diameter_mm(tendon.diameter_mm)
        end = (f"Tie an overhand stopper knot (about {knot:g} mm) near one end and trim its tail to 2 mm; "
               "the knot sits in the counterbore on the tip's distal face.")
    else:
        end = (f"Crimp a {assembly.tip.crimp_diameter_mm:g} × {assembly.tip.crimp_length_mm:g} mm sleeve on "
               "one end; it sits in the counterbore on the tip's distal face.")
    step("Thread and terminate the tendon",
         f"Cut {tendon.cut_length_mm:.0f} mm of {tendon.material}, {tendon.diameter_mm:g} mm. {end} Thread the "
         "other end from the tip through every link to the base (a drop of glue stiffens it) and out of the "
         "base's exit, and pull until the end sits in its counterbore.", links, "threading")
    masses = "; ".join(f"{p.mass_g:.0f} g ({p.force_n:.3g} N): x = {p.fingertip_mm[0]:.1f}, "
                       f"y = {p.fingertip_mm[1]:.1f} mm, within {p.tolerance_mm:.1f} mm of its band"
                       for p in ruler.points)
    step("Check it with a ruler", f"{ruler.setup} Expected: {masses}. Print the drawing at 100 % (landscape) to "
         "lay the finger on it.", links, "ruler")
    return tuple(steps)

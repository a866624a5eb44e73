"""What the instruction sheet and the measurement templates say, from the coupon manifest.

The sheet (:func:`instruction_sheet`, laid out by
:mod:`fabgen.export.calibration_sheet`) and the two CSV templates the user
fills in: ``measurements.csv`` (one row per planned reading, the angle left
empty) and ``friction.csv``.
"""

from __future__ import annotations

from ..export.calibration_sheet import MarkerPair, Sheet, SheetSection, SheetTable
from ..export.calibration_table import export_csv
from ..manifest.coupons import CouponManifest

MEASUREMENT_COLUMNS = ("coupon_id", "infill_pct", "arm_mm", "mass_g", "angle_deg", "direction", "hold_s")
FRICTION_COLUMNS = ("channel", "wrap_deg", "mass_g", "pull_g")
HOLD_S = (30, 60)
"""How long to wait after each step before reading the angle (TPU creeps)."""
STOP_DEG = 75
"""Stop loading before the lever passes this angle (the model holds to 90; the readings lose weight)."""


def measurement_template(m: CouponManifest) -> bytes:
    """``measurements.csv`` with every planned reading and an empty ``angle_deg``."""
    rows = [(c.id, c.infill_pct, c.arm_mm, s.mass_g, None, s.direction, float(HOLD_S[0]))
            for c in m.stiffness for s in c.steps]
    return export_csv(MEASUREMENT_COLUMNS, rows, (
        "fabgen calibrate fit reads this file: fill in angle_deg (degrees the lever turned down,",
        "from the photo or a protractor), and correct mass_g and hold_s to what you hung and waited.",
        "arm_mm: along the lever from its face (the end of the flexure's free length) to the hole."))


def friction_template(m: CouponManifest) -> bytes:
    """``friction.csv`` with one row per planned wrap and mass, ``pull_g`` empty."""
    rows = [(e.channel, wrap, mass, None) for e in m.friction.elements for wrap in e.wraps_deg
            for mass in m.friction.masses_g]
    return export_csv(FRICTION_COLUMNS, rows, (
        "fabgen calibrate friction reads this file: pull_g is the spring scale's reading (grams-force)",
        "while the hanging mass_g rises slowly and steadily; wrap_deg is the wrap you set up outside",
        "the channel (fabgen adds the switched channel's own turning)."))


def _plan_table(m: CouponManifest) -> SheetTable:
    rows = []
    for c in m.stiffness:
        loads = [s for s in c.steps if s.direction == "load"]
        rows.append((c.id, f"{c.infill_pct:g}", f"{c.arm_mm:g}", " ".join(f"{s.mass_g:g}" for s in loads[1:]),
                     " ".join(f"{s.expected_angle_deg:.0f}" for s in loads), f"{c.lever_mass_g:.2f}",
                     f"#{c.markers[0]} / #{c.markers[1]}"))
    return SheetTable("Masses to hang, in this order, then back down to zero",
                      ("coupon", "infill %", "hole (mm)", "masses (g)", "expected angles (deg)",
                       "lever (g)", "markers"), tuple(rows))


def _friction_section(m: CouponManifest) -> SheetSection:
    f = m.friction
    rows = tuple((e.channel, f"{e.turning_deg:.0f}", " ".join(f"{w:g}" for w in e.wraps_deg))
                 for e in f.elements)
    drum = next(e for e in f.elements if e.channel == "drum")
    return SheetSection("Friction (capstan method)", paragraphs=(
        f"The friction block has the design's straight and switched channels ({f.channel_diameter_mm:g} mm "
        f"for a {f.tendon_diameter_mm:g} mm tendon) and a drum of {drum.drum_radius_mm:g} mm radius. Use the "
        "tendon you will build the finger with.",
        "Hang a known mass from one end; pull the other end with a spring scale so that the mass rises "
        "slowly and steadily, and read the scale while it moves. Then mu = ln(pull / mass) / wrap, fitted "
        "over the wraps: fabgen calibrate friction friction.csv --coupons <this folder>."),
        steps=("Drum, 90 degrees: the mass hangs from the drum's side, you pull horizontally from its top, "
               "away from the mass's side.",
               "Drum, 180 degrees: over the top, you pull straight down on the other side.",
               "Drum, 360 degrees: one full turn: over the top, down the other side, under the drum and "
               "up again; you pull straight up beside the mass.",
               "Straight channel: channel vertical, the mass below it; the wrap is the angle between the "
               "channel's axis and the pulled end above the upper mouth.",
               "Switched channel: as the straight one; the tendon already turns inside it (the second "
               "column below), which fabgen adds to the wrap you set up outside."),
        tables=(SheetTable("Wraps to set up, one row per wrap and mass in friction.csv",
                           ("element", "turning inside (deg)", "wraps outside (deg)"), rows),))


def instruction_sheet(m: CouponManifest) -> Sheet:
    """The sheet's content: print, stick the markers, clamp, load and unload, friction."""
    p = m.printing

    def files(material: str, layout: str) -> str:
        return ", ".join(plate.file for plate in m.plates if plate.material == material and plate.layout == layout)

    sections = (
        SheetSection("Print", paragraphs=(
            f"Print {files('TPU', 'prusaslicer')} and {files('ABS', 'prusaslicer')} in PrusaSlicer "
            f"({files('TPU', 'components')} and {files('ABS', 'components')} in OrcaSlicer, Bambu Studio or "
            f"Cura; on a multi-material printer {files('TPU+ABS', 'prusaslicer')}) with fabgen's profiles "
            "(folder profiles/), as you will print the finger: "
            f"{p.layer_height_mm:g} mm layers, {p.walls} wall(s), {p.pattern} infill, a {p.nozzle_mm:g} mm "
            "nozzle. Keep the per-object settings: they set each flexure's infill, and print the levers "
            f"solid, which their stated masses assume ({m.abs_density_g_per_cm3:g} g/cm3 ABS).",
            "The table you measure holds for this printer, filament and these settings only.")),
        SheetSection("Markers", paragraphs=(
            "Print this page at 100 % (check the bar), cut each marker out with its white border and glue "
            "it on its pad, upright: the clamp's marker on the clamp block, the lever's on the lever. The "
            "two pads are in one plane, facing you when the coupon is clamped.",),
            markers=tuple(MarkerPair(c.id, *c.markers) for c in m.stiffness)),
        SheetSection("Assemble and clamp", steps=(
            "Push the flexure's labelled tab fully into the clamp block's pocket, the other tab into the "
            "lever's pocket. The label is the infill and the repeat (35-1: 35 %, first coupon).",
            "Clamp the block by its grip end (away from the pad), top and bottom faces, to a table edge "
            "or in a vice: the flexure horizontal with its wide faces up and down, the pads facing you and "
            "the lever pointing to your right, free to swing down.",
            "Hang a thread loop through the hole the table below gives (0 mm from the face is not a "
            "hole: the nearest, a little over 2 mm out, is in the head above the pocket), with a light "
            "hanger (a clip or a small bag). mass_g is everything that hangs from the loop: weigh it "
            "together.",
            "Weigh each lever before assembling it. When it differs from the table's lever mass by more "
            "than 2 %, add a column lever_mass_g to measurements.csv with what you weighed, on every row "
            "of that coupon: the lever's own weight bends the soft coupons noticeably.",
            "If a tab creeps out of its pocket under the heavier masses, fix it with a drop of "
            "cyanoacrylate glue: only the free length bends, so the glue does not change the result.")),
        SheetSection("Load, wait, read, unload", steps=(
            f"Baseline: nothing on the loop; wait {HOLD_S[0]} s, photograph the two markers square-on. The "
            "lever's own weight bends the flexure a little: that reading is the baseline.",
            f"Loading: hang each mass of the table in turn; wait {HOLD_S[0]}-{HOLD_S[1]} s each time (TPU "
            "creeps: the angle keeps growing for a while), then photograph. Write the seconds waited as "
            "hold_s.",
            f"Stop before the lever passes {STOP_DEG} degrees (your TPU may be softer than the plan "
            "expects): take that mass off and unload from the one before.",
            "Unloading: read the largest mass once more, a hold later, then take the masses off in "
            "reverse order the same way, down to nothing. Loading and unloading together cancel most of "
            "the creep; their difference is the hysteresis the fit reports.",
            "Read each angle (fabgen calibrate photo IMAGE..., or a protractor between the two pads) into "
            "angle_deg of measurements.csv, one row per reading; then fabgen calibrate fit "
            "measurements.csv --coupons <this folder> --filament '<your filament>' --out my-tpu.csv."),
            tables=(_plan_table(m),)),
        _friction_section(m),
    )
    if m.warnings:
        sections += (SheetSection("Warnings", paragraphs=m.warnings),)
    return Sheet(title=f"Calibration coupons for {m.design.name}",
                 subtitle=(f"Printer: {p.printer}. Expected angles use the {m.planning_table} table at the "
                           f"coupons' infill; the design's joints turn up to "
                           f"{m.working_range_rad * 57.29577951308232:.0f} degrees."),
                 marker_mm=m.marker_mm, sections=sections)

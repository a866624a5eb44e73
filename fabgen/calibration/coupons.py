"""``fabgen calibrate coupons``: the printable coupons of a design, their plates, manifest and instructions.

Per infill level and repeat one stiffness coupon (clamp block, labelled
flexure, lever link: :mod:`fabgen.geometry.coupons`), and one friction
block. The plates and profiles come from
:func:`fabgen.fabrication.print_files`, the function that makes the finger's,
so the coupons print exactly as the finger's flexures will: the same
per-object settings, layer height and profiles. The levers print solid (a
per-object 100 % infill), so that their mass from the mesh holds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..enums import PartRole, PrintMaterial, Slicer
from ..fabrication import PartPlan, Progress, no_progress, print_files
from ..geometry.coupons import (build_clamp, build_coupon_flexure, build_friction_block, build_lever,
                                flexure_label, mass_properties, route_turning_rad)
from ..geometry.shapes import tendon_route_mm
from ..manifest import DesignRecord, frozen
from ..manifest.coupons import (CouponManifest, CouponPartRecord, CouponParts, CouponPrinting,
                                FrictionCoupon, FrictionElement, StiffnessCoupon, coupon_manifest_json,
                                read_coupon_manifest)
from ..mechanics.coupon_fit import CouponLoading
from ..solution import solve_finger
from .plan import (ABS_DENSITY_G_PER_CM3, DRUM_WRAPS_DEG, FRICTION_MASSES_G, MARKER_MM,
                   MOUTH_WRAPS_DEG, SWITCHED_WRAPS_DEG, TPU_DENSITY_G_PER_CM3, CouponRequest,
                   CouponShapes, coupon_shapes, expected_stiffness, load_plan, target_angle_rad)

MANIFEST_NAME = "coupons.json"
PLATE_STEM = "coupons"


@dataclass(frozen=True, eq=False)
class CouponFiles:
    """Every file of the coupon folder, by relative path, and the manifest as written."""

    files: dict[str, bytes]
    manifest: CouponManifest


def coupon_id(infill_pct: float, repeat: int) -> str:
    return f"k{infill_pct:g}-{repeat}"


def working_range_rad(design: Design) -> float:
    """The design's largest joint angle over every finger (the printed, quantised finger)."""
    from ..fabrication import weigher

    return max(float(np.max(np.abs(solve_finger(design, f, weigher(design, f)).quantised.angle_rad)))
               for f in design.fingers)


def _loading(shape, lever_mass: tuple[float, np.ndarray], infill_pct: float) -> tuple[CouponLoading, dict]:
    """The coupon's own loads and the manifest's fields for them."""
    volume, centroid = lever_mass
    f = shape
    tab_g = f.tab_mm * f.thickness_mm * f.width_mm * TPU_DENSITY_G_PER_CM3 * 1e-3
    free_g = f.length_mm * f.thickness_mm * f.width_mm * TPU_DENSITY_G_PER_CM3 * 1e-3 * infill_pct / 100
    fields = dict(lever_mass_g=volume * ABS_DENSITY_G_PER_CM3 * 1e-3, lever_com_mm=float(centroid[0]),
                  lever_com_across_mm=float(centroid[1]), tab_mass_g=tab_g, tab_com_mm=f.tab_mm / 2,
                  free_length_mass_g=free_g)
    return coupon_loading(f.length_mm, **fields), fields


def coupon_loading(length_mm: float, lever_mass_g: float, lever_com_mm: float, lever_com_across_mm: float,
                   tab_mass_g: float, tab_com_mm: float, free_length_mass_g: float) -> CouponLoading:
    """A coupon's own loads: lever, tab in its pocket, half the free length lumped at its end."""
    return CouponLoading(length_mm, (lever_mass_g, tab_mass_g, free_length_mass_g / 2),
                         (lever_com_mm, tab_com_mm, 0.0), (lever_com_across_mm, 0.0, 0.0))


def loading_of(coupon: StiffnessCoupon, lever_mass_g: float | None = None) -> CouponLoading:
    """The loads of a coupon as its manifest states them (its lever's mass as weighed, if given)."""
    lever = coupon.lever_mass_g if lever_mass_g is None else lever_mass_g
    return coupon_loading(coupon.flexure.length_mm, lever, coupon.lever_com_mm,
                          coupon.lever_com_across_mm, coupon.tab_mass_g, coupon.tab_com_mm,
                          coupon.free_length_mass_g)


def _friction(shapes: CouponShapes, design: Design) -> FrictionCoupon:
    tendon = design.fingers[0].modules[0].tendon
    switched = math.degrees(route_turning_rad(tendon_route_mm(shapes.friction.switched)))
    return FrictionCoupon(
        part="parts/friction-block.stl", tendon_diameter_mm=tendon.diameter_mm,
        channel_diameter_mm=tendon.channel_diameter_mm, masses_g=FRICTION_MASSES_G,
        elements=(FrictionElement("drum", 0.0, DRUM_WRAPS_DEG, shapes.friction.drum_radius_mm),
                  FrictionElement("straight", 0.0, MOUTH_WRAPS_DEG, None),
                  FrictionElement("switched", switched, SWITCHED_WRAPS_DEG, None)))


def _part_record(name: str, part, material: PrintMaterial, infill: float | None) -> CouponPartRecord:
    density = ABS_DENSITY_G_PER_CM3 if material is PrintMaterial.ABS else TPU_DENSITY_G_PER_CM3
    return CouponPartRecord(file=f"parts/{name}.stl", material=material, infill_pct=infill,
                            volume_mm3=float(part.volume_mm3), mass_g=float(part.volume_mm3 * density * 1e-3),
                            bounds_mm=frozen(part.bounds_mm))


def _stiffness_parts(design: Design, request: CouponRequest, shapes: CouponShapes, target: float,
                     progress: Progress):
    """Per coupon its record, and every part (name -> (plan, part)) with its per-object infill."""
    lever = build_lever(shapes.lever, "lever")
    lever_mass = mass_properties(lever)
    k = expected_stiffness(design, shapes.design_geometry, request.infill_pct)
    coupons, parts, warnings = [], {}, []
    total = len(request.infill_pct) * request.repeats
    for level, (infill, k_expected) in enumerate(zip(request.infill_pct, k)):
        for repeat in range(1, request.repeats + 1):
            cid = coupon_id(infill, repeat)
            index = len(coupons)
            progress(f"coupon {cid}", index, total)
            label = f"{infill:g}-{repeat}"
            names = {role: f"{role}-{cid}" for role in ("flexure", "clamp", "lever")}
            parts[names["flexure"]] = (PartPlan(names["flexure"], PartRole.FLEXURE, index + 1, shapes.flexure),
                                       build_coupon_flexure(shapes.flexure, label, names["flexure"]))
            clamp = dataclasses.replace(shapes.clamp, label=label)
            parts[names["clamp"]] = (PartPlan(names["clamp"], PartRole.LINK, 0, clamp),
                                     build_clamp(clamp, names["clamp"]))
            parts[names["lever"]] = (PartPlan(names["lever"], PartRole.LINK, index + 1, shapes.lever),
                                     dataclasses.replace(lever, name=names["lever"]))
            loading, fields = _loading(shapes.flexure, lever_mass, infill)
            holes = shapes.lever.all_holes_mm
            pick, steps, warning = load_plan(loading, float(k_expected), holes, target)
            if warning:
                warnings.append(f"coupon {cid}: {warning}")
            coupons.append(StiffnessCoupon(
                id=cid, infill_pct=float(infill), repeat=repeat, flexure=shapes.flexure,
                parts=CouponParts(**{role: f"parts/{name}.stl" for role, name in names.items()}),
                hole_distances_mm=tuple(float(h[0]) for h in holes),
                hole_across_mm=tuple(float(h[1]) for h in holes), **fields,
                markers=(2 * index, 2 * index + 1), expected_stiffness_nmm_per_rad=float(k_expected),
                arm_mm=float(holes[pick][0]), steps=steps))
    return tuple(coupons), parts, tuple(warnings)


def _printing(request: CouponRequest, nozzle_mm: float, flexure_settings) -> CouponPrinting:
    prusa = flexure_settings[Slicer.PRUSASLICER]
    return CouponPrinting(printer=request.printer, nozzle_mm=float(nozzle_mm),
                          layer_height_mm=float(prusa["layer_height"]), pattern=prusa["fill_pattern"],
                          walls=int(prusa["perimeters"]), flexure_settings=flexure_settings)


def coupon_files(design: Design, request: CouponRequest, progress: Progress = no_progress) -> CouponFiles:
    """Every file of the coupon folder (nothing is written here)."""
    from ..export.calibration_sheet import export_sheet
    from ..export.jsondoc import export_json
    from .sheet import friction_template, instruction_sheet, measurement_template

    request = request.checked()
    progress("solving the design", 0, 1)
    working = working_range_rad(design)
    shapes = coupon_shapes(design)
    coupons, parts, warnings = _stiffness_parts(design, request, shapes, target_angle_rad(working), progress)
    if flexure_label(shapes.flexure, "100-1") is None:
        warnings += ("the flexure's tabs are too small for a label: keep each flexure with its clamp block, "
                     "which is labelled",)
    parts["friction-block"] = (PartPlan("friction-block", PartRole.LINK, 0, shapes.friction),
                               build_friction_block(shapes.friction, "friction-block"))
    progress("plates and profiles", 1, 1)
    infill = {c.parts.flexure[len("parts/"):-len(".stl")]: c.infill_pct for c in coupons}
    solid = {name: 100.0 for name in parts if name.startswith("lever-")}
    finger, printer = design.fingers[0], design.printer
    printed = print_files(PLATE_STEM, parts, infill, layer_height_mm=finger.flexure_layers.layer_height_mm,
                          nozzle_mm=printer.nozzle_mm, bed_mm=printer.bed_mm, abs_infill_by_part=solid)
    manifest = CouponManifest(
        design=DesignRecord(name=design.name, file=design.path.name, sha256=design.sha256,
                            target_file=finger.target.source, target_sha256=finger.target.sha256),
        printing=_printing(request, printer.nozzle_mm, printed.flexure_settings),
        abs_density_g_per_cm3=ABS_DENSITY_G_PER_CM3, tpu_density_g_per_cm3=TPU_DENSITY_G_PER_CM3,
        planning_table=design.material.table.name, working_range_rad=working,
        marker_dictionary="DICT_4X4_50", marker_mm=MARKER_MM, stiffness=coupons,
        friction=_friction(shapes, design),
        parts=tuple(_part_record(name, part, PrintMaterial.TPU if plan.role is PartRole.FLEXURE
                                 else PrintMaterial.ABS, infill.get(name, solid.get(name)))
                    for name, (plan, part) in parts.items()),
        plates=printed.plates, profiles=printed.profiles, warnings=warnings)
    files = dict(printed.files)
    files[MANIFEST_NAME] = export_json(coupon_manifest_json(manifest))
    written = read_coupon_manifest(files[MANIFEST_NAME], MANIFEST_NAME)
    files["instructions.html"] = export_sheet(instruction_sheet(written))
    files["measurements.csv"] = measurement_template(written)
    files["friction.csv"] = friction_template(written)
    return CouponFiles(files=files, manifest=written)

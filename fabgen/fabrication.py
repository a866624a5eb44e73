"""Stages 2 and 3 of a build: the parts of a finger and the bytes of every file to print.

:func:`plan_parts` turns a :class:`~fabgen.solution.FingerSolution` into the
shapes of the base, every flexure and link, and the tip; :func:`build_part`
meshes one with manifold3d; :func:`print_files` lays them out for printing
(STLs in print orientation, the TPU, ABS and multi-material 3MF plates in
PrusaSlicer's and Orca's layouts, slicer profiles) and
:func:`finger_manifest` says what was made, as a
:class:`~fabgen.manifest.FingerManifest`. :func:`finger_files` runs them for
one finger. Nothing here writes to disk, and the report is the pipeline's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from .design import Design
from .enums import (DesignMethod, InfillMapping, Match, PartRole, PrintMaterial, ScaleMode, Side,
                    Slicer, TendonModel)
from .errors import ExportError
from .geometry.shapes import FlexureShape, LinkShape, channel_sides
from .manifest import (FRAME, ActuationRecord, ChecksRecord, DesignMethodRecord, DesignRecord,
                       ErrorMetrics, FingerManifest, FitRecord, IKRecord, JointRecord,
                       MaterialRecord, MetricsRecord, PartRecord, PlateModifier, PlateObject, PlateRecord,
                       PlateRef, PredictionRecord, PrinterRecord, StiffnessSpread, TableProvenance, TendonRecord,
                       ToleranceRecord,
                       frozen, manifest_json, read_manifest)
from .loads import actuator_lines, loads_record
from .masses import ORIENTATION, print_transform
from .mechanics.tendon import routed_delta_length_mm
from .solution import FingerSolution

Progress = Callable[[str, int, int], None]  # (what, done, total)


def no_progress(what: str, done: int, total: int) -> None:
    return None


# ---------------------------------------------------------------- parts

@dataclass(frozen=True)
class PartPlan:
    """One printed part: its file stem, role and the shape to build."""

    name: str  # file stem, e.g. "link-03-crossing"
    role: PartRole
    index: int  # module index (0 for the base)
    shape: LinkShape | FlexureShape


def plan_parts(solution: FingerSolution) -> tuple[PartPlan, ...]:
    """:func:`plan_finger_parts` of a solution's finger and routing."""
    return plan_finger_parts(solution.finger, solution.stiffness.sides)


def weigher(design: Design, finger):
    """``weigh(sides, infill_pct)`` for :func:`fabgen.solution.solve_finger`: every part of this
    finger with that routing and infill weighed from its mesh and print settings
    (:func:`fabgen.masses.finger_weights`)."""
    from .masses import finger_weights

    layers = finger.flexure_layers
    if layers is None:
        raise ExportError(f"{finger.name}: the design has no whole-layer height for its flexures "
                          "(load it with load_design)")

    def weigh(sides, infill_pct):
        return finger_weights(finger, plan_finger_parts(finger, sides), infill_pct,
                              design.printer.nozzle_mm, layers.layer_height_mm)

    return weigh


def plan_finger_parts(finger, sides) -> tuple[PartPlan, ...]:
    """Shapes of the base link, every module's flexure and link, and the tip (proximal first).

    Link i's channel enters on joint i's side and leaves on joint i + 1's
    (:func:`~fabgen.geometry.shapes.channel_sides`): it crosses the mid-plane
    between a straight and a switched joint (Remark 3) and is named
    ``link-NN-crossing``.
    """
    sides = tuple(int(s) for s in sides)  # LinkShape sides are plain ints
    n = finger.n_joints
    section = finger.modules[0].flexure

    def link_shape(link, tendon, module: int, proximal: bool, distal: bool, tip: bool):
        entry, exit_ = channel_sides(sides, module)
        return LinkShape(
            length_mm=link.length_mm, height_mm=link.height_mm, width_mm=link.width_mm,
            flexure_thickness_mm=section.thickness_mm, flexure_width_mm=section.width_mm,
            tab_mm=section.tab_mm, pocket_clearance_mm=link.pocket_clearance_mm,
            tendon_offset_mm=tendon.offset_mm, channel_diameter_mm=tendon.channel_diameter_mm,
            chamfer_mm=tendon.chamfer_mm, entry_side=entry, exit_side=exit_,
            has_proximal_pocket=proximal, has_distal_pocket=distal, has_anchor=tip,
            anchor_diameter_mm=tendon.anchor_diameter_mm, anchor_depth_mm=tendon.anchor_depth_mm)

    plans = [PartPlan("link-00-base", PartRole.BASE, 0, link_shape(
        finger.base_link, finger.modules[0].tendon, 0, False, True, False))]
    for i, module in enumerate(finger.modules, start=1):
        f = module.flexure
        plans.append(PartPlan(f"flexure-{i:02d}", PartRole.FLEXURE, i, FlexureShape(
            length_mm=f.length_mm, tab_mm=f.tab_mm, thickness_mm=f.thickness_mm,
            width_mm=f.width_mm)))
        tip = i == n
        shape = link_shape(module.link, module.tendon, i, True, not tip, tip)
        kind = "tip" if tip else shape.channel_kind.value
        plans.append(PartPlan(f"link-{i:02d}-{kind}", PartRole.TIP if tip else PartRole.LINK, i, shape))
    return tuple(plans)


def build_part(plan: PartPlan):
    """The mesh of one planned part (a checked, closed :class:`geometry.Part`)."""
    from .geometry import build_flexure, build_link

    if isinstance(plan.shape, FlexureShape):
        return build_flexure(plan.shape, plan.name)
    return build_link(plan.shape, plan.name)


# ---------------------------------------------------------------- manifest

ASSEMBLY = (
    "Print the ABS links and the TPU flexures (each flexure at its joints[].infill_pct).",
    "From link-00-base, push each flexure's tabs into the pockets of the links on both "
    "sides, in file order: base, flexure-01, link-01, flexure-02, ... tip.",
    "Thread the tendon from the base's proximal face through every channel and knot or "
    "crimp it in the tip's anchor pocket.",
)


def finger_manifest(design: Design, solution: FingerSolution, parts: dict,
                    printed: "PrintFiles", tolerance: ToleranceRecord | None = None) -> FingerManifest:
    """The assembly manifest of one finger (see README for the fields); ``tolerance`` is the
    build's tolerance analysis (:mod:`fabgen.tolerance`)."""
    finger = solution.finger
    plan = solution.infill
    act = finger.actuation
    loads = loads_record(solution)
    return FingerManifest(
        design=DesignRecord(name=design.name, file=design.path.name, sha256=design.sha256,
                            target_file=finger.target.source, target_sha256=finger.target.sha256),
        finger=finger.name,
        modules=finger.n_joints,
        tendon_model=TendonModel(finger.tendon_model),
        material=MaterialRecord(table=design.material.table.name, mapping=InfillMapping(plan.mapping),
                                infill_step_pct=float(plan.step_pct),
                                table_print_settings=design.material.table.print_settings,
                                table_provenance=_provenance(design),
                                table_sha256=design.material.table.sha256,
                                table_method=", ".join(sorted(set(design.material.table.method or ())))),
        actuation=ActuationRecord(
            scale=ScaleMode(act.scale),
            max_force_n=None if act.max_force_n is None else float(act.max_force_n),
            scale_factor=float(solution.printed.factor),
            force_needed_at_last_sample_n=float(solution.printed.max_force_n)),
        checks=ChecksRecord(min_wall_mm=float(design.min_wall_mm)),
        printer=_printer_record(design, finger),
        joints=_joint_records(solution, parts, printed),
        tendon=_tendon_record(solution, parts),
        prediction=_prediction_record(solution),
        metrics=MetricsRecord(before_quantisation=_metrics(solution.designed),
                              after_quantisation=_metrics(solution.quantised),
                              plain_rounding=_metrics(solution.rounded or solution.quantised),
                              extending=_metrics(solution.extending)),
        design_method=_method_record(solution),
        assembly=ASSEMBLY + actuator_lines(loads),
        parts=tuple(_part_record(plan_, part, solution, printed) for plan_, part in parts.values()),
        plates=printed.plates,
        profiles=printed.profiles,
        warnings=tuple(solution.warnings),
        tolerance=tolerance,
        loads=loads,
    )


def _known(value: float) -> float | None:
    """A table's interpolated value, or None where the table has no such column (NaN)."""
    return float(value) if np.isfinite(value) else None


def _provenance(design: Design) -> TableProvenance:
    from .export.print_process import table_provenance

    table = design.material.table
    return TableProvenance(**table_provenance(table.name, table.print_settings))


def _printer_record(design: Design, finger) -> PrinterRecord:
    printer, layers = design.printer, finger.flexure_layers
    return PrinterRecord(nozzle_mm=float(printer.nozzle_mm), layer_step_mm=float(printer.layer_step_mm),
                         bed_mm=(float(printer.bed_mm[0]), float(printer.bed_mm[1])),
                         layer_height_mm=float(layers.layer_height_mm), flexure_layers=int(layers.layers))


def _links(parts: dict) -> dict[int, PartPlan]:
    return {plan.index: plan for plan, _ in parts.values() if plan.role is not PartRole.FLEXURE}


def _joint_records(solution: FingerSolution, parts: dict, printed: "PrintFiles") -> tuple[JointRecord, ...]:
    plan, factor = solution.infill, solution.scaling.factor
    k, k_eq9 = solution.stiffness_nmm_per_rad, solution.eq9_nmm_per_rad
    links = _links(parts)
    on_plate = {o.name: PlateRef(file=p.file, object_id=o.id, object=o.name)  # the TPU plate, PrusaSlicer's file
                for p in printed.plates if p.material == "TPU" and p.layout == "prusaslicer" for o in p.objects}
    joints = []
    for i, spread in enumerate(solution.stiffness.spread):
        flexure = f"flexure-{i + 1:02d}"
        joints.append(JointRecord(
            index=i + 1,
            routing=Side(solution.stiffness.sides[i]),
            stiffness_nmm_per_rad=float(k[i]),
            stiffness_eq9_nmm_per_rad=float(k_eq9[i]),
            stiffness_eq9_difference_pct=float(100.0 * (k_eq9[i] - k[i]) / k[i]),
            stiffness_quantised_nmm_per_rad=float(plan.stiffness_quantised_nmm_per_rad[i]),
            infill_exact_pct=float(plan.infill_exact_pct[i]),
            infill_pct=float(plan.infill_pct[i]),
            young_modulus_mpa=_known(plan.young_modulus_mpa[i]),
            lateral_stiffness_nmm_per_rad=_known(plan.lateral_stiffness_nmm_per_rad[i]),
            torsional_stiffness_nmm_per_rad=_known(plan.torsional_stiffness_nmm_per_rad[i]),
            stiffness_spread=StiffnessSpread(
                min_nmm_per_rad=float(factor * spread.min_nmm_per_rad),
                max_nmm_per_rad=float(factor * spread.max_nmm_per_rad),
                cv=float(spread.cv), samples_used=spread.samples_used,
                samples_left_out=spread.samples_left_out),
            max_angle_rad=float(np.max(np.abs(solution.quantised.angle_rad[:, i]))),
            flexure_part=f"parts/{flexure}.stl",
            link_part=f"parts/{links[i + 1].name}.stl",
            plate=on_plate[flexure],
            print_settings=printed.flexure_settings,
            infill_rounded_pct=float(plan.infill_rounded_pct[i]),
        ))
    return tuple(joints)


def _tendon_record(solution: FingerSolution, parts: dict) -> TendonRecord:
    """Travel at the last sample (sum of eq. 10 over the joints) and the length inside the finger."""
    from .geometry.shapes import link_channel_length_mm

    finger = solution.finger
    l, h = solution.chain.flexure_length_mm, solution.chain.offset_mm
    sides = np.array(solution.stiffness.sides)
    q_full = solution.quantised.angle_rad[-1]
    travel = float(np.sum(routed_delta_length_mm(q_full, sides, l, h, finger.tendon_model)))
    inside = sum(link_channel_length_mm(p.shape) for p in _links(parts).values())
    tendon = finger.modules[0].tendon
    return TendonRecord(travel_mm=travel, rest_length_mm=float(inside + np.sum(l)),
                        diameter_mm=float(tendon.diameter_mm),
                        channel_diameter_mm=float(tendon.channel_diameter_mm),
                        friction_mu=float(solution.chain.friction_mu))


def _prediction_record(solution: FingerSolution) -> PredictionRecord:
    extending = solution.extending if solution.extending is not None else solution.quantised
    return PredictionRecord(
        frame=FRAME,
        force_n=frozen(solution.force_n),
        target_fingertip_mm=frozen(solution.target_fingertip_mm),
        fingertip_mm=frozen(solution.quantised.fingertip_mm),
        error_mm=frozen(solution.quantised.error_mm),
        designed_fingertip_mm=frozen(solution.designed.fingertip_mm),
        designed_error_mm=frozen(solution.designed.error_mm),
        joint_angles_rad=frozen(solution.quantised.angle_rad),
        per_sample_stiffness_nmm_per_rad=frozen(
            solution.scaling.factor * solution.stiffness.per_sample_nmm_per_rad, missing_as_none=True),
        extending_fingertip_mm=tuple(None if not np.all(np.isfinite(p)) else frozen(p)
                                     for p in extending.fingertip_mm),
        extending_error_mm=frozen(extending.error_mm, missing_as_none=True),
    )


def _metrics(prediction) -> ErrorMetrics | None:
    """RMS, worst and end error over the samples that have an equilibrium; None without any
    (the end error is then the last such sample's)."""
    if prediction is None or not np.any(np.isfinite(prediction.error_mm)):
        return None
    error = prediction.error_mm[np.isfinite(prediction.error_mm)]
    return ErrorMetrics(rms_error_mm=float(np.sqrt(np.mean(error**2))),
                        max_error_mm=float(np.max(error)), end_error_mm=float(error[-1]))


def _part_record(plan: PartPlan, part, solution: FingerSolution, printed: "PrintFiles") -> PartRecord:
    from .geometry.shapes import channel_turning_rad, tendon_route_mm

    flexure = plan.role is PartRole.FLEXURE
    return PartRecord(
        file=f"parts/{plan.name}.stl",
        role=plan.role,
        module=plan.index,
        material=PrintMaterial.TPU if flexure else PrintMaterial.ABS,
        infill_pct=float(solution.infill.infill_pct[plan.index - 1]) if flexure else None,
        volume_mm3=float(part.volume_mm3),
        bounds_mm=frozen(part.bounds_mm),
        triangles=int(part.faces.shape[0]),
        shape=plan.shape,
        print_transform=frozen(printed.transforms[plan.name]),
        tendon_route_mm=None if flexure else frozen(tendon_route_mm(plan.shape)),
        channel_turning_rad=None if flexure else channel_turning_rad(plan.shape),
    )


def _method_record(solution: FingerSolution) -> DesignMethodRecord:
    """How the stiffness was designed, with what the method says about its own result."""
    ik = fit = None
    if solution.ik is not None:
        ik = IKRecord(residual_mm=frozen(solution.ik.residual_mm),
                      max_residual_mm=float(solution.ik.max_residual_mm))
    if solution.fit is not None:
        result = solution.fit
        fit = FitRecord(
            match=Match(solution.finger.match),
            sensitivity_mm_per_log_k=frozen(result.sensitivity_mm),
            sensitivity_normalised=frozen(result.sensitivity),
            identifiability_mm_per_log_k=frozen(result.identifiability_mm),
            poorly_determined_joints=tuple(i + 1 for i in result.poorly_determined),
            routing_changed_from_papers_method=tuple(i + 1 for i in result.flipped),
            ratio_span_at_material_limit=bool(result.span_limited),
            warning=result.warning,
            runner_up_routing=None if result.runner_up is None else tuple(result.runner_up.sides),
            runner_up_rms_error_mm=None if result.runner_up is None else float(
                result.runner_up.rms_error_mm),
            routing_warning=result.routing_warning,
            routings_searched=int(result.routings_searched))
    return DesignMethodRecord(method=DesignMethod(solution.method), ik=ik, fit=fit)


LAYOUTS = (("prusaslicer", "", (Slicer.PRUSASLICER,)), ("components", "-orca", (Slicer.ORCASLICER, Slicer.CURA)))
"""Each plate's two files: PrusaSlicer's ``<name>.3mf``, and ``<name>-orca.3mf`` for Orca, Bambu Studio and Cura."""
PLATES = (("tpu", "TPU", "flat-flexure"), ("abs", "ABS", "link-upright"), ("multi", "TPU+ABS", "mixed"))
"""Each plate: its file stem's suffix, its material(s) and how its parts lie."""


@dataclass(frozen=True, eq=False)
class PrintFiles:
    """The files a user prints from, and what the manifest says about them."""

    files: dict[str, bytes]
    transforms: dict[str, np.ndarray]  # part name -> local-to-STL transform
    plates: tuple[PlateRecord, ...]
    profiles: tuple[str, ...]
    flexure_settings: Mapping[Slicer, Mapping[str, str]]  # the plate settings the flexures print with


def _settings(intent, slicers, scope: str) -> Mapping[Slicer, Mapping[str, str]]:
    from .export.print_intent import slicer_settings

    return MappingProxyType({s: MappingProxyType(slicer_settings(intent, s, scope)) for s in slicers})


def _plate_records(plates, stem: str, material: str, orientation: str, bed_mm) -> list[PlateRecord]:
    """The manifest's record of each plate file: per object its placement, extruder, settings and modifiers."""
    from .export.print_plates import plate_names
    from .export.threemf import object_ids

    records = []
    for name, items in zip(plate_names(stem, len(plates)), plates):
        for layout, suffix, slicers in LAYOUTS:
            objects = tuple(PlateObject(
                id=object_id, name=item.name, infill_pct=_pct(item.settings.infill_pct),
                transform=frozen(item.transform), extruder=item.settings.extruder,
                settings=_settings(item.settings, slicers, "object"),
                modifiers=tuple(PlateModifier(m.name, _settings(m.intent, slicers, "volume")) for m in item.modifiers))
                for object_id, item in zip(object_ids(items, layout), items))
            records.append(PlateRecord(file=f"{name}{suffix}.3mf", material=material, bed_mm=bed_mm,
                                       orientation=orientation, layout=layout, slicers=slicers, objects=objects))
    return records


def _plates(finger_name: str, parts: dict, infill_by_part: dict[str, float], layer_height_mm: float,
            nozzle_mm: float, bed_mm: tuple[float, float],
            abs_infill_by_part: Mapping[str, float]) -> tuple[dict[str, bytes], list[PlateRecord]]:
    """The TPU, ABS and multi-material plates (each numbered when the bed needs more than one), both layouts."""
    from .export.print_plates import (PlatePart, abs_plates, multi_material_plates, plate_files, tpu_plates,
                                      wipe_tower_position_mm)
    from .export.slicer_profile import plate_print_config

    everything = []
    for name, (plan, part) in parts.items():
        flexure = plan.role is PartRole.FLEXURE
        everything.append(PlatePart(name, part.vertices_mm, part.faces, "TPU" if flexure else "ABS",
                                    infill_by_part[name] if flexure else abs_infill_by_part.get(name),
                                    dataclasses.asdict(plan.shape) if flexure else None))
    h, n = layer_height_mm, nozzle_mm
    multi = plate_print_config("multi", layer_height_mm=h, nozzle_mm=n)
    multi["prusaslicer"].update(wipe_tower_position_mm(bed_mm))
    laid = {
        "tpu": (tpu_plates([p for p in everything if p.material == "TPU"], layer_height_mm=h, nozzle_mm=n,
                           bed_mm=bed_mm, plate_name=f"{finger_name}-tpu"),
                plate_print_config("tpu", layer_height_mm=h, nozzle_mm=n)),
        "abs": (abs_plates([p for p in everything if p.material == "ABS"], bed_mm=bed_mm,
                           plate_name=f"{finger_name}-abs"), plate_print_config("abs")),
        "multi": (multi_material_plates(everything, layer_height_mm=h, nozzle_mm=n, bed_mm=bed_mm,
                                        plate_name=f"{finger_name}-multi"), multi),
    }
    files: dict[str, bytes] = {}
    records: list[PlateRecord] = []
    for kind, material, orientation in PLATES:
        plates, config = laid[kind]
        files |= plate_files(plates, f"{finger_name}-{kind}", config, bed_mm=bed_mm)
        records += _plate_records(plates, f"{finger_name}-{kind}", material, orientation, bed_mm)
    return files, records


def _profiles(infill_by_part: dict[str, float], layer_height_mm: float, nozzle_mm: float,
              bed_mm: tuple[float, float]) -> dict[str, bytes]:
    """Per slicer a TPU plate profile and one per flexure; PrusaSlicer's and Orca's ABS, PrusaSlicer's multi."""
    from .export.slicer_profile import (export_cura_definition, export_orca_json, export_prusa_ini,
                                        profile_template, profile_values)

    writers = {"prusaslicer": ("ini", export_prusa_ini), "orcaslicer": ("json", export_orca_json),
               "cura": ("def.json", export_cura_definition)}
    files = {}
    for slicer, (ext, write) in writers.items():
        jobs = [(f"{slicer}-tpu-plate", "tpu", None)]
        jobs += [(f"{slicer}-abs", "abs", None)] if slicer != "cura" else []
        jobs += [("prusaslicer-multi-material", "multi", None)] if slicer == "prusaslicer" else []
        jobs += [(f"{slicer}-{name}", "tpu", pct) for name, pct in infill_by_part.items()]
        for stem, material, pct in jobs:
            values = profile_values(slicer, material, infill_pct=pct, name=stem, layer_height_mm=layer_height_mm,
                                    nozzle_mm=nozzle_mm, bed_mm=bed_mm)
            files[f"profiles/{stem}.{ext}"] = write(profile_template(slicer, material), values)
    return files


def print_files(finger_name: str, parts: dict, infill_by_part: dict[str, float], *, layer_height_mm: float,
                nozzle_mm: float, bed_mm: tuple[float, float],
                abs_infill_by_part: Mapping[str, float] | None = None) -> PrintFiles:
    """STLs in print orientation, the TPU, ABS and multi-material 3MF plates and the slicer profiles of a finger.

    ``layer_height_mm`` splits the flexures into whole layers (the design's
    ``FingerSpec.flexure_layers``); ``nozzle_mm`` and ``bed_mm`` are the
    design's printer. ``abs_infill_by_part``: ABS parts that print at their
    own infill (the calibration coupons' levers, solid so that their stated
    mass holds).
    """
    from .export.slicer_profile import flexure_print_settings
    from .export.stl import export_stl

    files: dict[str, bytes] = {}
    transforms = {}
    for name, (plan, part) in parts.items():
        transform = print_transform(part.vertices_mm, ORIENTATION[plan.role])
        transforms[name] = transform
        files[f"parts/{name}.stl"] = export_stl(part, transform)
    bed = (float(bed_mm[0]), float(bed_mm[1]))
    plate_bytes, plates = _plates(finger_name, parts, infill_by_part, layer_height_mm, nozzle_mm, bed,
                                  abs_infill_by_part or {})
    files |= plate_bytes
    files |= _profiles(infill_by_part, layer_height_mm, nozzle_mm, bed)
    return PrintFiles(
        files=files, transforms=transforms, plates=tuple(plates),
        profiles=tuple(sorted(n for n in files if n.startswith("profiles/"))),
        flexure_settings=MappingProxyType({s: MappingProxyType(flexure_print_settings(
            s, layer_height_mm=layer_height_mm, nozzle_mm=nozzle_mm)) for s in Slicer}))


@dataclass(frozen=True, eq=False)
class FingerFiles:
    """The files of one finger (by path relative to its folder) and its manifest as written."""

    files: dict[str, bytes]
    manifest: FingerManifest  # read back from manifest.json's bytes, as `fabgen report` reads it


def _pct(value: float | None) -> float | None:
    return None if value is None else float(value)


def finger_files(design: Design, solution: FingerSolution, progress: Progress = no_progress,
                 tolerance: ToleranceRecord | None = None) -> FingerFiles:
    """All files of one finger but its report (the pipeline draws that from ``.manifest``)."""
    from .export.jsondoc import export_json

    name = solution.finger.name
    plans = plan_parts(solution)
    parts = {}
    for done, plan in enumerate(plans):
        progress(f"{name}: {plan.name}", done, len(plans))
        parts[plan.name] = (plan, build_part(plan))
    progress(f"{name}: plates and profiles", len(plans), len(plans))
    infill = {plan.name: float(solution.infill.infill_pct[plan.index - 1])
              for plan, _ in parts.values() if plan.role is PartRole.FLEXURE}
    layers, printer = solution.finger.flexure_layers, design.printer
    if layers is None:
        raise ExportError(f"{name}: the design has no whole-layer height for its flexures (load it with load_design)")
    printed = print_files(name, parts, infill, layer_height_mm=layers.layer_height_mm, nozzle_mm=printer.nozzle_mm,
                          bed_mm=printer.bed_mm)
    files = dict(printed.files)
    files["manifest.json"] = export_json(manifest_json(
        finger_manifest(design, solution, parts, printed, tolerance)))
    return FingerFiles(files=files, manifest=read_manifest(files["manifest.json"], f"{name}/manifest.json"))

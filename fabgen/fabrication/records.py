"""The manifest's records of a finger: what was made, from what, and how it moves."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..design import Design
from ..enums import (DesignMethod, InfillMapping, Match, PartRole, PrintMaterial, ScaleMode, Side,
                     TendonModel, Termination)
from ..geometry.shapes import FlexureShape
from ..manifest import (FRAME, ActuationRecord, AssemblyStep, ChecksRecord, DesignMethodRecord,
                        DesignRecord, ErrorMetrics, FingerManifest, FitRecord, IKRecord,
                        JointRecord, MaterialRecord, MetricsRecord, PartRecord, PlateRef,
                        PlayRecord, PredictionRecord, PrinterRecord, StiffnessSpread,
                        TableProvenance, TendonRecord, ToleranceRecord, frozen)
from ..assembly import PLAY_MODEL
from ..loads import actuator_lines, loads_record
from ..mechanics.tendon import routed_delta_length_mm
from ..solution import FingerSolution

from .plan import PartPlan, plan_parts
from .printing import PrintFiles, orientation_of


def finger_manifest(design: Design, solution: FingerSolution, parts: dict,
                    printed: "PrintFiles", tolerance: ToleranceRecord | None = None) -> FingerManifest:
    """The assembly manifest of one finger (see README for the fields); ``tolerance`` is the
    build's tolerance analysis (:mod:`fabgen.tolerance`)."""
    from ..assembly import ruler_check
    from ..instructions import assembly_steps, bill_of_materials

    finger = solution.finger
    plan = solution.infill
    act = finger.actuation
    play = finger_play(design, solution, tuple(p.shape for p in _links(parts).values()))
    records = tuple(_part_record(plan_, part, solution, printed) for plan_, part in parts.values())
    tendon = _tendon_record(solution, parts, design)
    ruler = ruler_check(solution, lambda q: _play_at(design, solution, parts, q))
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
        joints=_joint_records(solution, parts, printed, play.per_joint_rad),
        tendon=tendon,
        prediction=_prediction_record(solution),
        metrics=MetricsRecord(before_quantisation=_metrics(solution.designed),
                              after_quantisation=_metrics(solution.quantised),
                              plain_rounding=_metrics(solution.rounded or solution.quantised),
                              extending=_metrics(solution.extending)),
        design_method=_method_record(solution),
        play=PlayRecord(model=PLAY_MODEL, per_joint_rad=play.per_joint_rad,
                        tip_at_rest_mm=play.tip_at_rest_mm, tip_at_full_force_mm=play.tip_at_full_force_mm,
                        pin_limit_per_joint_rad=play.pin_limit_per_joint_rad,
                        pin_limit_tip_at_rest_mm=play.pin_limit_tip_at_rest_mm,
                        pin_limit_tip_at_full_force_mm=play.pin_limit_tip_at_full_force_mm),
        bom=bill_of_materials(records, printed.plates, tendon, design.assembly),
        assembly=_with_actuator(assembly_steps(records, tuple(Side(s) for s in solution.stiffness.sides),
                                               tendon, ruler, design.assembly), actuator_lines(loads)),
        ruler_check=ruler,
        parts=records,
        plates=printed.plates,
        profiles=printed.profiles,
        warnings=tuple(solution.warnings),
        tolerance=tolerance,
        loads=loads,
    )


def finger_play(design: Design, solution: FingerSolution, links=None):
    """The fit's play per joint and the fingertip shift it allows at rest and at full force.

    ``links``: the finger's link shapes, base to tip (planned from the design when not given).
    """
    from ..assembly import joint_play

    if links is None:
        links = tuple(p.shape for p in plan_parts(solution, design)
                      if p.role in (PartRole.BASE, PartRole.LINK, PartRole.TIP))
    q = solution.quantised.angle_rad
    return joint_play(links, solution.finger.modules[0].flexure.thickness_mm, solution.chain,
                      np.zeros(q.shape[1]), q[-1])


def _play_at(design: Design, solution: FingerSolution, parts: dict, angle_rad) -> float:
    """The fingertip shift the fit's play allows at joint angles ``angle_rad``."""
    from ..assembly import joint_play

    links = tuple(p.shape for p in _links(parts).values())
    thickness = solution.finger.modules[0].flexure.thickness_mm
    return joint_play(links, thickness, solution.chain, angle_rad, angle_rad).tip_at_rest_mm


def _known(value: float) -> float | None:
    """A table's interpolated value, or None where the table has no such column (NaN)."""
    return float(value) if np.isfinite(value) else None


def _provenance(design: Design) -> TableProvenance:
    from ..export.print_process import table_provenance

    table = design.material.table
    return TableProvenance(**table_provenance(table.name, table.print_settings))


def _printer_record(design: Design, finger) -> PrinterRecord:
    printer, layers = design.printer, finger.flexure_layers
    return PrinterRecord(nozzle_mm=float(printer.nozzle_mm), layer_step_mm=float(printer.layer_step_mm),
                         bed_mm=(float(printer.bed_mm[0]), float(printer.bed_mm[1])),
                         layer_height_mm=float(layers.layer_height_mm), flexure_layers=int(layers.layers))


def _links(parts: dict) -> dict[int, PartPlan]:
    """The base, the links and the tip by module."""
    return dict(sorted((plan.index, plan) for plan, _ in parts.values()
                       if plan.role in (PartRole.BASE, PartRole.LINK, PartRole.TIP)))


def _joint_records(solution: FingerSolution, parts: dict, printed: "PrintFiles",
                   play_rad: tuple[float, ...]) -> tuple[JointRecord, ...]:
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
            play_rad=float(play_rad[i]),
            infill_rounded_pct=float(plan.infill_rounded_pct[i]),
        ))
    return tuple(joints)


def _tendon_record(solution: FingerSolution, parts: dict, design: Design) -> TendonRecord:
    """Travel at the last sample (sum of eq. 10 over the joints), the length inside the finger, the cut."""
    from ..assembly import cut_length_terms
    from ..geometry.shapes import link_channel_length_mm

    finger = solution.finger
    l, h = solution.chain.flexure_length_mm, solution.chain.offset_mm
    sides = np.array(solution.stiffness.sides)
    q_full = solution.quantised.angle_rad[-1]
    travel = float(np.sum(routed_delta_length_mm(q_full, sides, l, h, finger.tendon_model)))
    inside = sum(link_channel_length_mm(p.shape) for p in _links(parts).values())
    tendon = finger.modules[0].tendon
    rest = float(inside + np.sum(l))
    terms = cut_length_terms(rest, travel, design.assembly)
    return TendonRecord(travel_mm=travel, rest_length_mm=rest, diameter_mm=float(tendon.diameter_mm),
                        channel_diameter_mm=float(tendon.channel_diameter_mm),
                        material=design.assembly.tendon.material,
                        termination=Termination(design.assembly.tip.termination),
                        cut_length_mm=float(sum(t.length_mm for t in terms)), cut_length_terms=terms,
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
    from ..geometry.shapes import channel_turning_rad, tendon_route_mm

    flexure = isinstance(plan.shape, FlexureShape)
    designed = plan.role is PartRole.FLEXURE
    return PartRecord(
        file=f"parts/{plan.name}.stl",
        role=plan.role,
        module=plan.index,
        material=PrintMaterial.TPU if flexure else PrintMaterial.ABS,
        infill_pct=float(solution.infill.infill_pct[plan.index - 1]) if designed else None,
        volume_mm3=float(part.volume_mm3),
        bounds_mm=frozen(part.bounds_mm),
        triangles=int(part.faces.shape[0]),
        shape=plan.shape,
        print_transform=frozen(printed.transforms[plan.name]),
        tendon_route_mm=None if flexure else frozen(tendon_route_mm(plan.shape)),
        print_orientation=orientation_of(plan),
        channel_turning_rad=None if flexure else float(channel_turning_rad(plan.shape)),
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


def _with_actuator(steps: tuple[AssemblyStep, ...], lines: tuple[str, ...]) -> tuple[AssemblyStep, ...]:
    """The actuator's figures (the spool's torque, rotation and power: the loads' ``actuator``) on the
    sheet's mount step, where the finger meets its actuator (the last step when it has none)."""
    if not lines:
        return steps
    at = next((i for i, s in enumerate(steps) if s.drawing == "mount"), len(steps) - 1)
    return tuple(dataclasses.replace(s, text=f"{s.text} {' '.join(lines)}") if i == at else s
                 for i, s in enumerate(steps))

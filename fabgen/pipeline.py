"""From a validated design to files on disk: the only module that writes.

Stages per finger, each a pure function of frozen records:

1. :func:`solve_finger`: joint stiffness (eq. 9 and its consistent form),
   routing (Remark 3), scale (Remark 1), infill (Table I), and the predicted
   motion of the designed and of the quantised finger (forward statics).
2. :func:`finger_parts`: manifold3d meshes of every link and flexure.
3. :func:`finger_files`: STL and manifest bytes.

:func:`build` writes every finger of a design under ``out/<design>/`` through a
temporary folder that is renamed into place, so a failed build leaves the
previous output as it was.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .design import Design, FingerSpec, FingertipTrajectory, JointTrajectory, load_design
from .errors import DesignError, GeometryError, SolveError
from .materials import (InfillPlan, MaterialTable, FlexureGeometry, plan_infill,
                        scale_to_geometry, stiffness_range)
from .mechanics.scale import Scaling, scale_stiffness
from .mechanics.statics import arc_chord_mm, chain_poses_mm, fingertip_mm, solve_joint_angles_rad
from .mechanics.fit import FitResult, fit_stiffness, paper_method, tracking_error
from .mechanics.ik import IKResult
from .mechanics.stiffness import ROUTING_OF, SIDE_OF, StiffnessDesign, design_stiffness
from .mechanics.tendon import routed_delta_length_mm
from .validation import ValidationInputError, ValidationReport, validate_files

Progress = Callable[[str, int, int], None]  # (what, done, total)


def _no_progress(what: str, done: int, total: int) -> None:
    return None


@dataclass(frozen=True, eq=False)
class Prediction:
    """Forward statics of a finger at the target's forces."""

    angle_rad: np.ndarray  # samples × joints
    fingertip_mm: np.ndarray  # samples × 2
    error_mm: np.ndarray  # distance to the target fingertip (or path, for match: path), per sample

    @property
    def rms_error_mm(self) -> float:
        return float(np.sqrt(np.mean(self.error_mm**2)))

    @property
    def max_error_mm(self) -> float:
        return float(np.max(self.error_mm))

    @property
    def end_error_mm(self) -> float:
        return float(self.error_mm[-1])

    def metrics(self) -> dict:
        return {"rms_error_mm": self.rms_error_mm, "max_error_mm": self.max_error_mm,
                "end_error_mm": self.end_error_mm}


@dataclass(frozen=True, eq=False)
class FingerSolution:
    """Everything fabgen decides for one finger, before any mesh."""

    finger: FingerSpec
    stiffness: StiffnessDesign  # in the trajectory's own force units
    scaling: Scaling
    tables: tuple[MaterialTable, ...]  # per joint, for its flexure geometry
    infill: InfillPlan
    force_n: np.ndarray  # scaled tendon force per sample
    target_fingertip_mm: np.ndarray
    designed: Prediction
    quantised: Prediction
    method: str = "joint-trajectory"  # or "paper" / "fit" for a fingertip target
    ik: IKResult | None = None  # paper's method: inverse kinematics per sample
    fit: FitResult | None = None  # the constant-stiffness fit

    @property
    def stiffness_nmm_per_rad(self) -> np.ndarray:
        return self.scaling.stiffness_nmm_per_rad

    @property
    def eq9_nmm_per_rad(self) -> np.ndarray:
        return self.scaling.factor * self.stiffness.eq9_nmm_per_rad

    @property
    def warnings(self) -> tuple[str, ...]:
        """What the user should know although the design went through."""
        out = [self.fit.warning] if self.fit is not None and self.fit.warning else []
        act = self.finger.actuation
        if act.scale == "fit-material" and act.max_force_n is not None \
                and self.scaling.max_force_n > act.max_force_n:
            out.append(f"the scaled finger needs {self.scaling.max_force_n:.3g} N, more than "
                       f"actuation.max_force_n = {act.max_force_n:g} N")
        return tuple(out)


def _finger_geometry(finger: FingerSpec):
    l = np.array([m.flexure.length_mm for m in finger.modules])
    h = np.array([m.tendon.offset_mm for m in finger.modules])
    link = np.array([m.link.length_mm for m in finger.modules])
    return l, h, link


def _predict(stiffness, sides, force_n, finger: FingerSpec, target_tip: np.ndarray) -> Prediction:
    l, h, link = _finger_geometry(finger)
    if isinstance(finger.target, FingertipTrajectory):  # the fit's own measure (points or path)
        tracked = tracking_error(stiffness, sides, target_tip, force_n, l, h, link,
                                 finger.tendon_model, finger.match, finger.target.phi_rad)
        return Prediction(angle_rad=tracked.angle_rad, fingertip_mm=tracked.predicted_xy_mm,
                          error_mm=tracked.error_mm)
    q = solve_joint_angles_rad(stiffness, sides, force_n, l, h, finger.tendon_model)
    tip = fingertip_mm(q, l, link)
    return Prediction(angle_rad=q, fingertip_mm=tip,
                      error_mm=np.linalg.norm(tip - target_tip, axis=1))


def _design_from_target(finger: FingerSpec, k_range: tuple[float, float]):
    """Relative stiffness and routing from the target: eq. (9), the paper's IK method, or the fit."""
    l, h, link = _finger_geometry(finger)
    target, model = finger.target, finger.tendon_model
    if isinstance(target, JointTrajectory):
        return design_stiffness(target.angle_rad, target.force_n, l, h, model, finger.routing), None, None
    if finger.design_method == "paper":
        ik, stiffness = paper_method(target.xy_mm, target.force_n, l, h, link, model, target.phi_rad,
                                     routing=finger.routing)
        return stiffness, ik, None
    forced = [SIDE_OF.get(r, 0) for r in finger.routing]  # auto: the fit searches the routing
    fit = fit_stiffness(target.xy_mm, target.force_n, l, h, link, model, finger.match,
                        target.phi_rad, k_range_nmm_per_rad=k_range, sides=forced)
    # eq. (9) and Remark 2 along the fitted finger's own motion (consistent form returns the fit)
    q = solve_joint_angles_rad(fit.fitted_nmm_per_rad, fit.sides, target.force_n, l, h, model)
    stiffness = design_stiffness(q, target.force_n, l, h, model, [ROUTING_OF[s] for s in fit.sides])
    return stiffness, None, fit


def _plan_per_joint(tables, stiffness, mapping: str, step_pct: float) -> InfillPlan:
    plans = [plan_infill(t, np.array([k]), mapping, step_pct) for t, k in zip(tables, stiffness)]
    stack = {name: np.concatenate([getattr(p, name) for p in plans])
             for name in ("infill_exact_pct", "infill_pct", "stiffness_quantised_nmm_per_rad",
                          "young_modulus_mpa", "lateral_stiffness_nmm_per_rad",
                          "torsional_stiffness_nmm_per_rad")}
    return InfillPlan(mapping=mapping, step_pct=step_pct, **stack)


def solve_finger(design: Design, finger: FingerSpec) -> FingerSolution:
    """Stage 1: stiffness, routing, scale, infill and predicted motion of one finger."""
    l, h, link = _finger_geometry(finger)
    target = finger.target
    material = design.material
    tables = tuple(
        scale_to_geometry(material.table, FlexureGeometry(
            m.flexure.length_mm, m.flexure.thickness_mm, m.flexure.width_mm))
        for m in finger.modules)
    ranges = np.array([stiffness_range(t, material.mapping) for t in tables])
    try:
        stiffness, ik, fit = _design_from_target(
            finger, (float(ranges[:, 0].max()), float(ranges[:, 1].min())))
        scaling = scale_stiffness(stiffness.stiffness_nmm_per_rad, float(target.force_n[-1]),
                                  ranges[:, 0], ranges[:, 1], finger.actuation.scale,
                                  finger.actuation.max_force_n)
    except SolveError as error:
        field = f"{finger.field}.{error.field}" if error.field else f"{finger.field}"
        raise SolveError(field, error.reason) from None
    infill = _plan_per_joint(tables, scaling.stiffness_nmm_per_rad, material.mapping,
                             material.infill_step_pct)
    force = scaling.factor * target.force_n
    if isinstance(target, JointTrajectory):
        target_tip, method = fingertip_mm(target.angle_rad, l, link), "joint-trajectory"
    else:
        target_tip, method = np.asarray(target.xy_mm), finger.design_method
    sides = np.array(stiffness.sides)
    return FingerSolution(
        finger=finger, stiffness=stiffness, scaling=scaling, tables=tables, infill=infill,
        force_n=force, target_fingertip_mm=target_tip,
        designed=_predict(scaling.stiffness_nmm_per_rad, sides, force, finger, target_tip),
        quantised=_predict(infill.stiffness_quantised_nmm_per_rad, sides, force, finger, target_tip),
        method=method, ik=ik, fit=fit,
    )


def solve(design_path: str | Path) -> tuple[Design, tuple[FingerSolution, ...]]:
    """Load a design and solve every finger, without meshes (``fabgen solve``)."""
    design = load_design(design_path)
    return design, tuple(solve_finger(design, f) for f in design.fingers)


# ---------------------------------------------------------------- parts

@dataclass(frozen=True)
class PartPlan:
    """One printed part: its file stem, role and the shape to build."""

    name: str  # file stem, e.g. "link-03-switched"
    role: str  # "base", "link", "tip" or "flexure"
    index: int  # module index (0 for the base)
    shape: object  # geometry.LinkShape or geometry.FlexureShape


def plan_parts(solution: FingerSolution) -> tuple[PartPlan, ...]:
    """Shapes of the base link, every module's flexure and link, and the tip (proximal first)."""
    from .geometry import FlexureShape, LinkShape

    finger = solution.finger
    sides = solution.stiffness.sides
    n = finger.n_joints
    section = finger.modules[0].flexure

    def link_shape(link, tendon, entry: int, exit_: int, proximal: bool, distal: bool, tip: bool):
        return LinkShape(
            length_mm=link.length_mm, height_mm=link.height_mm, width_mm=link.width_mm,
            flexure_thickness_mm=section.thickness_mm, flexure_width_mm=section.width_mm,
            tab_mm=section.tab_mm, pocket_clearance_mm=link.pocket_clearance_mm,
            tendon_offset_mm=tendon.offset_mm, channel_diameter_mm=tendon.channel_diameter_mm,
            chamfer_mm=tendon.chamfer_mm, entry_side=entry, exit_side=exit_,
            has_proximal_pocket=proximal, has_distal_pocket=distal, has_anchor=tip,
            anchor_diameter_mm=tendon.anchor_diameter_mm, anchor_depth_mm=tendon.anchor_depth_mm)

    plans = [PartPlan("link-00-base", "base", 0, link_shape(
        finger.base_link, finger.modules[0].tendon, sides[0], sides[0], False, True, False))]
    for i, module in enumerate(finger.modules, start=1):
        f = module.flexure
        plans.append(PartPlan(f"flexure-{i:02d}", "flexure", i, FlexureShape(
            length_mm=f.length_mm, tab_mm=f.tab_mm, thickness_mm=f.thickness_mm,
            width_mm=f.width_mm)))
        tip = i == n
        entry, exit_ = sides[i - 1], sides[i - 1] if tip else sides[i]
        kind = "tip" if tip else ROUTING_OF[1 if entry == exit_ else -1]
        plans.append(PartPlan(f"link-{i:02d}-{kind}", "tip" if tip else "link", i, link_shape(
            module.link, module.tendon, entry, exit_, True, not tip, tip)))
    return tuple(plans)


def build_part(plan: PartPlan):
    """The mesh of one planned part (a checked, closed :class:`geometry.Part`)."""
    from .geometry import FlexureShape, build_flexure, build_link

    if isinstance(plan.shape, FlexureShape):
        return build_flexure(plan.shape, plan.name)
    return build_link(plan.shape, plan.name)


# ---------------------------------------------------------------- manifest

def finger_manifest(design: Design, solution: FingerSolution, parts: dict,
                    printed: "PrintFiles") -> dict:
    """The assembly manifest of one finger (plain data; see README for the fields)."""
    from .geometry import link_channel_length_mm, tendon_route_mm

    finger = solution.finger
    n = finger.n_joints
    l, h, _ = _finger_geometry(finger)
    sides = np.array(solution.stiffness.sides)
    plan = solution.infill
    k = solution.stiffness_nmm_per_rad
    k_eq9 = solution.eq9_nmm_per_rad
    q_full = solution.quantised.angle_rad[-1]
    travel = float(np.sum(routed_delta_length_mm(q_full, sides, l, h, finger.tendon_model)))
    links = {plan_.index: plan_ for plan_, _ in parts.values() if plan_.role != "flexure"}
    rest_length = float(sum(link_channel_length_mm(p.shape) for p in links.values()) + np.sum(l))
    joints = []
    for i in range(n):
        spread = solution.stiffness.spread[i]
        table = solution.tables[i]
        joints.append({
            "index": i + 1,
            "routing": ROUTING_OF[int(sides[i])],
            "stiffness_nmm_per_rad": k[i],
            "stiffness_eq9_nmm_per_rad": k_eq9[i],
            "stiffness_eq9_difference_pct": 100.0 * (k_eq9[i] - k[i]) / k[i],
            "stiffness_quantised_nmm_per_rad": plan.stiffness_quantised_nmm_per_rad[i],
            "infill_exact_pct": plan.infill_exact_pct[i],
            "infill_pct": plan.infill_pct[i],
            "young_modulus_mpa": plan.young_modulus_mpa[i],
            "lateral_stiffness_nmm_per_rad": plan.lateral_stiffness_nmm_per_rad[i],
            "torsional_stiffness_nmm_per_rad": plan.torsional_stiffness_nmm_per_rad[i],
            "stiffness_spread": {
                "min_nmm_per_rad": solution.scaling.factor * spread.min_nmm_per_rad,
                "max_nmm_per_rad": solution.scaling.factor * spread.max_nmm_per_rad,
                "cv": spread.cv,
                "samples_used": spread.samples_used,
                "samples_left_out": spread.samples_left_out,
            },
            "flexure_geometry_mm": {"length": table.geometry.length_mm,
                                    "thickness": table.geometry.thickness_mm,
                                    "width": table.geometry.width_mm},
            "max_angle_rad": float(np.max(np.abs(solution.quantised.angle_rad[:, i]))),
            "flexure_part": f"parts/flexure-{i + 1:02d}.stl",
            "plate": {"file": printed.plates[0]["file"], "object_id": i + 1,
                      "object": f"flexure-{i + 1:02d}"},
            "print_settings": printed.flexure_settings,
            "link_part": f"parts/{links[i + 1].name}.stl",
        })
    part_rows = []
    for plan_, part in parts.values():
        part_rows.append({
            "file": f"parts/{plan_.name}.stl",
            "role": plan_.role,
            "module": plan_.index,
            "material": "TPU" if plan_.role == "flexure" else "ABS",
            "infill_pct": plan.infill_pct[plan_.index - 1] if plan_.role == "flexure" else None,
            "channel": None if plan_.role == "flexure" else plan_.shape.channel_kind,
            "volume_mm3": part.volume_mm3,
            "bounds_mm": [list(part.bounds_mm[0]), list(part.bounds_mm[1])],
            "triangles": int(part.faces.shape[0]),
            "shape": dataclasses.asdict(plan_.shape),
            "print_transform": printed.transforms[plan_.name],
            "tendon_route_mm": None if plan_.role == "flexure" else tendon_route_mm(plan_.shape),
        })
    tendon = finger.modules[0].tendon
    act = finger.actuation
    return {
        "fabgen_manifest": 1,
        "design": {"name": design.name, "file": design.path.name, "sha256": design.sha256},
        "finger": finger.name,
        "modules": n,
        "tendon_model": finger.tendon_model,
        "material": {
            "table": design.material.table.name,
            "mapping": plan.mapping,
            "infill_step_pct": plan.step_pct,
            "table_print_settings": design.material.table.print_settings,
        },
        "scale": {"mode": act.scale, "factor": solution.scaling.factor},
        "checks": {"min_wall_mm": design.min_wall_mm},
        "joints": joints,
        "tendon": {
            "required_force_n": solution.scaling.max_force_n,
            "travel_mm": travel,
            "rest_length_mm": rest_length,
            "diameter_mm": tendon.diameter_mm,
            "channel_diameter_mm": tendon.channel_diameter_mm,
        },
        "prediction": {
            "frame": "origin on the flexure mid-plane at the distal face of the base link; "
                     "x along the straight finger, y toward the side straight routing curls it",
            "force_n": solution.force_n,
            "target_fingertip_mm": solution.target_fingertip_mm,
            "fingertip_mm": solution.quantised.fingertip_mm,
            "error_mm": solution.quantised.error_mm,
            "rms_error_mm": solution.quantised.rms_error_mm,
            "max_error_mm": solution.quantised.max_error_mm,
            "designed_rms_error_mm": solution.designed.rms_error_mm,
            "designed_max_error_mm": solution.designed.max_error_mm,
            "designed_fingertip_mm": solution.designed.fingertip_mm,
            "designed_error_mm": solution.designed.error_mm,
            "joint_angles_rad": solution.quantised.angle_rad,
            "per_sample_stiffness_nmm_per_rad":
                solution.scaling.factor * solution.stiffness.per_sample_nmm_per_rad,
        },
        "metrics": {
            "before_quantisation": solution.designed.metrics(),
            "after_quantisation": solution.quantised.metrics(),
        },
        "design_method": _method_record(solution),
        "assembly": [
            "Print the ABS links and the TPU flexures (each flexure at its joints[].infill_pct).",
            "From link-00-base, push each flexure's tabs into the pockets of the links on both "
            "sides, in file order: base, flexure-01, link-01, flexure-02, ... tip.",
            "Thread the tendon from the base's proximal face through every channel and knot or "
            "crimp it in the tip's anchor pocket.",
        ],
        "parts": part_rows,
        "plates": list(printed.plates),
        "profiles": list(printed.profiles),
        "warnings": list(solution.warnings),
    }


def _method_record(solution: FingerSolution) -> dict:
    """How the stiffness was designed, with what the method says about its own result."""
    finger = solution.finger
    record: dict = {"method": solution.method}
    if solution.ik is not None:
        record["ik_residual_mm"] = solution.ik.residual_mm
        record["ik_max_residual_mm"] = solution.ik.max_residual_mm
        record["samples_left_out"] = [s.samples_left_out for s in solution.stiffness.spread]
    if solution.fit is not None:
        fit = solution.fit
        record.update({
            "match": finger.match,
            "sensitivity_mm_per_log_k": fit.sensitivity_mm,
            "sensitivity_normalised": fit.sensitivity,
            "identifiability_mm_per_log_k": fit.identifiability_mm,
            "poorly_determined_joints": [i + 1 for i in fit.poorly_determined],
            "routing_changed_from_papers_method": [i + 1 for i in fit.flipped],
            "ratio_span_at_material_limit": fit.span_limited,
            "warning": fit.warning,
        })
    return record


# ---------------------------------------------------------------- report

def _finger_outline(q: np.ndarray, flexure_mm: np.ndarray, links: list[dict], base: dict):
    """Outline polylines of the finger at joint angles ``q``: link rectangles and flexure arcs."""
    points, heading = chain_poses_mm(q[None, :], flexure_mm, np.array([k["length_mm"] for k in links]))

    def rectangle(x, y, theta, length, height):
        corners = np.array([[0, -height / 2], [length, -height / 2], [length, height / 2],
                            [0, height / 2], [0, -height / 2]])
        c, s = np.cos(theta), np.sin(theta)
        return corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])

    outlines = [rectangle(-base["length_mm"], 0.0, 0.0, base["length_mm"], base["height_mm"])]
    for i, link in enumerate(links):
        start, theta = points[0, 2 * i], heading[0, 2 * i]
        fractions = np.linspace(0.0, 1.0, 9)
        arc = np.stack(arc_chord_mm(q[i] * fractions, flexure_mm[i] * fractions), axis=1)
        c, s = np.cos(theta), np.sin(theta)
        outlines.append(arc @ np.array([[c, s], [-s, c]]) + start)
        end, theta = points[0, 2 * i + 1], heading[0, 2 * i + 1]
        outlines.append(rectangle(end[0], end[1], theta, link["length_mm"], link["height_mm"]))
    return tuple(outlines)


def report_data(manifest: dict):
    """What the report draws, from a finger's manifest alone (so ``fabgen report`` needs no rebuild)."""
    from .export.report import ReportData

    prediction = manifest["prediction"]
    joints = manifest["joints"]
    shapes = {row["module"]: row["shape"] for row in manifest["parts"] if row["role"] != "flexure"}
    links = [shapes[i] for i in range(1, len(joints) + 1)]
    flexure = np.array([j["flexure_geometry_mm"]["length"] for j in joints])
    force = np.array(prediction["force_n"], dtype=float)
    angles = np.array(prediction["joint_angles_rad"], dtype=float)
    picks = np.unique(np.round(np.linspace(0, len(force) - 1, 4)).astype(int))
    poses = tuple((f"{force[k]:.3g} N" if k else "rest", _finger_outline(angles[k], flexure, links, shapes[0]))
                  for k in picks)
    per_sample = prediction.get("per_sample_stiffness_nmm_per_rad")
    method = manifest.get("design_method", {}).get("method", "joint-trajectory")
    has_samples = per_sample is not None and method != "fit"
    floats = lambda key: np.array(prediction[key], dtype=float)  # noqa: E731
    return ReportData(
        title=f"{manifest['design']['name']} / {manifest['finger']}",
        method={"fit": "constant-stiffness fit", "paper": "paper's method (IK + eq. 9 mean)",
                "joint-trajectory": "joint trajectory, eq. 9"}.get(method, method),
        force_n=force, target_xy_mm=floats("target_fingertip_mm"),
        predicted_xy_mm=floats("fingertip_mm"), designed_xy_mm=floats("designed_fingertip_mm"),
        error_mm=floats("error_mm"), designed_error_mm=floats("designed_error_mm"), poses=poses,
        stiffness_nmm_per_rad=np.array([j["stiffness_nmm_per_rad"] for j in joints], dtype=float),
        stiffness_quantised_nmm_per_rad=np.array(
            [j["stiffness_quantised_nmm_per_rad"] for j in joints], dtype=float),
        infill_pct=np.array([j["infill_pct"] for j in joints], dtype=float),
        routing=tuple(j["routing"] for j in joints),
        per_sample_force_n=force[1:] if has_samples else None,
        per_sample_nmm_per_rad=np.array(per_sample, dtype=float) if has_samples else None,
        spread_cv=np.array([j["stiffness_spread"]["cv"] for j in joints], dtype=float),
        samples_left_out=np.array([j["stiffness_spread"]["samples_left_out"] for j in joints]),
    )


def report_files(manifest: dict) -> dict[str, bytes]:
    """The report folder of one finger, by file name."""
    from .export.report import export_report

    return export_report(report_data(manifest),
                         np.array(manifest["prediction"]["joint_angles_rad"], dtype=float))


def report(folder: str | Path, progress: Progress = _no_progress) -> tuple[Path, ...]:
    """``fabgen report``: re-render every finger's report below ``folder`` from its manifest."""
    from .validation import finger_prefixes

    root = Path(folder)
    tree = {name: data for name, data in read_tree(root).items() if name.endswith("manifest.json")}
    prefixes = finger_prefixes(tree)
    if not prefixes:
        raise ValidationInputError(f"{root}: no manifest.json found: not a fabgen build output")
    written = []
    for done, prefix in enumerate(prefixes):
        progress(f"report {prefix or root.name}", done, len(prefixes))
        try:
            manifest = json.loads(tree[f"{prefix}manifest.json"])
            files = report_files(manifest)
        except (KeyError, TypeError, ValueError) as error:
            raise ValidationInputError(f"{prefix}manifest.json: cannot draw a report from it ({error})") from None
        target = root / prefix / "report"
        _write_tree(target, files)
        written += [target / name for name in sorted(files)]
    return tuple(written)


# ---------------------------------------------------------------- build

@dataclass(frozen=True)
class BuildResult:
    """What :func:`build` wrote."""

    out_dir: Path
    files: tuple[Path, ...]
    solutions: tuple[FingerSolution, ...]


ORIENTATION = {"flexure": "flat-flexure", "base": "link-upright", "link": "link-upright",
               "tip": "link-upright"}
BED_MM = (200.0, 200.0)


def _print_transform(vertices: np.ndarray, orientation: str) -> np.ndarray:
    """4 × 4 transform from a part's local frame to its print orientation, resting on z = 0."""
    from .export.plate import ROTATION

    transform = np.eye(4)
    transform[:3, :3] = ROTATION[orientation]
    transform[2, 3] = -float(np.min(vertices @ ROTATION[orientation][2]))
    return transform


@dataclass(frozen=True, eq=False)
class PrintFiles:
    """The files a user prints from, and what the manifest says about them."""

    files: dict[str, bytes]
    transforms: dict[str, np.ndarray]  # part name -> local-to-STL transform
    plates: tuple[dict, ...]
    profiles: tuple[str, ...]
    flexure_settings: dict[str, dict[str, str]]  # slicer -> settings the table assumes


def print_files(finger_name: str, parts: dict, infill_by_part: dict[str, float],
                thickness_mm: float) -> PrintFiles:
    """STLs in print orientation, the TPU and ABS 3MF plates and the slicer profiles of a finger."""
    from .export.plate import layout_plate
    from .export.slicer_profile import (SLICERS, export_orca_json, export_prusa_ini,
                                        flexure_print_settings, plate_print_config,
                                        profile_template, profile_values)
    from .export.stl import export_stl
    from .export.threemf import export_3mf

    files: dict[str, bytes] = {}
    transforms = {}
    for name, (plan, part) in parts.items():
        transform = _print_transform(part.vertices_mm, ORIENTATION[plan.role])
        transforms[name] = transform
        placed = part.vertices_mm @ transform[:3, :3].T + transform[:3, 3]
        files[f"parts/{name}.stl"] = export_stl(placed, part.faces, header=f"fabgen {name}")
    plates = []
    for material, roles, orientation in (("tpu", ("flexure",), "flat-flexure"),
                                         ("abs", ("base", "link", "tip"), "link-upright")):
        chosen = [(name, part.vertices_mm, part.faces) for name, (plan, part) in parts.items()
                  if plan.role in roles]
        plate_name = f"{finger_name}-{material}"
        infill = {n: infill_by_part[n] for n, _, _ in chosen} if material == "tpu" else None
        items = layout_plate(chosen, orientation, infill_pct=infill, bed_mm=BED_MM,
                             plate_name=plate_name)
        files[f"{plate_name}.3mf"] = export_3mf(
            items, plate_name=plate_name,
            print_config=plate_print_config(material, thickness_mm if material == "tpu" else None))
        plates.append({
            "file": f"{plate_name}.3mf", "material": material.upper(), "bed_mm": list(BED_MM),
            "orientation": orientation,
            "objects": [{"id": i, "name": item.name, "infill_pct": item.infill_pct,
                         "transform": item.transform} for i, item in enumerate(items, start=1)],
        })
    writers = {"prusaslicer": ("ini", export_prusa_ini), "orcaslicer": ("json", export_orca_json)}
    for slicer, (ext, write) in writers.items():
        jobs = [(f"{slicer}-tpu-plate", "tpu", None), (f"{slicer}-abs", "abs", None)]
        jobs += [(f"{slicer}-{name}", "tpu", pct) for name, pct in infill_by_part.items()]
        for stem, material, pct in jobs:
            values = profile_values(slicer, material, infill_pct=pct, name=stem,
                                    thickness_mm=thickness_mm if material == "tpu" else None)
            files[f"profiles/{stem}.{ext}"] = write(profile_template(slicer, material), values)
    return PrintFiles(
        files=files, transforms=transforms, plates=tuple(plates),
        profiles=tuple(sorted(n for n in files if n.startswith("profiles/"))),
        flexure_settings={s: flexure_print_settings(s, thickness_mm) for s in SLICERS})


def finger_files(design: Design, solution: FingerSolution,
                 progress: Progress = _no_progress, with_report: bool = False) -> dict[str, bytes]:
    """All files of one finger, by path relative to the finger's folder."""
    from .export.jsondoc import export_json

    plans = plan_parts(solution)
    parts = {}
    for done, plan in enumerate(plans):
        progress(f"{solution.finger.name}: {plan.name}", done, len(plans))
        parts[plan.name] = (plan, build_part(plan))
    progress(f"{solution.finger.name}: plates and profiles", len(plans), len(plans))
    infill = {plan.name: float(solution.infill.infill_pct[plan.index - 1])
              for plan, _ in parts.values() if plan.role == "flexure"}
    printed = print_files(solution.finger.name, parts, infill,
                          solution.finger.modules[0].flexure.thickness_mm)
    files = dict(printed.files)
    manifest = finger_manifest(design, solution, parts, printed)
    files["manifest.json"] = export_json(manifest)
    if with_report:
        progress(f"{solution.finger.name}: report", len(plans), len(plans))
        # drawn from the manifest as written, exactly as `fabgen report` redraws it
        rendered = report_files(json.loads(files["manifest.json"]))
        files.update({f"report/{name}": data for name, data in rendered.items()})
    return files


def _write_tree(target: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into a fresh folder beside ``target``, then swap it into place."""
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    old = None
    try:
        for relative, data in sorted(files.items()):
            path = staging / relative
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            os.replace(target, old)
        os.replace(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if old is not None and not target.exists():
            os.replace(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def build(design_path: str | Path, out_dir: str | Path = "out",
          progress: Progress = _no_progress, report: bool | None = None) -> BuildResult:
    """``fabgen build``: every file of every finger under ``out_dir/<design name>/``.

    ``report``: draw each finger's report (matplotlib, about 0.6 s); ``None``
    draws it for fingers with a fingertip target, where comparing paths is the
    point. Nothing is written unless every stage of every finger succeeds.
    """
    design = load_design(design_path)
    files: dict[str, bytes] = {}
    solutions = []
    for finger in design.fingers:
        progress(f"{finger.name}: solving", 0, 1)
        solution = solve_finger(design, finger)
        solutions.append(solution)
        with_report = report if report is not None else isinstance(finger.target, FingertipTrajectory)
        for relative, data in finger_files(design, solution, progress, with_report).items():
            files[f"{finger.name}/{relative}"] = data
    progress("checking parts", 0, 1)
    report = validate_files(files, progress)
    if not report.passed:
        first = report.failures[0]
        raise GeometryError(
            f"{len(report.failures)} check(s) failed, nothing written; first: {first.finger}/"
            f"{first.item} {first.check}: {first.measured} (required {first.required})")
    target = Path(out_dir) / design.name
    _write_tree(target, files)
    return BuildResult(out_dir=target, files=tuple(target / r for r in sorted(files)),
                       solutions=tuple(solutions))


def read_tree(folder: str | Path) -> dict[str, bytes]:
    """Every file below ``folder`` by its relative POSIX path (for :func:`validate`)."""
    root = Path(folder)
    if not root.is_dir():
        raise ValidationInputError(f"{root}: not a folder")
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def validate(folder: str | Path, json_path: str | Path | None = None,
             junit_path: str | Path | None = None,
             progress: Progress = _no_progress) -> ValidationReport:
    """``fabgen validate``: check a build's output folder (a design's or one finger's).

    Writes the report as JSON and/or JUnit XML when paths are given.
    """
    from .export.jsondoc import export_json
    from .export.junit import export_junit

    report = validate_files(read_tree(folder), progress)
    outputs = {json_path: lambda: export_json(report.as_dict()),
               junit_path: lambda: export_junit(report.ordered())}
    for path, render in outputs.items():
        if path is not None:
            _write_file(Path(path), render())
    return report


def _write_file(path: Path, data: bytes) -> None:
    """Write one file atomically (temporary file in the same folder, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


__all__ = ["BuildResult", "DesignError", "FingerSolution", "Prediction", "build", "finger_files",
           "plan_parts", "read_tree", "report", "report_data", "report_files", "solve",
           "solve_finger", "validate"]

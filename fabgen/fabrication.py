"""Stages 2 and 3 of a build: the parts of a finger and the bytes of every file to print.

:func:`plan_parts` turns a :class:`~fabgen.solution.FingerSolution` into the
shapes of the base, every flexure and link, and the tip; :func:`build_part`
meshes one with manifold3d; :func:`print_files` lays them out for printing
(STLs in print orientation, the TPU and ABS 3MF plates, slicer profiles) and
:func:`finger_manifest` says what was made. :func:`finger_files` runs them for
one finger. Nothing here writes to disk.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .design import Design
from .drawing import report_files
from .enums import Side
from .mechanics.tendon import routed_delta_length_mm
from .solution import FingerSolution

Progress = Callable[[str, int, int], None]  # (what, done, total)


def no_progress(what: str, done: int, total: int) -> None:
    return None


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
        kind = "tip" if tip else Side(1 if entry == exit_ else -1).label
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
    l, h = solution.chain.flexure_length_mm, solution.chain.offset_mm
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
            "routing": Side(int(sides[i])).label,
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
        "design": {"name": design.name, "file": design.path.name, "sha256": design.sha256,
                   "target_file": finger.target.source, "target_sha256": finger.target.sha256},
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
                 progress: Progress = no_progress, with_report: bool = False) -> dict[str, bytes]:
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

"""Stage 1 of a build: what fabgen decides for one finger, before any mesh.

Joint stiffness from the target (eq. 9 and its consistent form, the paper's
IK method, or the constant-stiffness fit), routing (Remark 3), scale (Remark 1),
infill on the material table, and the predicted motion of the designed and of
the quantised finger (forward statics). Pure: no files, no meshes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import Design, FingerSpec, FingertipTrajectory, JointTrajectory
from .errors import SolveError
from .materials import (FlexureGeometry, InfillPlan, MaterialTable, plan_infill, scale_to_geometry,
                        stiffness_range)
from .mechanics.fit import (WARN_RMS_FRACTION_OF_LENGTH, FitResult, fit_stiffness, paper_method,
                            tracking_error)
from .mechanics.ik import IKResult
from .mechanics.scale import Scaling, scale_stiffness
from .mechanics.statics import fingertip_mm, solve_joint_angles_rad
from .mechanics.stiffness import ROUTING_OF, SIDE_OF, StiffnessDesign, design_stiffness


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
        length = self.finger.rest_fingertip_mm[0]
        if self.method == "paper" and self.designed.rms_error_mm > WARN_RMS_FRACTION_OF_LENGTH * length:
            out.append(
                f"the paper's method misses the target by {self.designed.rms_error_mm:.3g} mm RMS "
                f"({self.designed.max_error_mm:.3g} mm at worst): the inverse kinematics of a "
                "redundant finger need not pick the motion the finger makes; design_method: fit "
                "searches the stiffness against the path itself")
        act = self.finger.actuation
        if act.scale == "fit-material" and act.max_force_n is not None \
                and self.scaling.max_force_n > act.max_force_n:
            out.append(f"the scaled finger needs {self.scaling.max_force_n:.3g} N, more than "
                       f"actuation.max_force_n = {act.max_force_n:g} N")
        return tuple(out)


def finger_geometry(finger: FingerSpec):
    l = np.array([m.flexure.length_mm for m in finger.modules])
    h = np.array([m.tendon.offset_mm for m in finger.modules])
    link = np.array([m.link.length_mm for m in finger.modules])
    return l, h, link


def _predict(stiffness, sides, force_n, finger: FingerSpec, target_tip: np.ndarray) -> Prediction:
    l, h, link = finger_geometry(finger)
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
    l, h, link = finger_geometry(finger)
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
    l, h, link = finger_geometry(finger)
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

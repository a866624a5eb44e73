"""Stage 1 of a build: what fabgen decides for one finger, before any mesh.

Joint stiffness from the target (eq. 9 and its consistent form, the paper's
IK method, or the constant-stiffness fit), routing (Remark 3), scale (Remark 1),
infill on the material table (the whole-step lattice point whose printed finger
tracks best, :mod:`fabgen.mechanics.quantise`), and the predicted motion of the
designed, the plainly rounded and the printed finger (forward statics). Pure: no
files, no meshes.

The finger's geometry is built once, :func:`finger_chain`. The fit already
returns the designed finger's motion, eq. (9) along it and its window of
scales; only the paper's method and joint targets need forward statics for the
designed finger.

Under gravity (``loads.gravity``, :mod:`fabgen.mechanics.gravity`) the design
needs the parts' masses, which depend on the routing (a crossing channel) and
the flexures' infill: :func:`solve_finger` designs the weightless finger first,
weighs its parts (``weigh``, :mod:`fabgen.masses`), designs again with that
weight (eq. 9 and the fit account for it), and predicts the printed finger with
the masses of its own routing and infill. The weightless design's printed finger,
held the same way, is kept for comparison (``weightless``).
"""

from __future__ import annotations

import dataclasses
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from .design import Design, FingerSpec, FingertipTrajectory, JointTrajectory, LinkSpec
from .design.assembly import FitSpec
from .enums import Branch, DesignMethod, InfillMapping, ScaleMode
from .errors import SolveError
from .materials import (FlexureGeometry, InfillPlan, MaterialTable, plan_infill, scale_to_geometry,
                        stiffness_range, unknown_outputs)
from .geometry.shapes import crossing_turning_rad
from .materials.mapping import infill_lattice
from .mechanics.chain import Chain, flexure_pose
from .mechanics.fitmodel import FitModel
from .mechanics.quantise import Lattice, QuantisedDesign, quantise
from .mechanics.fit import WARN_RMS_FRACTION_OF_LENGTH, FitResult, fit_stiffness
from .mechanics.ik import IKResult
from .mechanics.loads import FingerLoads, finger_loads
from .mechanics.paper import paper_method
from .mechanics.path import FingertipTarget, TrackingError, tracking_error
from .mechanics.scale import Scaling, material_window
from .mechanics.statics import equilibrium, raise_first_problem, solve_joint_angles_rad
from .mechanics.stiffness import StiffnessDesign, design_stiffness


@dataclass(frozen=True, eq=False)
class Prediction:
    """Forward statics of a finger at the target's forces."""

    angle_rad: np.ndarray  # samples × joints
    fingertip_mm: np.ndarray  # samples × 2
    error_mm: np.ndarray  # distance to the target fingertip (or path, for match: path), per sample

    @classmethod
    def of(cls, tracking: TrackingError) -> "Prediction":
        return cls(angle_rad=tracking.angle_rad, fingertip_mm=tracking.predicted_xy_mm,
                   error_mm=tracking.error_mm)

    @property
    def rms_error_mm(self) -> float:
        """Over the samples where the finger has an equilibrium (all, but on the extending branch)."""
        return float(np.sqrt(np.nanmean(self.error_mm**2)))

    @property
    def max_error_mm(self) -> float:
        return float(np.nanmax(self.error_mm))

    @property
    def end_error_mm(self) -> float:
        return float(self.error_mm[-1])

    @property
    def complete(self) -> bool:
        """Every sample has an equilibrium."""
        return bool(np.all(np.isfinite(self.error_mm)))


@dataclass(frozen=True, eq=False)
class FingerSolution:
    """Everything fabgen decides for one finger, before any mesh."""

    finger: FingerSpec
    chain: Chain
    stiffness: StiffnessDesign  # in the trajectory's own force units
    scaling: Scaling  # the designed (continuous) finger's scale
    tables: tuple[MaterialTable, ...]  # per joint, for its flexure geometry
    infill: InfillPlan  # infill_pct: the printed lattice point
    force_n: np.ndarray  # the printed finger's tendon force per sample
    target_fingertip_mm: np.ndarray
    designed: Prediction  # continuous stiffness, at its own scale's forces
    quantised: Prediction  # the printed finger: the chosen lattice point, at force_n
    rounded: Prediction | None = None  # plain rounding of the designed infill
    printed_scaling: Scaling | None = None  # the printed finger's scale (its force re-optimised)
    extending: Prediction | None = None  # the printed finger letting the tendon out (NaN: no
    # equilibrium inside the model's range at that force)
    method: DesignMethod = DesignMethod.JOINT_TRAJECTORY  # or paper / fit for a fingertip target
    ik: IKResult | None = None  # paper's method: inverse kinematics per sample
    fit: FitResult | None = None  # the constant-stiffness fit
    weights: object | None = None  # the parts' masses the printed finger has (fabgen.masses), when
    # weighed; the statics carried them where the finger has weight (chain.gravity)
    weightless: Prediction | None = None  # with weight: the design that ignores it, printed, held so
    loads: FingerLoads | None = None  # weight moments, sag, grasp force, actuator (mechanics.loads)
    gravity_note: str | None = None  # why the design under gravity fell back to the weightless one

    @property
    def stiffness_nmm_per_rad(self) -> np.ndarray:
        return self.scaling.stiffness_nmm_per_rad

    @property
    def printed(self) -> Scaling:
        """The printed finger's stiffness and tendon force (the lattice point's scale)."""
        return self.printed_scaling if self.printed_scaling is not None else self.scaling

    @property
    def eq9_nmm_per_rad(self) -> np.ndarray:
        return self.scaling.factor * self.stiffness.eq9_nmm_per_rad + self.stiffness.offset()

    @property
    def warnings(self) -> tuple[str, ...]:
        """What the user should know although the design went through."""
        out = [] if self.fit is None else [w for w in (self.fit.warning, self.fit.routing_warning) if w]
        unknown = unknown_outputs(self.tables[0])  # a calibrated table: no E, lateral, torsional
        out += [unknown] if unknown else []
        length = self.chain.length_mm
        if self.method == DesignMethod.PAPER \
                and self.designed.rms_error_mm > WARN_RMS_FRACTION_OF_LENGTH * length:
            out.append(
                f"the paper's method misses the target by {self.designed.rms_error_mm:.3g} mm RMS "
                f"({self.designed.max_error_mm:.3g} mm at worst): the inverse kinematics of a "
                "redundant finger need not pick the motion the finger makes; design_method: fit "
                "searches the stiffness against the path itself")
        act = self.finger.actuation
        if ScaleMode(act.scale) is ScaleMode.FIT_MATERIAL and act.max_force_n is not None \
                and self.printed.max_force_n > act.max_force_n:
            out.append(f"the scaled finger needs {self.printed.max_force_n:.3g} N, more than "
                       f"actuation.max_force_n = {act.max_force_n:g} N")
        if self.gravity_note is not None:
            out.append(self.gravity_note)
        if self.loads is not None:
            out += list(self.loads.warnings)
        if self.extending is not None and not self.extending.complete:
            first = int(np.argmax(~np.isfinite(self.extending.error_mm)))
            out.append(f"letting the tendon out (friction mu = {self.chain.friction_mu:g}), the "
                       f"finger would bend past its range from {self.force_n[first]:.3g} N on: "
                       "the extending branch is left out there")
        return tuple(out)


def touch_angle_rad(proximal: LinkSpec, distal: LinkSpec, flexure_length_mm: float) -> float:
    """Where two box links on a flexure first touch: their outlines' hulls
    (:func:`fabgen.geometry.contact.first_touch_angle_rad`; ``2 l / H`` for equal heights)."""
    from .geometry.contact import first_touch_angle_rad

    def box(link: LinkSpec) -> np.ndarray:
        x, y = link.length_mm, link.height_mm / 2
        return np.array([[0.0, -y], [x, -y], [x, y], [0.0, y]])

    return first_touch_angle_rad(box(proximal), box(distal),
                                 lambda q: flexure_pose(proximal.length_mm, flexure_length_mm, q), 1)


def finger_chain(finger: FingerSpec, depth_clearance_mm: float = FitSpec().depth_clearance_mm) -> Chain:
    """The finger's planar chain: flexure lengths, tendon offsets, link lengths, tendon model,
    where the links touch (their box outlines), the tendon's friction and each link's channel
    turning were it to cross (:func:`fabgen.geometry.shapes.crossing_turning_rad`; its pockets are
    the tab plus ``assembly.fit.depth_clearance_mm`` deep)."""
    modules = finger.modules
    links = (finger.base_link,) + tuple(m.link for m in modules)
    touch, seen = [], {}
    for i, m in enumerate(modules):
        key = (links[i], links[i + 1], m.flexure.length_mm)
        if key not in seen:
            seen[key] = touch_angle_rad(*key)
        touch.append(seen[key])
    turn = [0.0] + [crossing_turning_rad(m.link.length_mm, m.tendon.offset_mm,
                                         m.flexure.tab_mm + depth_clearance_mm)
                    for m in modules[:-1]]
    return Chain.of([m.flexure.length_mm for m in modules], [m.tendon.offset_mm for m in modules],
                    [m.link.length_mm for m in modules], finger.tendon_model,
                    touch_angle_rad=np.array(touch), friction_mu=finger.friction_mu,
                    crossing_turn_rad=np.array(turn))


@contextmanager
def _within(field: str):
    """Mechanics errors name joints; here they get the design field they belong to."""
    try:
        yield
    except SolveError as error:
        raise error.within(field) from None


def _checked_target(finger: FingerSpec, chain: Chain) -> FingertipTarget:
    """What every prediction is compared with: the target fingertip (the fit's own measure)."""
    target = finger.target
    if isinstance(target, JointTrajectory):
        return FingertipTarget.of(chain.tip_pose_mm(target.angle_rad)[0], target.force_n)
    return FingertipTarget.of(target.xy_mm, target.force_n, finger.match, target.phi_rad)


def _design_from_target(finger: FingerSpec, chain: Chain, ranges: np.ndarray):
    """Stiffness, routing and the window of scales: eq. (9), the paper's IK method, or the fit."""
    target = finger.target
    if isinstance(target, FingertipTrajectory) \
            and DesignMethod(finger.design_method) is DesignMethod.FIT:
        fixed = ScaleMode(finger.actuation.scale) is ScaleMode.FIXED_FORCE
        fit = fit_stiffness(chain, target.xy_mm, target.force_n, finger.match, target.phi_rad,
                            k_range_nmm_per_rad=(ranges[:, 0], ranges[:, 1]),
                            routing=finger.routing,
                            max_force_n=finger.actuation.max_force_n if fixed else None)
        return fit.design, fit.window, None, fit
    ik = None
    if isinstance(target, JointTrajectory):
        stiffness = design_stiffness(chain, target.angle_rad, target.force_n, finger.routing)
    else:
        ik, stiffness = paper_method(chain, target.xy_mm, target.force_n, target.phi_rad,
                                     finger.routing)
    window = material_window(stiffness.stiffness_nmm_per_rad, float(target.force_n[-1]),
                             ranges[:, 0], ranges[:, 1], stiffness.offset_nmm_per_rad)
    return stiffness, window, ik, None


def _plan_per_joint(tables, stiffness, mapping: InfillMapping, step_pct: float,
                    infill_pct=None) -> InfillPlan:
    """Each joint's infill on its own table; the joints with equal tables are planned in one
    call (elementwise, so the same figures): a call per joint inverted the table 50 times for a
    50-module finger, 0.25 s of its build (measured)."""
    groups: dict[int, list[int]] = {}
    for j, table in enumerate(tables):
        groups.setdefault(next(i for i in range(j + 1) if tables[i] == table), []).append(j)
    names = ("infill_exact_pct", "infill_pct", "infill_rounded_pct", "stiffness_quantised_nmm_per_rad",
             "young_modulus_mpa", "lateral_stiffness_nmm_per_rad", "torsional_stiffness_nmm_per_rad")
    stack = {name: np.empty(len(tables)) for name in names}
    for first, joints in groups.items():
        chosen = None if infill_pct is None else np.asarray(infill_pct, dtype=float)[joints]
        plan = plan_infill(tables[first], np.asarray(stiffness, dtype=float)[joints], mapping,
                           step_pct, chosen)
        for name in names:
            stack[name][joints] = getattr(plan, name)
    return InfillPlan(mapping=InfillMapping(mapping), step_pct=step_pct, **stack)


def _quantised(finger: FingerSpec, chain: Chain, checked: FingertipTarget, tables, ranges,
               design: Design, sides, plain: InfillPlan, scaling: Scaling) -> QuantisedDesign:
    """The lattice point whose printed finger tracks the target best (mechanics.quantise)."""
    material = design.material
    lattice = Lattice(*zip(*(infill_lattice(t, material.mapping, material.infill_step_pct)
                             for t in tables)))
    fixed = ScaleMode(finger.actuation.scale) is ScaleMode.FIXED_FORCE
    model = FitModel.of(chain, checked, ranges[:, 0], ranges[:, 1],
                        finger.actuation.max_force_n if fixed else None)
    return quantise(model, np.array(sides, dtype=float), lattice, plain.infill_exact_pct,
                    scaling.factor)


def extending_branch(chain: Chain, stiffness_nmm_per_rad, sides, checked: FingertipTarget,
                     force_n) -> Prediction:
    """The finger letting the tendon out at ``force_n``: friction raises the tension toward the
    tip (:mod:`fabgen.mechanics.friction`). Samples whose equilibrium would leave the model's
    range are NaN (and said so in the warnings), not an error: the flexing branch is the design's."""
    eq = equilibrium(chain, stiffness_nmm_per_rad, sides, force_n, Branch.EXTENDING)
    return _held(chain, eq, checked.with_force(force_n))


def _held(chain: Chain, eq, checked: FingertipTarget) -> Prediction:
    """The prediction of equilibria ``eq``: NaN at the samples with none inside the model's range."""
    ok = np.all(eq.ok, axis=1)
    q = np.where(ok[:, None], eq.angle_rad, 0.0)
    tip, heading = chain.tip_pose_mm(q)
    nan = np.where(ok, 1.0, np.nan)
    error = checked.errors(tip, q, heading).error_mm
    return Prediction(angle_rad=q * nan[:, None], fingertip_mm=tip * nan[:, None],
                      error_mm=error * nan)


def solve_finger(design: Design, finger: FingerSpec, weigh=None) -> FingerSolution:
    """Stage 1: stiffness, routing, scale, infill and predicted motion of one finger.

    ``weigh(sides, infill_pct)`` gives the parts' weights (:func:`fabgen.masses.finger_weights`
    for this finger); a finger under gravity needs it (module docstring), one without it is
    weighed only when it is given (for its manifest).
    """
    chain = finger_chain(finger, design.assembly.fit.depth_clearance_mm)
    solution = _solve_on(design, finger, chain)
    gravity = finger.loads.gravity
    if weigh is None:
        if gravity is not None:
            raise SolveError(f"{finger.field}.loads.gravity", (
                "the finger's weight needs its parts' masses: solve it through fabgen.pipeline "
                "(solve or build), which weighs them"))
        return _with_loads(solution)
    weights = weigh(solution.stiffness.sides, solution.infill.infill_pct)
    if gravity is None:
        return _with_loads(dataclasses.replace(solution, weights=weights))
    from .mechanics.gravity import Gravity

    def held(masses) -> Chain:
        return chain.replaced(gravity=Gravity(gravity.acceleration_m_per_s2, masses))

    first, base = held(weights.masses), weights
    weightless = _printed_prediction(first, solution)
    try:
        weighted = _solve_on(design, finger, first)
        weights = weigh(weighted.stiffness.sides, weighted.infill.infill_pct)
        final = held(weights.masses)
        with _within(finger.field):
            printed = _printed_prediction(final, weighted, strict=True)
    except SolveError as error:  # no design under the weight: the weightless one, held so
        reason = f"held with gravity {_gravity_text(gravity)} (loads.gravity): {error.reason}"
        weighted, final, weights, printed = _weightless_held(solution, first, base, reason, error)
    else:
        if _rms(weightless) < printed.rms_error_mm:  # the fit under the weight did worse
            weighted, final, weights, printed = _weightless_held(solution, first, base, (
                f"held with gravity {_gravity_text(gravity)} (loads.gravity): the design with the "
                f"weight misses it by {printed.rms_error_mm:.3g} mm RMS, the weightless design "
                f"by less"), None)
    return _with_loads(dataclasses.replace(weighted, chain=final, quantised=printed,
                               extending=extending_branch(
                                   final, weighted.printed.stiffness_nmm_per_rad,
                                   weighted.stiffness.sides, _checked_target(finger, final),
                                   weighted.force_n),
                               weights=weights, weightless=weightless))


def _rms(prediction: Prediction) -> float:
    error = prediction.error_mm
    return float(np.sqrt(np.mean(error**2))) if np.all(np.isfinite(error)) else float("inf")


def _weightless_held(solution, chain, weights, reason: str, error: SolveError | None):
    """The weightless design's printed finger held under the weight (``chain``), with a note why;
    a :class:`SolveError` when it too leaves the model's range."""
    field = solution.finger.field
    try:
        with _within(field):
            printed = _printed_prediction(chain, solution, strict=True)
    except SolveError as held_error:
        raise SolveError((error.field if error else "") or field, (
            f"{reason}; and the weightless design, held so: {held_error.reason}"),
            error.joint if error else None) from None
    note = (f"no design tracks the target {reason}; the parts are the weightless design's, whose "
            f"printed finger held this way misses the target by {printed.rms_error_mm:.3g} mm RMS")
    return dataclasses.replace(solution, gravity_note=note), chain, weights, printed


def _with_loads(solution: FingerSolution) -> FingerSolution:
    """The solution with its printed finger's loads: weight, sag, grasp force and actuator."""
    act, printed = solution.finger.actuation, solution.printed
    full = act.max_force_n if act.max_force_n is not None else printed.max_force_n
    with _within(f"{solution.finger.field}.loads"):
        loads = finger_loads(solution.chain, printed.stiffness_nmm_per_rad, solution.stiffness.sides,
                             solution.quantised.angle_rad, solution.force_n, float(full),
                             solution.finger.loads.grasp_samples, act.spool_radius_mm,
                             act.closing_time_s, solution.infill.lateral_stiffness_nmm_per_rad,
                             solution.infill.torsional_stiffness_nmm_per_rad)
    return dataclasses.replace(solution, loads=loads)


def _gravity_text(gravity) -> str:
    x, y, z = gravity.acceleration_m_per_s2
    return f"[{x:.4g}, {y:.4g}, {z:.4g}] m/s²"


def _printed_prediction(chain: Chain, solution: "FingerSolution", strict: bool = False) -> Prediction:
    """The printed finger of ``solution`` on ``chain`` (another weight): NaN where it has no
    equilibrium inside the model's range (``strict``: a :class:`SolveError` naming the joint)."""
    checked = _checked_target(solution.finger, chain).with_force(solution.force_n)
    eq = equilibrium(chain, solution.printed.stiffness_nmm_per_rad, solution.stiffness.sides,
                     solution.force_n, Branch.FLEXING)
    if strict:
        raise_first_problem(chain, eq, solution.force_n, Branch.FLEXING)
    return _held(chain, eq, checked)


def _check_printed(chain: Chain, stiffness_nmm_per_rad, sides, force_n, field: str, step_pct: float):
    """Refuse, at solve, a printed finger (the lattice point chosen) that leaves the statics' range
    at one of the target's forces: the lattice search returns its best point even when every
    point it tried does (a coarse ``infill_step_pct``), and the build would then refuse it only
    after every mesh (its ruler check, the property run found)."""
    try:
        solve_joint_angles_rad(chain, stiffness_nmm_per_rad, sides, force_n, Branch.FLEXING)
    except SolveError as error:
        raise SolveError(field, f"the printed finger (its infill in {step_pct:g} % steps, "
                         f"material.infill_step_pct) leaves the model's range: {error.reason}",
                         error.joint) from None


def _solve_on(design: Design, finger: FingerSpec, chain: Chain) -> FingerSolution:
    """:func:`solve_finger` on a given chain (weightless, or with the finger's weight)."""
    material = design.material
    tables = tuple(
        scale_to_geometry(material.table, FlexureGeometry(
            m.flexure.length_mm, m.flexure.thickness_mm, m.flexure.width_mm))
        for m in finger.modules)
    ranges = np.array([stiffness_range(t, material.mapping) for t in tables])
    with _within(finger.field):
        checked = _checked_target(finger, chain)
        stiffness, window, ik, fit = _design_from_target(finger, chain, ranges)
    with _within(f"{finger.field}.actuation.max_force_n"):
        scaling = window.scaling(finger.actuation.scale, finger.actuation.max_force_n)
    plain = _plan_per_joint(tables, scaling.stiffness_nmm_per_rad, material.mapping,
                            material.infill_step_pct)
    with _within(finger.field):
        designed = fit.tracking if fit is not None else tracking_error(
            chain, scaling.stiffness_nmm_per_rad, stiffness.sides,
            checked.with_force(scaling.factor * finger.target.force_n))
        lattice = _quantised(finger, chain, checked, tables, ranges, design, stiffness.sides,
                             plain, scaling)
    chosen = lattice.chosen
    infill = _plan_per_joint(tables, scaling.stiffness_nmm_per_rad, material.mapping,
                             material.infill_step_pct, chosen.infill_pct)
    printed = Scaling(factor=chosen.force_factor, stiffness_nmm_per_rad=chosen.stiffness_nmm_per_rad,
                      max_force_n=chosen.force_factor * float(finger.target.force_n[-1]))
    joint_target = isinstance(finger.target, JointTrajectory)
    force = chosen.force_factor * finger.target.force_n
    _check_printed(chain, chosen.stiffness_nmm_per_rad, stiffness.sides, force, finger.field,
                   material.infill_step_pct)
    return FingerSolution(
        finger=finger, chain=chain, stiffness=stiffness, scaling=scaling, tables=tables,
        infill=infill, force_n=force, target_fingertip_mm=checked.xy_mm,
        designed=Prediction.of(designed), quantised=Prediction.of(chosen.tracking),
        rounded=Prediction.of(lattice.rounded.tracking), printed_scaling=printed,
        extending=extending_branch(chain, chosen.stiffness_nmm_per_rad, stiffness.sides, checked,
                                   force),
        method=DesignMethod.JOINT_TRAJECTORY if joint_target else DesignMethod(finger.design_method),
        ik=ik, fit=fit,
    )

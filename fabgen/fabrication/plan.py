"""What a finger's parts are: their plans (shapes, names, roles), their masses, their meshes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


from ..design import Design
from ..enums import PartRole
from ..errors import ExportError
from ..geometry.shapes import FlexureShape, LinkShape, channel_sides
from ..solution import FingerSolution


Progress = Callable[[str, int, int], None]  # (what, done, total)


def no_progress(what: str, done: int, total: int) -> None:
    return None


@dataclass(frozen=True)
class PartPlan:
    """One printed part: its file stem, role and the shape to build."""

    name: str  # file stem, e.g. "link-03-crossing"
    role: PartRole
    index: int  # module index (0 for the base)
    shape: LinkShape | FlexureShape


def plan_parts(solution: FingerSolution, design: Design) -> tuple[PartPlan, ...]:
    """:func:`plan_finger_parts` of a solution's finger, routing and printed infill."""
    return plan_finger_parts(solution.finger, solution.stiffness.sides, design, solution.infill.infill_pct)


def weigher(design: Design, finger):
    """``weigh(sides, infill_pct)`` for :func:`fabgen.solution.solve_finger`: every part of this
    finger with that routing and infill weighed from its mesh and print settings
    (:func:`fabgen.masses.finger_weights`); the fit coupon is not the finger's."""
    from ..masses import finger_weights

    layers = finger.flexure_layers
    if layers is None:
        raise ExportError(f"{finger.name}: the design has no whole-layer height for its flexures "
                          "(load it with load_design)")

    def weigh(sides, infill_pct):
        plans = tuple(p for p in plan_finger_parts(finger, sides, design, infill_pct)
                      if p.role is not PartRole.COUPON)
        return finger_weights(finger, plans, infill_pct, design.printer.nozzle_mm,
                              layers.layer_height_mm)

    return weigh


def plan_finger_parts(finger, sides, design: Design, infill_pct) -> tuple[PartPlan, ...]:
    """Shapes of the base link, every module's flexure and link, the tip, and the fit coupon.

    Link i's channel enters on joint i's side and leaves on joint i + 1's
    (:func:`~fabgen.geometry.shapes.channel_sides`): it crosses the mid-plane
    between a straight and a switched joint (Remark 3), is named
    ``link-NN-crossing`` and is printed on its side. The assembly features
    (fit, pins, labels, mount, termination) come from the design's
    ``assembly`` block (:mod:`fabgen.assembly`); a design that leaves one no
    room is refused here, naming the field, before any mesh.
    """
    from ..assembly import check_crossing, coupon_shapes, flexure_features, link_features, probe_values

    sides = tuple(int(s) for s in sides)  # LinkShape sides are plain ints
    n = finger.n_joints
    section = finger.modules[0].flexure
    fit = design.assembly.fit

    def link_shape(link, tendon, module: int, proximal: bool, distal: bool, tip: bool, stem: str):
        entry, exit_ = channel_sides(sides, module)
        values = dict(
            length_mm=link.length_mm, height_mm=link.height_mm, width_mm=link.width_mm,
            flexure_thickness_mm=section.thickness_mm, flexure_width_mm=section.width_mm,
            tab_mm=section.tab_mm, pocket_clearance_mm=fit.width_clearance_mm,
            tendon_offset_mm=tendon.offset_mm, channel_diameter_mm=tendon.channel_diameter_mm,
            chamfer_mm=tendon.chamfer_mm, entry_side=entry, exit_side=exit_,
            has_proximal_pocket=proximal, has_distal_pocket=distal, has_anchor=tip,
            **link_features(design, finger, module, entry, exit_))
        if entry != exit_:
            check_crossing(probe_values(values), stem, design.min_wall_mm)
        return LinkShape(**values)

    plans = [PartPlan("link-00-base", PartRole.BASE, 0, link_shape(
        finger.base_link, finger.modules[0].tendon, 0, False, True, False, "link-00-base"))]
    for i, module in enumerate(finger.modules, start=1):
        f = module.flexure
        plans.append(PartPlan(f"flexure-{i:02d}", PartRole.FLEXURE, i, FlexureShape(
            length_mm=f.length_mm, tab_mm=f.tab_mm, thickness_mm=f.thickness_mm, width_mm=f.width_mm,
            **flexure_features(design, finger, i, float(infill_pct[i - 1])))))
        tip = i == n
        entry, exit_ = channel_sides(sides, i)
        kind = "tip" if tip else ("straight" if entry == exit_ else "crossing")
        stem = f"link-{i:02d}-{kind}"
        shape = link_shape(module.link, module.tendon, i, True, not tip, tip, stem)
        plans.append(PartPlan(stem, PartRole.TIP if tip else PartRole.LINK, i, shape))
    if design.assembly.coupon:
        block, tab = coupon_shapes(design, finger)
        plans += [PartPlan(COUPON_POCKET, PartRole.COUPON, 0, block),
                  PartPlan(COUPON_TAB, PartRole.COUPON, 0, tab)]
    return tuple(plans)


COUPON_POCKET = "fit-coupon-pocket"


COUPON_TAB = "fit-coupon-tab"


def build_part(plan: PartPlan):
    """The mesh of one planned part (a checked, closed :class:`geometry.Part`)."""
    from ..geometry import build_flexure, build_link

    if isinstance(plan.shape, FlexureShape):
        return build_flexure(plan.shape, plan.name)
    return build_link(plan.shape, plan.name)

"""What a finger's parts are: their plans (shapes, names, roles), their masses, their meshes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


from ..design import Design
from ..enums import PartRole
from ..errors import ExportError
from ..geometry.shapes import FlexureShape, LinkShape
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

    from ..design.consistency import link_shape_fields

    sides = tuple(int(s) for s in sides)  # LinkShape sides are plain ints
    n = finger.n_joints
    links = link_shape_fields(finger, sides, design.assembly)  # (stem, body fields), base to tip

    def link_plan(i: int) -> PartPlan:
        stem, values = links[i]
        entry, exit_ = values["entry_side"], values["exit_side"]
        values = {**values, "has_anchor": i == n, **link_features(design, finger, i, entry, exit_)}
        if entry != exit_:
            check_crossing(probe_values(values), stem, design.min_wall_mm)
        role = PartRole.BASE if i == 0 else PartRole.TIP if i == n else PartRole.LINK
        return PartPlan(stem, role, i, LinkShape(**values))

    plans = [link_plan(0)]
    for i, module in enumerate(finger.modules, start=1):
        f = module.flexure
        plans.append(PartPlan(f"flexure-{i:02d}", PartRole.FLEXURE, i, FlexureShape(
            length_mm=f.length_mm, tab_mm=f.tab_mm, thickness_mm=f.thickness_mm, width_mm=f.width_mm,
            **flexure_features(design, finger, i, float(infill_pct[i - 1])))))
        plans.append(link_plan(i))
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

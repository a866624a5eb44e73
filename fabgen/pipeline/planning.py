"""What a build refuses before any mesh: the solve (stage 1), the routed links, the layout of
the planned parts on their plates, and the tolerance gate."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import Design, load_design
from ..design.consistency import check_routed
from ..enums import PartRole
from ..errors import DesignError, ExportError, ToleranceExceeded
from ..fabrication import plan_parts, print_files, weigher
from ..solution import FingerSolution, solve_finger




def solve(design_path: str | Path):
    """Load a design and solve every finger, without meshes (``fabgen solve``)."""
    design = load_design(design_path)
    return design, tuple(_solved(design, f) for f in design.fingers)


def solve_weighed(design: Design, finger) -> FingerSolution:
    """:func:`solve_finger` with its parts weighed (their masses, and the finger's weight under
    ``loads.gravity``)."""
    weigh = weigher(design, finger)

    def checked(sides, infill_pct):  # the routed links first: a refusal names its field
        check_routed(finger, sides, design.min_wall_mm, design.assembly)
        return weigh(sides, infill_pct)

    return solve_finger(design, finger, checked)


def _solved(design, finger) -> FingerSolution:
    """Stage 1 of a finger, then what its parts would be refused for once routing is known.

    ``routing: auto`` picks each joint's side here; a link whose channel then
    crosses the mid-plane is checked (:func:`fabgen.design.consistency.check_routed`)
    before any mesh is made, so ``solve`` and ``build`` refuse the same designs.
    """
    solution = solve_weighed(design, finger)
    check_routed(finger, solution.stiffness.sides, design.min_wall_mm, design.assembly)
    _check_layout(design, solution)
    return solution


@dataclass(frozen=True, eq=False)
class _Box:
    """A planned part's bounding box as 12 triangles: all the print layout needs of it."""

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray

    @classmethod
    def of(cls, name: str, shape) -> "_Box":
        from ..export.plate import box_mesh

        length = getattr(shape, "total_length_mm", getattr(shape, "length_mm", 0.0))
        across = getattr(shape, "height_mm", getattr(shape, "thickness_mm", 0.0))
        return cls(name, *box_mesh(np.array([0.0, -across / 2, -shape.width_mm / 2]),
                                   np.array([length, across / 2, shape.width_mm / 2])))


def _check_layout(design: Design, solution: FingerSolution) -> None:
    """Lay the finger's parts out for printing as their bounding boxes, before any mesh is made.

    The plates, STLs and profiles depend on the parts' sizes only, so
    :func:`fabgen.fabrication.print_files` runs here on boxes, with the
    arguments :func:`~fabgen.fabrication.finger_files` gives it: whatever the
    print stage would refuse (a part larger than the bed, a plate it cannot
    write) is refused now (exit 2) instead of after every mesh is built.
    """
    finger, layers = solution.finger, solution.finger.flexure_layers
    if layers is None:  # not loaded by load_design: finger_files says so
        return
    parts = {plan.name: (plan, _Box.of(plan.name, plan.shape)) for plan in plan_parts(solution, design)}
    infill = {plan.name: float(solution.infill.infill_pct[plan.index - 1])
              for plan, _ in parts.values() if plan.role is PartRole.FLEXURE}
    try:
        print_files(finger.name, parts, infill, layer_height_mm=layers.layer_height_mm,
                    nozzle_mm=design.printer.nozzle_mm, bed_mm=design.printer.bed_mm, thumbnails=False)
    except ExportError as error:
        raise DesignError(finger.field, f"its parts cannot be laid out for printing: {error}") from None


def joint_play(design, solution: FingerSolution):
    """The fit's play per joint and the fingertip shift it allows (``fabgen solve`` shows it).

    Plans the finger's parts (no mesh), so a design whose assembly features
    find no room is refused here as in a build, naming the field.
    """
    from ..fabrication import finger_play

    return finger_play(design, solution)


def check_tolerance(solution: FingerSolution) -> None:
    """The tolerance gate: the printed finger's RMS fingertip error against ``target.tolerance_mm``
    (without the field, nothing: the build warns as it always did)."""
    allowed = solution.finger.tolerance_mm
    error = solution.quantised.rms_error_mm
    if allowed is not None and not error <= allowed:
        raise ToleranceExceeded(
            f"{solution.finger.field}.target.tolerance_mm: the printed finger misses its target by "
            f"{error:.4g} mm RMS, more than the tolerance of {allowed:g} mm; nothing written")

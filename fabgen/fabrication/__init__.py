"""Stages 2 and 3 of a build: the parts of a finger and the bytes of every file to print.

:func:`plan_parts` turns a :class:`~fabgen.solution.FingerSolution` into the
shapes of the base, every flexure and link, and the tip; :func:`build_part`
meshes one with manifold3d; :func:`print_files` lays them out for printing
(STLs in print orientation, the TPU, ABS and multi-material 3MF plates in
PrusaSlicer's and Orca's layouts, slicer profiles) and
:func:`finger_manifest` says what was made, as a
:class:`~fabgen.manifest.FingerManifest`. :func:`finger_files` runs them for
one finger. Nothing here writes to disk, and the report is the pipeline's.

Modules: :mod:`.plan` (the parts' shapes, masses and meshes), :mod:`.printing`
(the print files), :mod:`.records` (the manifest); :func:`finger_files` lives
here and meshes through this package's ``build_part``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..enums import PartRole
from ..errors import ExportError
from ..manifest import FingerManifest, ToleranceRecord, manifest_json, read_manifest
from ..solution import FingerSolution
from ..tasks import in_order

from .plan import (COUPON_POCKET, COUPON_TAB, PartPlan, Progress, build_part, no_progress,
                   plan_finger_parts, plan_parts, weigher)
from .printing import LAYOUTS, PLATES, PrintFiles, orientation_of, print_files
from .records import finger_manifest, finger_play


@dataclass(frozen=True, eq=False)
class FingerFiles:
    """The files of one finger (by path relative to its folder) and its manifest as written."""

    files: dict[str, bytes]
    manifest: FingerManifest  # read back from manifest.json's bytes, as `fabgen report` reads it
    meshes: dict[str, tuple[np.ndarray, np.ndarray]]  # each part's (vertices, faces) in its own frame


def _built(plan: PartPlan, label: str, done: int, total: int, progress: Progress):
    progress(label, done, total)
    return build_part(plan)


def finger_files(design: Design, solution: FingerSolution, progress: Progress = no_progress,
                 tolerance: ToleranceRecord | None = None, run=in_order) -> FingerFiles:
    """All files of one finger but its report (the pipeline draws that from ``.manifest``).

    ``run`` runs the independent tasks, each part's mesh and each kind of plate
    (:mod:`fabgen.tasks`)."""
    from ..export.jsondoc import export_json

    name = solution.finger.name
    plans = plan_parts(solution, design)
    tasks = [(plan, f"{name}: {plan.name}", done, len(plans)) for done, plan in enumerate(plans)]
    built = run(_built, [t + (no_progress,) for t in tasks], [t + (progress,) for t in tasks])
    parts = {plan.name: (plan, part) for plan, part in zip(plans, built)}
    progress(f"{name}: plates and profiles", len(plans), len(plans))
    infill = {plan.name: float(solution.infill.infill_pct[plan.index - 1])
              for plan, _ in parts.values() if plan.role is PartRole.FLEXURE}
    layers, printer = solution.finger.flexure_layers, design.printer
    if layers is None:
        raise ExportError(f"{name}: the design has no whole-layer height for its flexures (load it with load_design)")
    printed = print_files(name, parts, infill, layer_height_mm=layers.layer_height_mm, nozzle_mm=printer.nozzle_mm,
                          bed_mm=printer.bed_mm, run=run)
    files = dict(printed.files)
    files["manifest.json"] = export_json(manifest_json(
        finger_manifest(design, solution, parts, printed, tolerance)))
    return FingerFiles(files=files, manifest=read_manifest(files["manifest.json"], f"{name}/manifest.json"),
                       meshes={stem: (part.vertices_mm, part.faces) for stem, (_, part) in parts.items()})


__all__ = ["COUPON_POCKET", "COUPON_TAB", "FingerFiles", "LAYOUTS", "PLATES", "PartPlan",
           "PrintFiles", "Progress", "build_part", "finger_files", "finger_manifest", "finger_play",
           "no_progress", "orientation_of", "plan_finger_parts", "plan_parts", "print_files",
           "weigher"]

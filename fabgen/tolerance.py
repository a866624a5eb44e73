"""A build's tolerance stage: the printed finger of a solution under the design's ``tolerances``.

It turns a :class:`~fabgen.solution.FingerSolution` and the design's
:class:`~fabgen.design.ToleranceSpec` into the inputs of
:func:`fabgen.mechanics.tolerance.analyse` (the table's stiffness and scatter at
any infill, the play of the flexure pockets from their geometry, the printed
finger's forces) and its result into the manifest's
:class:`~fabgen.manifest.ToleranceRecord`. Pure: no files.
"""

from __future__ import annotations

import numpy as np

from .design import Design, ToleranceSpec
from .geometry.shapes import pocket_play_rad
from .manifest import EllipseRecord, ToleranceRecord, ToleranceSourceRecord, frozen
from .materials.mapping import infill_range_pct, stiffness_at, stiffness_scatter_at
from .mechanics.tolerance import PrintedFinger, ToleranceResult, Tolerances, analyse
from .solution import FingerSolution


def pocket_play(solution: FingerSolution) -> np.ndarray:
    """Per joint, the play of each of its flexure's two tabs (its distal link's pocket: both
    pockets of a joint take the same flexure with the same clearance)."""
    modules = solution.finger.modules
    return np.array([pocket_play_rad(m.flexure.thickness_mm, m.flexure.tab_mm,
                                     m.link.pocket_clearance_mm) for m in modules])


def printed_finger(design: Design, solution: FingerSolution) -> PrintedFinger:
    """The nominal printed finger as :func:`~fabgen.mechanics.tolerance.analyse` samples it."""
    tables, mapping = solution.tables, design.material.mapping

    def stiffness(infill: np.ndarray) -> np.ndarray:
        return np.stack([stiffness_at(t, infill[..., j], mapping) for j, t in enumerate(tables)],
                        axis=-1)

    def scatter(infill: np.ndarray) -> np.ndarray:
        return np.stack([stiffness_scatter_at(t, infill[..., j]) for j, t in enumerate(tables)],
                        axis=-1)

    ranges = np.array([infill_range_pct(t) for t in tables])
    return PrintedFinger(
        chain=solution.chain, sides=np.array(solution.stiffness.sides, dtype=float),
        infill_pct=np.array(solution.infill.infill_pct, dtype=float),
        infill_range_pct=(ranges[:, 0], ranges[:, 1]),
        thickness_mm=np.array([m.flexure.thickness_mm for m in solution.finger.modules]),
        force_n=np.array(solution.force_n, dtype=float), stiffness_at=stiffness,
        scatter_at=scatter if all(t.k_sd is not None for t in tables) else None)


def tolerances_of(spec: ToleranceSpec, solution: FingerSolution) -> Tolerances:
    play = pocket_play(solution) if spec.joint_play_rad is None else np.full(
        solution.finger.n_joints, spec.joint_play_rad)
    return Tolerances(infill_sd_pct=spec.infill_sd_pct, thickness_sd_mm=spec.thickness_sd_mm,
                      play_rad=play, mu_range=spec.mu_range)


def analyse_finger(design: Design, solution: FingerSolution, samples: int | None = None,
                   seed: int | None = None) -> ToleranceResult:
    """The tolerance analysis of one printed finger (``samples`` and ``seed`` default to the
    design's ``tolerances.samples`` and ``tolerances.seed``)."""
    spec = design.tolerances
    return analyse(printed_finger(design, solution), tolerances_of(spec, solution),
                   spec.samples if samples is None else samples, spec.seed if seed is None else seed)


def spread_texts(spec: ToleranceSpec, solution: FingerSolution) -> dict[str, str]:
    """What each source samples, in words, for the manifest and the CLI."""
    play = tolerances_of(spec, solution).play_rad
    return {"infill": f"achieved infill, sd {spec.infill_sd_pct:g} percentage points",
            "thickness": f"flexure thickness, sd {spec.thickness_sd_mm:g} mm",
            "joint play": f"each tab in its pocket, uniform within +-{np.max(play):.3g} rad",
            "friction": f"tendon friction mu, uniform in [{spec.mu_range[0]:g}, {spec.mu_range[1]:g}]",
            "table scatter": "the table's own scatter per row"}


def tolerance_record(design: Design, solution: FingerSolution,
                     result: ToleranceResult) -> ToleranceRecord:
    """The manifest's summary of a tolerance analysis."""
    texts = spread_texts(design.tolerances, solution)
    return ToleranceRecord(
        samples=result.samples, seed=result.seed, rms_spread_mm=float(result.rms_spread_mm),
        outside_range=result.outside_range,
        sources=tuple(ToleranceSourceRecord(name=s.name, spread=texts[s.name],
                                            rms_spread_mm=float(s.rms_spread_mm), share=float(s.share))
                      for s in result.sources),
        ellipses=tuple(EllipseRecord(centre_mm=frozen(c), semi_axes_mm=frozen(a), angle_rad=float(t))
                       for c, a, t in zip(result.centre_mm, result.semi_axes_mm, result.angle_rad)))

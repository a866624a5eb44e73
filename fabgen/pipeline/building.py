"""``fabgen build``, ``report``, ``tolerance`` and ``validate``: stages in order, then one write.

A build runs, per finger, :func:`fabgen.solution.solve_finger` (stiffness,
routing, scale, infill, predicted motion), :func:`fabgen.fabrication.finger_files`
(meshes, plates, profiles, manifest), :func:`fabgen.sheet.assembly_sheet`
(``assembly.html``), :func:`fabgen.drawing.report_files` (the report, from the
manifest as written; with it :func:`fabgen.sheet.assembly_scene`,
``assembly.glb``) and then
:func:`fabgen.validation.validate_files` on everything it made. Only when every
check passes does :func:`build` write, into a temporary folder that is renamed
into place, so a failed build leaves the previous output as it was.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


from ..design import Design, FingertipTrajectory, load_design
from ..drawing import report_files
from ..sheet import assembly_scene, assembly_sheet
from ..errors import ChecksFailed, DesignError, ValidationInputError
from ..fabrication import Progress, finger_files, no_progress
from ..manifest import FingerManifest, ToleranceRecord
from ..simulation import simulation_files
from ..solution import FingerSolution
from ..tolerance import ToleranceResult, analyse_finger, tolerance_record
from ..tasks import in_order
from ..validation import validate_files
from ..validation.files import open_build


from .parallel import worker_count, workers
from .planning import _solved, check_tolerance, solve_weighed
from .writing import _recover, _recover_tree, _write_file, _write_tree


def report(folder: str | Path, progress: Progress = no_progress) -> tuple[Path, ...]:
    """``fabgen report``: re-render every finger's report below ``folder`` from its manifest."""
    from ..validation.model import load_finger

    root = Path(folder)
    _recover_tree(root)
    build = open_build(root)
    if not build.prefixes:
        raise ValidationInputError(f"{root}: no manifest.json found: not a fabgen build output")
    written = []
    for done, finger in enumerate(build.fingers()):
        prefix = finger.prefix
        progress(f"report {prefix or root.name}", done, len(build.prefixes))
        files = report_files(finger.manifest)
        parts = load_finger(prefix, finger.files, finger.manifest)
        scene = assembly_scene(finger.manifest, {stem: (p.vertices, p.faces) for stem, p in parts.items()})
        target = root / prefix / "report"
        _write_tree(target, files)
        _write_file(root / prefix / "assembly.glb", scene)
        written += [target / name for name in sorted(files)] + [root / prefix / "assembly.glb"]
    return tuple(written)


@dataclass(frozen=True)
class BuildResult:
    """What :func:`build` wrote."""

    out_dir: Path
    files: tuple[Path, ...]
    solutions: tuple[FingerSolution, ...]
    manifests: tuple[FingerManifest, ...] = ()  # per finger, as written


def build(design_path: str | Path, out_dir: str | Path = "out",
          progress: Progress = no_progress, report: bool | None = None, jobs: int = 1) -> BuildResult:
    """``fabgen build``: every file of every finger under ``out_dir/<design name>/``.

    ``report``: draw each finger's report (matplotlib, about 0.6 s); ``None``
    draws it for fingers with a fingertip target, where comparing paths is the
    point. ``jobs``: processes to build the fingers in (0: one per CPU;
    :mod:`.parallel`), the same files whatever it is. Nothing is written unless
    every stage of every finger succeeds. A swap that a killed build left in
    ``out_dir`` is finished first (:func:`_write_tree`).
    """
    if Path(out_dir).is_dir():
        _recover(Path(out_dir))
    return build_design(load_design(design_path), out_dir, progress, report, jobs)


def build_design(design: Design, out_dir: str | Path = "out", progress: Progress = no_progress,
                 report: bool | None = None, jobs: int = 1) -> BuildResult:
    """:func:`build` of a design already loaded (a sweep's, with its overrides)."""
    files, solutions, manifests = design_files(design, progress, report, jobs)
    target = Path(out_dir) / design.name
    _write_tree(target, files)
    return BuildResult(out_dir=target, files=tuple(target / r for r in sorted(files)),
                       solutions=tuple(solutions), manifests=manifests)


def finger_output(design: Design, finger, report: bool | None, progress: Progress = no_progress,
                  run=in_order, defer: bool = False) -> tuple:
    """One finger's solution, manifest, files (relative to the design's folder, unchecked) and,
    with ``defer``, its report's inputs for :func:`finger_report` instead of its report (None
    when it has none); ``run`` runs its parts and plates (:mod:`fabgen.tasks`)."""
    progress(f"{finger.name}: solving", 0, 1)
    solution = _solved(design, finger)
    check_tolerance(solution)
    with_report = report if report is not None else isinstance(finger.target, FingertipTrajectory)
    progress(f"{finger.name}: tolerances", 0, 1)
    tolerance = tolerance_record(design, solution, analyse_finger(design, solution))
    made = finger_files(design, solution, progress, tolerance, run)
    files = {f"{finger.name}/{relative}": data for relative, data in made.files.items()}
    progress(f"{finger.name}: assembly sheet", 0, 1)
    files[f"{finger.name}/assembly.html"] = assembly_sheet(made.manifest, made.meshes)
    deferred = (made.manifest, made.meshes) if with_report else None
    if deferred and not defer:
        progress(f"{finger.name}: report", 0, 1)
        files.update(finger_report(*deferred))
        deferred = None
    return solution, made.manifest, files, deferred


def finger_report(manifest: FingerManifest, meshes) -> dict[str, bytes]:
    """A finger's report (:func:`finger_drawings`) and its GLB scene."""
    return finger_drawings(manifest) | finger_scene(manifest, meshes)


def finger_drawings(manifest: FingerManifest) -> dict[str, bytes]:
    """A finger's report, drawn from its manifest as `fabgen report` redraws it."""
    return {f"{manifest.finger}/report/{name}": data for name, data in report_files(manifest).items()}


def finger_scene(manifest: FingerManifest, meshes) -> dict[str, bytes]:
    return {f"{manifest.finger}/assembly.glb": assembly_scene(manifest, meshes)}


#: what drawing a report imports (matplotlib: about 0.6 s), imported by a worker while the caller solves
DRAWING_MODULES = ("fabgen.drawing", "fabgen.export.report", "matplotlib.figure",
                   "matplotlib.backends.backend_agg", "matplotlib.backends.backend_svg")


def design_files(design: Design, progress: Progress = no_progress,
                 report: bool | None = None, jobs: int = 1
                 ) -> tuple[dict[str, bytes], tuple[FingerSolution, ...], tuple[FingerManifest, ...]]:
    """Every file of a loaded design by relative path, checked; the fingers' solutions and manifests.

    Per finger (:func:`finger_output`) its parts, plates, profiles, manifest, MuJoCo file
    ``<finger>/<finger>.xml`` and (see :func:`build`) report; the hand ``<design>.xml`` holds
    every finger. ``jobs`` processes (:mod:`.parallel`) share the fingers and then their checks;
    a design of one finger shares its parts and plates, and then draws its report beside its
    checks. Raises :class:`ChecksFailed` when a check fails. Writes nothing (:func:`build` does).
    """
    files: dict[str, bytes] = {}
    solutions, manifests = [], []
    fingers = design.fingers
    count = worker_count(jobs, max(len(fingers), 2))  # a finger's checks are two tasks
    drawn = len(fingers) == 1 and (report if report is not None
                                   else isinstance(fingers[0].target, FingertipTrajectory))
    with workers(count, DRAWING_MODULES if drawn else ()) as pool:
        alone = count > 1 and len(fingers) == 1
        tasks = [(design, finger, report) for finger in fingers]
        made = pool.map(finger_output, [t + (no_progress,) for t in tasks],
                        [t + (progress, pool.map if alone else in_order, alone) for t in tasks])
        pending = []
        for solution, manifest, finger_files_, deferred in made:
            solutions.append(solution)
            manifests.append(manifest)
            files.update(finger_files_)
            if deferred:  # the report drawn on the worker; the scene and the checks here
                progress(f"{solution.finger.name}: report", 0, 1)
                pending.append(pool.submit(finger_drawings, deferred[0]))
                files.update(finger_scene(*deferred))
        files.update(simulation_files(design, manifests))
        progress("checking parts", 0, 1)
        checked = validate_files(files, progress, run=pool.map if count > 1 and not pending else in_order)
        for drawing in pending:
            files.update(drawing.result())
    if not checked.passed:
        first = checked.failures[0]
        raise ChecksFailed(
            f"{len(checked.failures)} check(s) failed, nothing written; first: {first.finger}/"
            f"{first.item} {first.check}: {first.measured} (required {first.required})")
    return files, tuple(solutions), tuple(manifests)


@dataclass(frozen=True, eq=False)
class FingerTolerance:
    """One finger's tolerance analysis: its solution, the result and its manifest summary."""

    solution: FingerSolution
    result: ToleranceResult
    record: ToleranceRecord


def tolerance(design_path: str | Path, samples: int | None = None, seed: int | None = None,
              progress: Progress = no_progress) -> tuple[FingerTolerance, ...]:
    """``fabgen tolerance``: every finger's printed finger under the design's ``tolerances``,
    ``samples`` sampled fingers (default ``tolerances.samples``) from ``seed``. Writes nothing."""
    from ..design import LIMITS

    design = load_design(design_path)
    if samples is not None and not 1 <= samples <= LIMITS.tolerance_samples:
        raise DesignError("--samples", f"must be from 1 to {LIMITS.tolerance_samples}, got {samples}")
    if seed is not None and not 0 <= seed < 2**63:
        raise DesignError("--seed", f"must be from 0 to 2**63 - 1, got {seed}")
    out = []
    for done, finger in enumerate(design.fingers):
        progress(f"{finger.name}: solving", done, len(design.fingers))
        solution = solve_weighed(design, finger)
        progress(f"{finger.name}: sampling", done, len(design.fingers))
        result = analyse_finger(design, solution, samples, seed)
        out.append(FingerTolerance(solution, result, tolerance_record(design, solution, result)))
    return tuple(out)

"""From a design file to files on disk: the commands' library functions, the only writer.

A build runs, per finger, :func:`fabgen.solution.solve_finger` (stiffness,
routing, scale, infill, predicted motion), :func:`fabgen.fabrication.finger_files`
(meshes, plates, profiles, manifest), :func:`fabgen.drawing.report_files` (the
report, from the manifest as written) and then
:func:`fabgen.validation.validate_files` on everything it made. Only when every
check passes does :func:`build` write, into a temporary folder that is renamed
into place, so a failed build leaves the previous output as it was.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import Design, FingertipTrajectory, load_design
from .design.consistency import check_routed
from .drawing import report_files
from .enums import PartRole
from .errors import ChecksFailed, DesignError, ExportError, ToleranceExceeded, ValidationInputError
from .fabrication import Progress, finger_files, no_progress, plan_parts, print_files, weigher
from .manifest import ToleranceRecord, read_manifest
from .simulation import simulation_files
from .solution import FingerSolution, solve_finger
from .tolerance import ToleranceResult, analyse_finger, tolerance_record
from .validation import ValidationReport, validate_files, validate_folder
from .validation.files import open_build


def solve(design_path: str | Path):
    """Load a design and solve every finger, without meshes (``fabgen solve``)."""
    design = load_design(design_path)
    return design, tuple(_solved(design, f) for f in design.fingers)


def solve_weighed(design: Design, finger) -> FingerSolution:
    """:func:`solve_finger` with its parts weighed (their masses, and the finger's weight under
    ``loads.gravity``)."""
    weigh = weigher(design, finger)

    def checked(sides, infill_pct):  # the routed links first: a refusal names its field
        check_routed(finger, sides, design.min_wall_mm)
        return weigh(sides, infill_pct)

    return solve_finger(design, finger, checked)


def _solved(design, finger) -> FingerSolution:
    """Stage 1 of a finger, then what its parts would be refused for once routing is known.

    ``routing: auto`` picks each joint's side here; a link whose channel then
    crosses the mid-plane is checked (:func:`fabgen.design.consistency.check_routed`)
    before any mesh is made, so ``solve`` and ``build`` refuse the same designs.
    """
    solution = solve_weighed(design, finger)
    check_routed(finger, solution.stiffness.sides, design.min_wall_mm)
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
        length = getattr(shape, "total_length_mm", getattr(shape, "length_mm", 0.0))
        across = getattr(shape, "height_mm", getattr(shape, "thickness_mm", 0.0))
        lo, hi = np.array([0.0, -across / 2, -shape.width_mm / 2]), \
            np.array([length, across / 2, shape.width_mm / 2])
        corners = np.array([[(hi if (i >> axis) & 1 else lo)[axis] for axis in range(3)]
                            for i in range(8)])
        return cls(name, corners, _BOX_FACES)


#: the 12 outward triangles of a box whose corner i has bit k set where it is at the high end of axis k
_BOX_FACES = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                       [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])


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
    parts = {plan.name: (plan, _Box.of(plan.name, plan.shape)) for plan in plan_parts(solution)}
    infill = {plan.name: float(solution.infill.infill_pct[plan.index - 1])
              for plan, _ in parts.values() if plan.role is PartRole.FLEXURE}
    try:
        print_files(finger.name, parts, infill, layer_height_mm=layers.layer_height_mm,
                    nozzle_mm=design.printer.nozzle_mm, bed_mm=design.printer.bed_mm)
    except ExportError as error:
        raise DesignError(finger.field, f"its parts cannot be laid out for printing: {error}") from None


def report(folder: str | Path, progress: Progress = no_progress) -> tuple[Path, ...]:
    """``fabgen report``: re-render every finger's report below ``folder`` from its manifest."""
    root = Path(folder)
    _recover_tree(root)
    build = open_build(root)
    if not build.prefixes:
        raise ValidationInputError(f"{root}: no manifest.json found: not a fabgen build output")
    written = []
    for done, prefix in enumerate(build.prefixes):
        progress(f"report {prefix or root.name}", done, len(build.prefixes))
        files = report_files(build.manifest(prefix))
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


def _write_tree(target: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into a fresh folder beside ``target``, then swap it into place.

    The steps, under an exclusive lock on ``target``'s parent folder (so two
    builds into one ``--out`` never interleave their files):

    1. *recover*: what a killed swap left beside ``target`` is finished first
       (:func:`_recover_locked`: a lost output comes back from its old copy);
    2. *stage*: every file into ``.<name>.new-<pid>-<random>``;
    3. *swap*: ``target`` -> ``.<name>.old-<pid>``, then the staging folder ->
       ``target``; between the two renames ``target`` is missing, and the next
       fabgen command (build, validate, report) restores it before anything else;
    4. *clean*: the old copy goes.

    When a step raises, the staging folder goes, the old output is put back
    and the parent folders this call made are removed: a failed build leaves
    nothing behind. Folders and files get the permissions the user's umask
    gives (``os.mkdir`` and ``open`` apply it; ``tempfile.mkdtemp`` would leave 0700).
    """
    made = _make_folders(target.parent)
    staging = old = None
    try:
        with _locked(target.parent):
            _recover_locked(target.parent, target.name)
            staging, _ = _fresh(target.parent, f".{target.name}.new-{os.getpid()}-", os.mkdir)
            for relative, data in sorted(files.items()):
                path = staging / relative
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            if target.exists():
                old = target.with_name(f".{target.name}.old-{os.getpid()}")
                os.replace(target, old)
            os.replace(staging, target)
            staging = None
            if old is not None:  # what cannot go now goes with the next command's recovery
                shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        if old is not None and not target.exists():
            os.replace(old, target)
        _remove_empty(made)
        raise


#: what a swap leaves when its process dies: ``.<name>.new-<pid>-<hex>`` (staging),
#: ``.<name>.old-<pid>`` (the previous output), and the staging folders of fabgen
#: before the lock, ``.<name>.<8 hex>``
_LEFTOVER = re.compile(r"\.(?P<name>.+)\.(?:new-\d+-[0-9a-f]+|(?P<old>old-\d+)|[0-9a-f]{8})")


def _leftovers(folder: Path, name: str | None = None) -> list[tuple[Path, str, bool]]:
    """(path, the output's name, is an old copy) of every leftover folder in ``folder``."""
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return []
    out = []
    for entry in entries:
        match = _LEFTOVER.fullmatch(entry.name)
        if match and (name is None or match["name"] == name) and entry.is_dir(follow_symlinks=False):
            out.append((Path(entry.path), match["name"], match["old"] is not None))
    return out


def _recover_locked(folder: Path, name: str | None = None) -> None:
    """Finish killed swaps in ``folder`` (its lock held, so no live process is in one).

    An output that is missing comes back from its newest old copy; every
    other old copy and every staging folder is removed.
    """
    found = _leftovers(folder, name)
    olds: dict[str, list[Path]] = {}
    for path, output, is_old in found:
        if is_old:
            olds.setdefault(output, []).append(path)
        else:
            shutil.rmtree(path)
    for output, paths in olds.items():
        paths.sort(key=lambda p: p.stat().st_mtime)
        if not (folder / output).exists():
            os.replace(paths.pop(), folder / output)
        for path in paths:
            shutil.rmtree(path)


def _recover(folder: Path, name: str | None = None) -> None:
    """:func:`_recover_locked` under ``folder``'s lock, when there is anything to recover."""
    if _leftovers(folder, name):
        with _locked(folder):
            _recover_locked(folder, name)


def _recover_tree(root: Path) -> None:
    """Before a command reads a build folder: restore it if a killed swap lost it, and finish the
    swaps left in it or in its fingers' folders (``fabgen report`` swaps each ``report/``).

    Best effort: a folder this user may not change is read as it is.
    """
    try:
        _recover(root.parent, root.name)
        for here, folders, _ in os.walk(root, followlinks=False):
            if any(_LEFTOVER.fullmatch(f) for f in folders):
                _recover(Path(here))
            folders[:] = [] if Path(here) != root else \
                [f for f in folders if not _LEFTOVER.fullmatch(f)]
    except OSError:
        return


@contextmanager
def _locked(folder: Path):
    """Hold an exclusive ``flock`` on ``folder`` itself (no lock file to leave behind).

    The kernel drops the lock when its process dies. Without ``fcntl`` (not
    POSIX) there is no lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover (Windows)
        yield
        return
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def build(design_path: str | Path, out_dir: str | Path = "out",
          progress: Progress = no_progress, report: bool | None = None) -> BuildResult:
    """``fabgen build``: every file of every finger under ``out_dir/<design name>/``.

    ``report``: draw each finger's report (matplotlib, about 0.6 s); ``None``
    draws it for fingers with a fingertip target, where comparing paths is the
    point. Nothing is written unless every stage of every finger succeeds. A swap
    that a killed build left in ``out_dir`` is finished first (:func:`_write_tree`).
    """
    if Path(out_dir).is_dir():
        _recover(Path(out_dir))
    return build_design(load_design(design_path), out_dir, progress, report)


def build_design(design: Design, out_dir: str | Path = "out", progress: Progress = no_progress,
                 report: bool | None = None) -> BuildResult:
    """:func:`build` of a design already loaded (a sweep's, with its overrides)."""
    files, solutions = design_files(design, progress, report)
    target = Path(out_dir) / design.name
    _write_tree(target, files)
    return BuildResult(out_dir=target, files=tuple(target / r for r in sorted(files)),
                       solutions=tuple(solutions))


def design_files(design: Design, progress: Progress = no_progress,
                 report: bool | None = None) -> tuple[dict[str, bytes], tuple[FingerSolution, ...]]:
    """Every file of a loaded design by relative path, checked, and the fingers' solutions.

    Per finger its parts, plates, profiles, manifest, MuJoCo file
    ``<finger>/<finger>.xml`` and (see :func:`build`) report; the hand
    ``<design>.xml`` holds every finger. Raises :class:`ChecksFailed` when a
    check fails. Writes nothing (:func:`build` does).
    """
    files: dict[str, bytes] = {}
    solutions, manifests = [], []
    for finger in design.fingers:
        progress(f"{finger.name}: solving", 0, 1)
        solution = _solved(design, finger)
        check_tolerance(solution)
        solutions.append(solution)
        with_report = report if report is not None else isinstance(finger.target, FingertipTrajectory)
        progress(f"{finger.name}: tolerances", 0, 1)
        tolerance = tolerance_record(design, solution, analyse_finger(design, solution))
        made = finger_files(design, solution, progress, tolerance)
        manifests.append(made.manifest)
        files.update({f"{finger.name}/{relative}": data for relative, data in made.files.items()})
        if with_report:
            progress(f"{finger.name}: report", 0, 1)
            drawn = report_files(made.manifest)  # as `fabgen report` redraws it
            files.update({f"{finger.name}/report/{name}": data for name, data in drawn.items()})
    files.update(simulation_files(design, manifests))
    progress("checking parts", 0, 1)
    checked = validate_files(files, progress)
    if not checked.passed:
        first = checked.failures[0]
        raise ChecksFailed(
            f"{len(checked.failures)} check(s) failed, nothing written; first: {first.finger}/"
            f"{first.item} {first.check}: {first.measured} (required {first.required})")
    return files, tuple(solutions)


def check_tolerance(solution: FingerSolution) -> None:
    """The tolerance gate: the printed finger's RMS fingertip error against ``target.tolerance_mm``
    (without the field, nothing: the build warns as it always did)."""
    allowed = solution.finger.tolerance_mm
    error = solution.quantised.rms_error_mm
    if allowed is not None and not error <= allowed:
        raise ToleranceExceeded(
            f"{solution.finger.field}.target.tolerance_mm: the printed finger misses its target by "
            f"{error:.4g} mm RMS, more than the tolerance of {allowed:g} mm; nothing written")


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
    from .design import LIMITS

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


def read_tree(folder: str | Path) -> dict[str, bytes]:
    """The files of a build folder that validate reads, every finger's at once, by relative POSIX path.

    Each manifest and only what it lists, each file within its cap
    (:mod:`fabgen.validation.files`); ``fabgen validate`` reads them one finger
    at a time.
    """
    return open_build(folder).read_all()


def validate(folder: str | Path, json_path: str | Path | None = None,
             junit_path: str | Path | None = None,
             progress: Progress = no_progress, strict: bool = False) -> ValidationReport:
    """``fabgen validate``: check a build's output folder (a design's or one finger's).

    Reads what :func:`read_tree` reads, one finger at a time. A file in a finger's folder that its
    manifest does not list is a warning, or with ``strict`` a failed check.
    Writes the report as JSON and/or JUnit XML when paths are given.
    """
    from .export.jsondoc import export_json
    from .export.junit import export_junit

    _recover_tree(Path(folder))
    report = validate_folder(folder, progress, strict=strict)
    outputs = {json_path: lambda: export_json(report.as_dict()),
               junit_path: lambda: export_junit(report.ordered())}
    for path, render in outputs.items():
        if path is not None:
            _write_file(Path(path), render())
    return report


def _write_file(path: Path, data: bytes) -> None:
    """Write one file atomically (a new file in the same folder, then renamed over ``path``).

    The file gets the permissions the umask gives (``tempfile.mkstemp`` would leave
    0600); parent folders this call made are removed again when it fails.
    """
    made = _make_folders(path.parent)
    temporary = None
    try:
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
        temporary, handle = _fresh(path.parent, f".{path.name}.", lambda p: os.open(p, flags, 0o666))
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temporary, path)
    except BaseException:
        if temporary is not None:
            temporary.unlink(missing_ok=True)
        _remove_empty(made)
        raise


def write_file(path: str | Path, data: bytes) -> None:
    """Write one whole file atomically (a sweep's table, when it starts and ends)."""
    _write_file(Path(path), data)


def append_line(path: str | Path, line: str) -> None:
    """Append one line (it must end in a newline) to an existing file in a single ``write``.

    The file is opened with ``O_APPEND`` and the line written by one
    ``os.write`` of all its bytes, then synced: a process killed with SIGKILL
    either wrote the whole line or none of it (the kernel finishes a write to a
    regular file before the signal is acted on); only a crash of the machine
    can leave part of a line, which the reader then drops
    (:func:`fabgen.sweep.rows.read_table`).
    """
    data = line.encode("utf-8")
    if not data.endswith(b"\n"):
        raise ValueError("a line must end in a newline")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_CLOEXEC", 0))
    try:
        written = os.write(fd, data)
        if written != len(data):  # a full disk: take the part back out
            os.ftruncate(fd, os.fstat(fd).st_size - written)
            raise OSError(f"{path}: wrote {written} of {len(data)} bytes")
        os.fsync(fd)
    finally:
        os.close(fd)


# helpers of _write_tree and _write_file

def _make_folders(folder: Path) -> list[Path]:
    """Make ``folder`` and its missing parents; the ones made, deepest first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    try:
        for path in reversed(missing):
            path.mkdir(exist_ok=True)
    except BaseException:
        _remove_empty(missing)
        raise
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) while they are empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except FileNotFoundError:
            continue
        except OSError:
            return


def _fresh(folder: Path, prefix: str, make):
    """``make(path)`` on a new name ``folder/<prefix><random>``: ``(path, what make returned)``."""
    for _ in range(100):
        path = folder / f"{prefix}{secrets.token_hex(4)}"
        try:
            return path, make(path)
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name in {folder}")


# ---------------------------------------------------------------- calibration

COUPON_MANIFEST_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class Written:
    """What a calibration command wrote, and what it found."""

    files: tuple[Path, ...]
    result: object  # the stage's record: CouponFiles, Calibration, friction or photo results
    warnings: tuple[str, ...] = ()


def calibrate_coupons(design_path: str | Path, out_dir: str | Path | None = None,
                      infill_pct=None, repeats: int | None = None, printer: str = "not stated",
                      progress: Progress = no_progress) -> Written:
    """``fabgen calibrate coupons``: the coupon folder (default ``out/<design>-coupons``)."""
    from .calibration.coupons import coupon_files
    from .calibration.plan import DEFAULT_INFILL_PCT, DEFAULT_REPEATS, CouponRequest

    design = load_design(design_path)
    request = CouponRequest(tuple(infill_pct) if infill_pct is not None else DEFAULT_INFILL_PCT,
                            repeats if repeats is not None else DEFAULT_REPEATS, printer)
    made = coupon_files(design, request, progress)
    target = Path(out_dir) if out_dir is not None else Path("out") / f"{design.name}-coupons"
    _write_tree(target, made.files)
    return Written(tuple(target / r for r in sorted(made.files)), made, made.manifest.warnings)


def _coupons(folder: str | Path):
    """The coupon manifest of a ``calibrate coupons`` folder, and its bytes."""
    from .calibration.coupons import MANIFEST_NAME
    from .design.reading import read_text
    from .manifest.coupons import read_coupon_manifest

    path = Path(folder) / MANIFEST_NAME
    data = read_text(path, "--coupons", COUPON_MANIFEST_BYTES).encode("utf-8")
    return read_coupon_manifest(data, str(path)), data


def calibrate_fit(measurements: str | Path, coupons_dir: str | Path, out: str | Path, filament: str,
                  date: str | None = None) -> Written:
    """``fabgen calibrate fit``: the material table, ``<stem>-fits.csv`` and ``<stem>-report.png/.svg``."""
    from .calibration.fit import calibrate
    from .calibration.measurements import read_measurements
    from .calibration.table import (checked_text, fits_bytes, report_plot, sha256, table_bytes,
                                    table_date)

    filament, day = checked_text(filament, "--filament"), table_date(date)
    manifest, manifest_bytes = _coupons(coupons_dir)
    readings = read_measurements(Path(measurements), manifest)
    calibration = calibrate(readings, manifest)
    out = Path(out)
    files = {out: table_bytes(calibration, manifest, filament, day, readings.sha256, sha256(manifest_bytes)),
             out.with_name(f"{out.stem}-fits.csv"): fits_bytes(calibration)}
    for fmt, data in report_plot(calibration, readings).items():
        files[out.with_name(f"{out.stem}-report.{fmt}")] = data
    for path, data in files.items():
        _write_file(path, data)
    return Written(tuple(files), calibration, calibration.warnings)


def calibrate_friction(readings: str | Path, coupons_dir: str | Path, out: str | Path) -> Written:
    """``fabgen calibrate friction``: mu per channel type, as CSV."""
    from .calibration.friction import fit_friction, friction_bytes, friction_warnings
    from .calibration.measurements import read_friction

    manifest, _ = _coupons(coupons_dir)
    read = read_friction(Path(readings), manifest)
    results = fit_friction(read, manifest)
    _write_file(Path(out), friction_bytes(results, manifest, read.sha256))
    return Written((Path(out),), results, friction_warnings(results))


def calibrate_photo(images, out: str | Path, coupons_dir: str | Path | None = None,
                    annotated_dir: str | Path | None = None) -> Written:
    """``fabgen calibrate photo``: ``angle_deg`` per coupon seen in each photo, and annotated copies."""
    from .calibration.photo import photo_files

    manifest = _coupons(coupons_dir)[0] if coupons_dir is not None else None
    out = Path(out)
    table, annotated, rows = photo_files([Path(p) for p in images], manifest)
    target = Path(annotated_dir) if annotated_dir is not None else out.with_name(f"{out.stem}-annotated")
    _write_tree(target, annotated)
    _write_file(out, table)
    return Written((out, *(target / name for name in sorted(annotated))), rows)


__all__ = ["BuildResult", "FingerTolerance", "Written", "append_line", "build", "build_design",
           "calibrate_coupons", "calibrate_fit", "calibrate_friction", "calibrate_photo",
           "check_tolerance", "design_files", "read_tree", "report", "solve", "tolerance", "validate",
           "write_file"]

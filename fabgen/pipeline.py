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
import secrets
import shutil
from dataclasses import dataclass
from pathlib import Path

from .design import Design, FingertipTrajectory, load_design
from .drawing import report_files
from .errors import ChecksFailed, DesignError, ToleranceExceeded, ValidationInputError
from .fabrication import Progress, finger_files, no_progress, weigher
from .manifest import ToleranceRecord, read_manifest
from .simulation import simulation_files
from .solution import FingerSolution, solve_finger
from .tolerance import ToleranceResult, analyse_finger, tolerance_record
from .validation import ValidationReport, validate_files


def solve(design_path: str | Path):
    """Load a design and solve every finger, without meshes (``fabgen solve``)."""
    design = load_design(design_path)
    return design, tuple(solve_weighed(design, f) for f in design.fingers)


def solve_weighed(design: Design, finger) -> FingerSolution:
    """:func:`solve_finger` with its parts weighed (their masses, and the finger's weight under
    ``loads.gravity``)."""
    return solve_finger(design, finger, weigher(design, finger))


def report(folder: str | Path, progress: Progress = no_progress) -> tuple[Path, ...]:
    """``fabgen report``: re-render every finger's report below ``folder`` from its manifest."""
    from .validation import finger_prefixes

    root = Path(folder)
    tree = {name: data for name, data in read_tree(root).items() if name.endswith("manifest.json")}
    prefixes = finger_prefixes(tree)
    if not prefixes:
        raise ValidationInputError(f"{root}: no manifest.json found: not a fabgen build output")
    written = []
    for done, prefix in enumerate(prefixes):
        progress(f"report {prefix or root.name}", done, len(prefixes))
        name = f"{prefix}manifest.json"
        files = report_files(read_manifest(tree[name], name))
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

    Folders and files get the permissions the user's umask gives (``os.mkdir`` and
    ``open`` apply it; ``tempfile.mkdtemp`` would leave 0700). When anything fails,
    the staging folder goes, the previous output is put back, and the parent
    folders this call made are removed again: a failed build leaves nothing behind.
    """
    made = _make_folders(target.parent)
    staging = old = None
    try:
        staging, _ = _fresh(target.parent, f".{target.name}.", os.mkdir)
        for relative, data in sorted(files.items()):
            path = staging / relative
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            os.replace(target, old)
        os.replace(staging, target)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        if old is not None and not target.exists():
            os.replace(old, target)
        _remove_empty(made)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def build(design_path: str | Path, out_dir: str | Path = "out",
          progress: Progress = no_progress, report: bool | None = None) -> BuildResult:
    """``fabgen build``: every file of every finger under ``out_dir/<design name>/``.

    ``report``: draw each finger's report (matplotlib, about 0.6 s); ``None``
    draws it for fingers with a fingertip target, where comparing paths is the
    point. Nothing is written unless every stage of every finger succeeds.
    """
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
        solution = solve_weighed(design, finger)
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
    """Every file below ``folder`` by its relative POSIX path (for :func:`validate`)."""
    root = Path(folder)
    if not root.is_dir():
        raise ValidationInputError(f"{root}: not a folder")
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def validate(folder: str | Path, json_path: str | Path | None = None,
             junit_path: str | Path | None = None,
             progress: Progress = no_progress) -> ValidationReport:
    """``fabgen validate``: check a build's output folder (a design's or one finger's).

    Writes the report as JSON and/or JUnit XML when paths are given.
    """
    from .export.jsondoc import export_json
    from .export.junit import export_junit

    report = validate_files(read_tree(folder), progress)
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

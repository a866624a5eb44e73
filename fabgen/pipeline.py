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
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import FingertipTrajectory, load_design
from .design.consistency import check_routed
from .drawing import report_files
from .enums import PartRole
from .errors import ChecksFailed, DesignError, ExportError, ValidationInputError
from .fabrication import Progress, finger_files, no_progress, plan_parts, print_files
from .manifest import read_manifest
from .solution import FingerSolution, solve_finger
from .validation import ValidationReport, validate_files


def solve(design_path: str | Path):
    """Load a design and solve every finger, without meshes (``fabgen solve``)."""
    design = load_design(design_path)
    return design, tuple(_solved(design, f) for f in design.fingers)


def _solved(design, finger) -> FingerSolution:
    """Stage 1 of a finger, then what its parts would be refused for once routing is known.

    ``routing: auto`` picks each joint's side here; a link whose channel then
    crosses the mid-plane is checked (:func:`fabgen.design.consistency.check_routed`)
    before any mesh is made, so ``solve`` and ``build`` refuse the same designs.
    """
    solution = solve_finger(design, finger)
    check_routed(finger, solution.stiffness.sides, design.min_wall_mm)
    _check_layout(solution)
    return solution


@dataclass(frozen=True, eq=False)
class _Box:
    """A planned part's bounding box as 12 triangles: all the print layout needs of it."""

    vertices_mm: np.ndarray
    faces: np.ndarray

    @classmethod
    def of(cls, shape) -> "_Box":
        length = getattr(shape, "total_length_mm", getattr(shape, "length_mm", 0.0))
        across = getattr(shape, "height_mm", getattr(shape, "thickness_mm", 0.0))
        lo, hi = np.array([0.0, -across / 2, -shape.width_mm / 2]), \
            np.array([length, across / 2, shape.width_mm / 2])
        corners = np.array([[(hi if (i >> axis) & 1 else lo)[axis] for axis in range(3)]
                            for i in range(8)])
        return cls(corners, _BOX_FACES)


#: the 12 outward triangles of a box whose corner i has bit k set where it is at the high end of axis k
_BOX_FACES = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                       [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])


def _check_layout(solution: FingerSolution) -> None:
    """Lay the finger's parts out for printing as their bounding boxes, before any mesh is made.

    The plates, STLs and profiles depend on the parts' sizes only, so
    :func:`fabgen.fabrication.print_files` runs here on boxes: a part larger
    than the bed, or more parts than the plates take, is refused now (exit 2)
    instead of after every mesh is built.
    """
    finger = solution.finger
    parts = {plan.name: (plan, _Box.of(plan.shape)) for plan in plan_parts(solution)}
    infill = {plan.name: float(solution.infill.infill_pct[plan.index - 1])
              for plan, _ in parts.values() if plan.role is PartRole.FLEXURE}
    try:
        print_files(finger.name, parts, infill, finger.modules[0].flexure.thickness_mm)
    except ExportError as error:
        raise DesignError(finger.field, f"its parts cannot be laid out for printing: {error}") from None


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
    design = load_design(design_path)
    files: dict[str, bytes] = {}
    solutions = []
    for finger in design.fingers:
        progress(f"{finger.name}: solving", 0, 1)
        solution = _solved(design, finger)
        solutions.append(solution)
        with_report = report if report is not None else isinstance(finger.target, FingertipTrajectory)
        made = finger_files(design, solution, progress)
        files.update({f"{finger.name}/{relative}": data for relative, data in made.files.items()})
        if with_report:
            progress(f"{finger.name}: report", 0, 1)
            drawn = report_files(made.manifest)  # as `fabgen report` redraws it
            files.update({f"{finger.name}/report/{name}": data for name, data in drawn.items()})
    progress("checking parts", 0, 1)
    report = validate_files(files, progress)
    if not report.passed:
        first = report.failures[0]
        raise ChecksFailed(
            f"{len(report.failures)} check(s) failed, nothing written; first: {first.finger}/"
            f"{first.item} {first.check}: {first.measured} (required {first.required})")
    target = Path(out_dir) / design.name
    _write_tree(target, files)
    return BuildResult(out_dir=target, files=tuple(target / r for r in sorted(files)),
                       solutions=tuple(solutions))


@dataclass(frozen=True)
class BuildFolder:
    """What :func:`read_build` found in a build folder."""

    files: dict[str, bytes]  # each manifest, what it lists, and the files fabgen writes after it
    listing: tuple[str, ...]  # every file below the folder, read or not (relative POSIX paths)


def read_build(folder: str | Path) -> BuildFolder:
    """The files of a build folder that validate reads, each within its cap, and the folder's listing.

    Each ``manifest.json`` below ``folder`` is read, then only the parts and
    plates it lists and the files fabgen writes after it
    (:mod:`fabgen.validation.files`), each at most its cap in
    :data:`~fabgen.validation.files.READ_LIMITS`. Every path a manifest gives
    must stay in its finger's folder, and no symbolic link is followed out of
    ``folder``. Anything that cannot be read is one
    :class:`~fabgen.errors.ValidationInputError` (exit 2).
    """
    from .validation.files import (READ_LIMITS, inside_path, listed_files, read_plan,
                                   written_after, written_beside)

    root = Path(folder)
    if not root.is_dir():
        raise ValidationInputError(f"{root}: not a folder")
    listing = _walk(root, READ_LIMITS)
    present = set(listing)
    files: dict[str, bytes] = {}
    manifests = {}
    for name in listing:
        if name == "manifest.json" or name.endswith("/manifest.json"):
            files[name] = _read_inside(root, name, READ_LIMITS.manifest_bytes)
            manifests[name[: -len("manifest.json")]] = read_manifest(files[name], name)
    wanted: dict[str, int] = {}
    for prefix, manifest in manifests.items():
        for path, field in listed_files(manifest).items():
            if not inside_path(path):
                raise ValidationInputError(f"{prefix}manifest.json: {field}: {path[:80]!r} is not a "
                                           "path inside the finger's folder")
        wanted.update({prefix + path: cap for path, (_, cap) in read_plan(manifest).items()})
        wanted.update({prefix + path: READ_LIMITS.other_bytes for path in written_after(manifest)})
    wanted.update({path: READ_LIMITS.other_bytes for path in written_beside(manifests.values())})
    for path, cap in sorted(wanted.items()):
        if path in present and path not in files:
            files[path] = _read_inside(root, path, cap)
    return BuildFolder(files=files, listing=tuple(listing))


def read_tree(folder: str | Path) -> dict[str, bytes]:
    """The files of a build folder that validate reads (:func:`read_build`), by relative POSIX path."""
    return read_build(folder).files


def _walk(root: Path, limits) -> list[str]:
    """Every entry below ``root`` that is not a folder (links not followed), sorted; capped in number and depth."""
    names: list[str] = []
    entries = 0

    def refuse(error: OSError) -> None:
        raise ValidationInputError(f"{error.filename}: cannot list: {error.strerror}")

    for here, folders, found in os.walk(root, onerror=refuse, followlinks=False):
        relative = Path(here).relative_to(root)
        depth = len(relative.parts)
        entries += len(folders) + len(found)
        if entries > limits.entries:
            raise ValidationInputError(f"{root}: more than {limits.entries} files and folders: not a "
                                       "fabgen build output")
        if depth > limits.depth:
            raise ValidationInputError(f"{root / relative}: folders nested more than {limits.depth} "
                                       "deep: not a fabgen build output")
        links = [f for f in folders if os.path.islink(os.path.join(here, f))]
        names += [(relative / f).as_posix() for f in found + links]
        folders.sort()
    return sorted(names)


def _read_inside(root: Path, relative: str, limit: int) -> bytes:
    """The bytes of regular file ``root/relative``, at most ``limit``; never through a link out of ``root``."""
    path = root / relative
    real, real_root = os.path.realpath(path), os.path.realpath(root)
    if os.path.commonpath([real, real_root]) != real_root:
        raise ValidationInputError(f"{relative}: a symbolic link out of {root}: validate does not "
                                   "follow links out of the folder it is given")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0) | \
        getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(real, flags)
    except OSError as error:
        raise ValidationInputError(f"{relative}: cannot read: {error.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ValidationInputError(f"{relative}: not a regular file")
        if info.st_size > limit:
            raise ValidationInputError(f"{relative} has {info.st_size} bytes, more than the {limit} "
                                       "validate reads of such a file")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as error:
        raise ValidationInputError(f"{relative}: cannot read: {error.strerror}") from None
    finally:
        os.close(fd)
    if total > limit:
        raise ValidationInputError(f"{relative} has more than the {limit} bytes validate reads of such a file")
    return b"".join(chunks)


def validate(folder: str | Path, json_path: str | Path | None = None,
             junit_path: str | Path | None = None,
             progress: Progress = no_progress, strict: bool = False) -> ValidationReport:
    """``fabgen validate``: check a build's output folder (a design's or one finger's).

    Reads what :func:`read_build` reads. A file in a finger's folder that its
    manifest does not list is a warning, or with ``strict`` a failed check.
    Writes the report as JSON and/or JUnit XML when paths are given.
    """
    from .export.jsondoc import export_json
    from .export.junit import export_junit

    found = read_build(folder)
    report = validate_files(found.files, progress, listing=found.listing, strict=strict)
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


__all__ = ["BuildFolder", "BuildResult", "build", "read_build", "read_tree", "report", "solve",
           "validate"]

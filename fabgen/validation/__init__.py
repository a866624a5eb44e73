"""Checks of what ``fabgen build`` writes: meshes, dimensions, walls, tendon path, fit, motion, plates.

:func:`validate_files` judges a build's files (relative path -> bytes) against
the manifests among them, measuring the meshes themselves (rays, manifold3d
booleans), so a part edited or broken after the build is caught. Every check
gives a :class:`CheckResult` with what was measured and what was required.
``fabgen build`` runs the same checks before it writes anything; ``fabgen
validate`` runs them on a folder.

- :mod:`.model`: the finger as read back (manifest records, meshes, each part's
  manifold3d solid made once);
- :mod:`.parts`: per part (``mesh.*``, ``dimensions.*``, ``wall.*``, ``tendon.*``);
- :mod:`.joints`: per joint (``fit.pocket``, ``motion.collision``);
- :mod:`.plates`: per 3MF plate (``plate.*``);
- :mod:`.assembly`: that the parts go together (``fit.pin``, ``wall.pin``,
  ``label.*``, ``mount.*``, ``tip.termination``, and ``tendon.path``'s bore as printed);
- :mod:`.simulation`: the MuJoCo files (``simulation.*``);
- :mod:`.files`: what validate reads of a folder, within which caps, and the
  files no manifest lists (a warning; ``files.unlisted`` with ``strict``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping

import numpy as np

from ..errors import FabgenError, ValidationInputError
from ..tasks import in_order
from .assembly import coupon_checks, part_checks, pin_fit_check
from ..manifest import read_manifest
from .files import READ_LIMITS, known_files, open_build, unlisted, written_beside
from .joints import fit_check, motion_check
from .model import CONTACT_VOLUME_MM3, DIMENSION_TOLERANCE_FRAC, FIT_TOLERANCE_MM, load_finger
from .parts import dimension_checks, mesh_checks, tendon_checks, wall_checks
from .plates import plate_checks
from .simulation import finger_simulation_checks, hand_simulation_checks


@dataclass(frozen=True)
class CheckResult:
    """One check of one part (or joint, or plate)."""

    finger: str
    item: str  # part file stem, "joint-03" or a plate file name
    check: str  # e.g. "mesh.closed", "wall.channel"
    passed: bool
    measured: str
    required: str
    figures: Mapping[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"finger": self.finger, "item": self.item, "check": self.check,
                "passed": self.passed, "measured": self.measured, "required": self.required,
                "figures": dict(self.figures)}


@dataclass(frozen=True)
class ValidationReport:
    results: tuple[CheckResult, ...]
    warnings: tuple[str, ...] = ()  # e.g. a file in a finger's folder that its manifest does not list

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if not r.passed)

    @property
    def passed(self) -> bool:
        return not self.failures

    def ordered(self) -> tuple[CheckResult, ...]:
        """Failures first, then the rest, each in check order."""
        return self.failures + tuple(r for r in self.results if r.passed)

    def as_dict(self) -> dict:
        return {"passed": self.passed, "checks": len(self.results),
                "failures": len(self.failures), "warnings": list(self.warnings),
                "results": [r.as_dict() for r in self.ordered()]}


def _result(finger: str, item: str, row: tuple) -> CheckResult:
    check, passed, measured, required, figures = row
    return CheckResult(finger, item, check, bool(passed), measured, required,
                       {k: float(v) for k, v in figures.items()})


def finger_prefixes(files: Mapping[str, bytes]) -> tuple[str, ...]:
    """Folders (with trailing '/') that hold a manifest.json, or '' for the top."""
    return tuple(sorted(name[: -len("manifest.json")] for name in files
                        if name == "manifest.json" or name.endswith("/manifest.json")))


def validate_files(files: Mapping[str, bytes],
                   progress: Callable[[str, int, int], None] | None = None, *,
                   listing: Iterable[str] | None = None, strict: bool = False,
                   run: Callable = in_order) -> ValidationReport:
    """Run every check on a build's files (paths relative to the design's output folder).

    ``listing``: every file found in the folder (read or not); one that no
    manifest lists and fabgen does not write (:mod:`.files`) is a warning, or
    with ``strict`` a failed ``files.unlisted`` check. ``run(function, tasks, here)``
    runs the checks' tasks, two per finger (its parts; the rest), each given its
    folder's files and the design's top-level ones, and returns their rows in order
    (the build's processes: :class:`fabgen.pipeline.parallel.Workers`; ``here``,
    the same tasks with the progress callback, for the calling process).
    """
    prefixes = finger_prefixes(files)
    if not prefixes:
        raise ValidationInputError("no manifest.json found: not a fabgen build output")
    manifests = {p: read_manifest(files[f"{p}manifest.json"], f"{p}manifest.json") for p in prefixes}
    own = [{name: data for name, data in files.items() if name.startswith(p) or "/" not in name}
           for p in prefixes] if len(prefixes) > 1 else [files]
    halves = ("both",) if run is in_order else HALVES  # in one process, each finger loaded once
    tasks = [(half, p, manifests[p], folder) for p, folder in zip(prefixes, own) for half in halves]
    rows = run(_finger_half, [task + (None,) for task in tasks], [task + (progress,) for task in tasks])
    results: list[CheckResult] = []
    for i, prefix in enumerate(prefixes):
        mine = rows[i * len(halves):(i + 1) * len(halves)]
        results += [row for part in reversed(mine) for row in part]  # its parts' rows first
        results += _hand_results(prefix, manifests[prefix], files)
    return _with_unlisted(results, listing or (), manifests, strict)


def validate_folder(folder, progress: Callable[[str, int, int], None] | None = None,
                    strict: bool = False) -> ValidationReport:
    """:func:`validate_files` on a folder on disk, reading one finger at a time (:mod:`.files`)."""
    build = open_build(folder)
    if not build.prefixes:
        raise ValidationInputError(f"{build.root}: no manifest.json found: not a fabgen build output")
    results: list[CheckResult] = []
    manifests = {}
    for finger in build.fingers():
        results += _finger_results(finger.prefix, finger.manifest, finger.files, progress)
        results += _hand_results(finger.prefix, finger.manifest, finger.files)
        manifests[finger.prefix] = finger.manifest
    return _with_unlisted(results, build.listing, manifests, strict)


def _with_unlisted(results: list[CheckResult], listing: Iterable[str], manifests: Mapping,
                   strict: bool) -> ValidationReport:
    """The report, with a warning (or with ``strict`` a failed check) per unlisted file."""
    known = {prefix: known_files(m) for prefix, m in manifests.items()}
    warnings = []
    for prefix, name in unlisted(listing, known, written_beside(manifests.values())):
        finger = manifests[prefix].finger if prefix in manifests else ""
        where = "its manifest does not list it" if prefix in manifests else \
            "it is in no finger's folder and not a file fabgen writes"
        if strict:
            results.append(CheckResult(finger, name[len(prefix):], "files.unlisted", False, where,
                                       "every file listed by its finger's manifest or written by fabgen"))
        else:
            warnings.append(f"{name}: {where} (not checked; --strict makes this a failure)")
    return ValidationReport(tuple(results), tuple(warnings))


#: the two halves of a finger's checks: its joints, plates and MuJoCo file; its parts. The plates
#: go first, while the heap is small: a 4 MiB model parses into a few hundred thousand objects, and
#: after the mesh checks (manifold3d's threads and arenas) that would pass 300 MB. Their rows are
#: reported the other way round (:func:`_finger_results`).
HALVES = ("rest", "parts")


def _finger_results(prefix: str, manifest, files: Mapping[str, bytes],
                    progress: Callable[[str, int, int], None] | None) -> list[CheckResult]:
    """Every check of one finger but the hand's (:func:`_hand_results`): both halves."""
    parts = load_finger(prefix, files, manifest)
    rest = _other_results(prefix, manifest, files, parts, progress)
    return _part_results(manifest, parts, progress) + rest


def _finger_half(half: str, prefix: str, manifest, files: Mapping[str, bytes],
                 progress: Callable[[str, int, int], None] | None) -> list[CheckResult]:
    """One half of a finger's checks (:data:`HALVES`), or ``"both"``; ``files``, its folder's
    and the design's top-level ones."""
    if half == "both":
        return _finger_results(prefix, manifest, files, progress)
    parts = load_finger(prefix, files, manifest)
    if half == "parts":
        return _part_results(manifest, parts, progress)
    return _other_results(prefix, manifest, files, parts, progress)


def _part_results(manifest, parts, progress) -> list[CheckResult]:
    """Every part's checks: mesh, dimensions, walls, tendon path, assembly features."""
    from ..geometry.shapes import LinkShape, channel_sides

    finger, sides = manifest.finger, manifest.sides
    total = len(parts) + manifest.modules
    results = []
    for done, part in enumerate(parts.values()):
        if progress:
            progress(f"{finger}: {part.stem}", done, total)
        rows = list(mesh_checks(part)) + list(dimension_checks(part))
        if isinstance(part.shape, LinkShape):
            entry, exit_ = (part.shape.entry_side, part.shape.exit_side) if part.record.module == 0 and \
                part.record.role.value == "coupon" else channel_sides(sides, part.record.module)
            rows += list(wall_checks(part, manifest.checks.min_wall_mm))
            rows += list(tendon_checks(part, manifest.tendon.diameter_mm, entry, exit_))
        rows += list(part_checks(part, manifest))
        results += [_result(finger, part.stem, row) for row in rows]
    return results


def _other_results(prefix: str, manifest, files: Mapping[str, bytes], parts, progress) -> list[CheckResult]:
    """Every joint's checks, the fit coupon's, every plate's and the finger's MuJoCo file's."""
    from ..manifest import coupon_parts

    finger, sides, n = manifest.finger, manifest.sides, manifest.modules
    links = [parts[p.stem] for p in manifest.link_parts]
    flexures = [parts[p.stem] for p in manifest.flexure_parts]
    infill = {j.plate.object: j.infill_pct for j in manifest.joints}
    plate_rows = []
    for plate in manifest.plates:
        path = f"{prefix}{plate.file}"
        if path not in files:
            raise ValidationInputError(f"{path}: listed in the manifest but missing")
        try:
            rows = list(plate_checks(plate, files[path], parts, infill, manifest.printer))
        except FabgenError as error:
            rows = [("plate.objects", False, str(error), "a readable 3MF package", {})]
        plate_rows += [_result(finger, plate.file, row) for row in rows]
    results = []
    angles = np.array(manifest.prediction.joint_angles_rad)
    for i in range(n):
        if progress:
            progress(f"{finger}: joint {i + 1}", len(parts) + i, len(parts) + n)
        item, pair = f"joint-{i + 1:02d}", (links[i], links[i + 1])
        results.append(_result(finger, item, fit_check(flexures[i], pair)))
        if pair[0].shape.pins is not None:
            results.append(_result(finger, item, pin_fit_check(flexures[i], pair, ("distal", "proximal"))))
        results.append(_result(finger, item, motion_check(*pair, flexures[i], sides[i], angles[:, i])))
    coupon = coupon_parts(manifest)
    if coupon:
        results += [_result(finger, "fit-coupon", row)
                    for row in coupon_checks(parts[coupon[0].stem], parts[coupon[1].stem])]
    results += plate_rows
    results += [_result(finger, f"{finger}.xml", row)
                for row in finger_simulation_checks(prefix, manifest, files)]
    return results


def _hand_results(prefix: str, manifest, files: Mapping[str, bytes]) -> list[CheckResult]:
    """The hand's MuJoCo file as it holds this finger (it reads every finger's meshes)."""
    return [_result(manifest.finger, f"{manifest.design.name}.xml", row)
            for row in hand_simulation_checks(prefix, manifest, files)]


__all__ = ["CONTACT_VOLUME_MM3", "DIMENSION_TOLERANCE_FRAC", "FIT_TOLERANCE_MM", "READ_LIMITS",
           "CheckResult", "ValidationReport", "finger_prefixes", "validate_files", "validate_folder"]

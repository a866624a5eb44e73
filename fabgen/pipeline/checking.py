"""``fabgen validate``: a build's folder checked as it is on disk (:mod:`fabgen.validation`).

Kept apart from :mod:`.building` so that the command imports only the checks, not the
stages that make the files (the solve, the meshes, the plates): the template's validate took
0.71 s as a whole process against 0.85 s (measured).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..validation import ValidationReport, validate_folder
from ..validation.files import open_build
from .writing import _recover_tree, _write_file


def read_tree(folder: str | Path) -> dict[str, bytes]:
    """The files of a build folder that validate reads, every finger's at once, by relative POSIX path.

    Each manifest and only what it lists, each file within its cap
    (:mod:`fabgen.validation.files`); ``fabgen validate`` reads them one finger
    at a time.
    """
    return open_build(folder).read_all()


def validate(folder: str | Path, json_path: str | Path | None = None,
             junit_path: str | Path | None = None,
             progress: Callable[[str, int, int], None] | None = None,
             strict: bool = False) -> ValidationReport:
    """``fabgen validate``: check a build's output folder (a design's or one finger's).

    Reads what :func:`read_tree` reads, one finger at a time. A file in a finger's folder that its
    manifest does not list is a warning, or with ``strict`` a failed check.
    Writes the report as JSON and/or JUnit XML when paths are given.
    """
    from ..export.jsondoc import export_json
    from ..export.junit import export_junit

    _recover_tree(Path(folder))
    report = validate_folder(folder, progress, strict=strict)
    outputs = {json_path: lambda: export_json(report.as_dict()),
               junit_path: lambda: export_junit(report.ordered())}
    for path, render in outputs.items():
        if path is not None:
            _write_file(Path(path), render())
    return report

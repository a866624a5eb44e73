"""Errors fabgen raises; the CLI maps them to exit codes (leaf module).

Exit codes: 2 for input that cannot be used (a bad design, a build folder or
manifest that cannot be read), 1 for work that ran and failed (a check, a
geometry problem, an I/O failure while writing).
"""

from __future__ import annotations


class FabgenError(Exception):
    """Base class of every error fabgen raises on purpose."""

    exit_code = 1


class FieldError(FabgenError):
    """Bad input that says where: a design field, and optionally a joint (1-based).

    The mechanics know joints, not the YAML: they raise with ``field=""`` and
    ``joint=3``; the stage that knows the YAML path re-raises with
    :meth:`within` (``fingers[0]``). The message reads
    ``<field>: joint <j>: <reason>`` with the parts that are known.
    """

    exit_code = 2

    def __init__(self, field: str, reason: str, joint: int | None = None) -> None:
        self.field = field
        self.reason = reason
        self.joint = joint
        super().__init__(self.message)

    def __reduce__(self):
        """Pickled by its fields (a finger built in a worker process raises it in the caller)."""
        return type(self), (self.field, self.reason, self.joint)

    @property
    def message(self) -> str:
        text = self.reason if self.joint is None else f"joint {self.joint}: {self.reason}"
        return f"{self.field}: {text}" if self.field else text

    def within(self, prefix: str) -> "FieldError":
        """The same error, its field placed under ``prefix`` (e.g. ``fingers[0]``)."""
        field = ".".join(p for p in (prefix, self.field) if p)
        return type(self)(field, self.reason, self.joint)


class DesignError(FieldError):
    """A design file, or a file it refers to, is invalid.

    ``field`` is the path of the offending field in the design file, e.g.
    ``fingers[0].module.flexure.thickness_mm``; the message reads
    ``<field>: <reason>``.
    """


class SolveError(FieldError):
    """The mechanics cannot produce a design (e.g. ratios outside the material range)."""


class ValidationInputError(FabgenError):
    """A build folder, or a file a manifest lists, cannot be read: nothing could be checked."""

    exit_code = 2


class ManifestError(ValidationInputError):
    """A manifest.json is not one this fabgen can read (malformed, or of another version)."""


class GeometryError(FabgenError):
    """A part could not be built as a valid closed solid."""


class ChecksFailed(GeometryError):
    """A build's own checks failed on what it made; nothing was written."""


class ToleranceExceeded(FabgenError):
    """The printed finger misses its target by more than ``target.tolerance_mm``; nothing written."""


class ExportError(FabgenError):
    """Output could not be serialised or written."""

"""Errors fabgen raises; the CLI maps them to exit codes (leaf module)."""

from __future__ import annotations


class FabgenError(Exception):
    """Base class of every error fabgen raises on purpose."""

    exit_code = 1


class DesignError(FabgenError):
    """A design file, or a file it refers to, is invalid.

    ``field`` is the path of the offending field in the design file, e.g.
    ``fingers[0].module.flexure.thickness_mm``; the message reads
    ``<field>: <reason>``.
    """

    exit_code = 2

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}" if field else reason)


class SolveError(FabgenError):
    """The mechanics cannot produce a design (e.g. ratios outside the material range)."""

    exit_code = 2

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}" if field else reason)


class GeometryError(FabgenError):
    """A part could not be built as a valid closed solid."""


class ExportError(FabgenError):
    """Output could not be serialised or written."""

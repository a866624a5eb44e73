"""A base design with some fields replaced, by their dotted paths: the designs of a sweep.

A path names a field as fabgen's messages do: ``module.flexure.length_mm``,
``fingers[0].actuation.max_force_n``, ``material.flexure`` (a table),
``fingers[0].target.joint_trajectory`` (a target file); ``fingers[*]`` means
every finger. A value replaces what the base design has there (mappings on the
way that the base does not have are made); file names in values are relative
to the base design's folder, as in the design itself.

:func:`overridden_design` applies the replacements to the base's YAML data and
reads the result as any design is read (:func:`~fabgen.design.parse_design`:
every check, the same messages); the design's hash is that of the text it was
read from. :func:`check_paths` refuses a path the design format does not have,
before any design is built, with one line that names it.
"""

from __future__ import annotations

import copy
import functools
import re
from pathlib import Path
from typing import Any, Iterable

from ..errors import DesignError
from .reading import load_yaml, read_text
from .records import LIMITS

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+|\*)\]")
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[(\d+|\*)\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[(\d+|\*)\])*)*")


class PathError(Exception):
    """An override path that does not lead anywhere in the base design (message: why)."""


def path_keys(path: str) -> tuple[str | int, ...]:
    """``"fingers[0].module.flexure.length_mm"`` -> ``("fingers", 0, "module", ...)``; ``[*]`` is ``"*"``."""
    if not isinstance(path, str) or not _PATH.fullmatch(path):
        raise PathError("not a field path (names joined by '.', list items as [0] or [*])")
    return tuple(name if name else (index if index == "*" else int(index))
                 for name, index in _TOKEN.findall(path))


def _text(keys) -> str:
    out = ""
    for key in keys:
        out += f"[{key}]" if isinstance(key, int) or key == "*" else (f".{key}" if out else key)
    return out


def _set(node: Any, keys: tuple, value: Any, done: tuple = ()) -> None:
    key, rest = keys[0], keys[1:]
    here = _text(done + (key,))
    if isinstance(key, str) and key != "*":
        if not isinstance(node, dict):
            raise PathError(f"{_text(done)} is not a mapping in the base design")
        if not rest:
            node[key] = copy.deepcopy(value)
            return
        if node.get(key) is None:
            node[key] = [] if isinstance(rest[0], int) or rest[0] == "*" else {}
        _set(node[key], rest, value, done + (key,))
        return
    if not isinstance(node, list):
        raise PathError(f"{_text(done)} is not a list in the base design (it is "
                        f"{type(node).__name__}), so it has no item {here[len(_text(done)):]}")
    items = range(len(node)) if key == "*" else [key]
    if key != "*" and key >= len(node):
        raise PathError(f"the base design has no {here} (it lists {len(node)})")
    for index in items:
        if rest:
            _set(node[index], rest, value, done + (index,))
        else:
            node[index] = copy.deepcopy(value)


def apply_overrides(raw: Any, overrides: Iterable[tuple[str, Any]]) -> dict:
    """A deep copy of a design's YAML data with each ``(path, value)`` set, in order."""
    data = copy.deepcopy(raw)
    for path, value in overrides:
        _set(data, path_keys(path), value)
    return data


@functools.lru_cache(maxsize=1)
def _dumper():
    import yaml  # deferred: only a sweep writes YAML

    base = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

    class Dumper(base):  # type: ignore[misc, valid-type]
        """Writes every value out: a design may not hold aliases (design.reading)."""

        def ignore_aliases(self, data):
            return True

    return yaml, Dumper


def design_text(data: dict) -> str:
    """YAML text of a design's data (keys in their order, no aliases)."""
    yaml, dumper = _dumper()
    return yaml.dump(data, Dumper=dumper, sort_keys=False, allow_unicode=True, width=100)


def base_data(path: Path) -> dict:
    """The YAML data of a base design file (read with the design's bounds)."""
    return load_yaml(read_text(path, "base", LIMITS.design_file_bytes), path.name)


def overridden_design(path: str | Path, overrides: Iterable[tuple[str, Any]], data: dict | None = None):
    """The design at ``path`` with ``overrides`` applied, read and checked like a design file.

    Raises :class:`~fabgen.errors.DesignError` for a design the overrides make
    invalid (a sweep's "refused" row).
    """
    from . import parse_design

    path = Path(path)
    data = base_data(path) if data is None else data
    try:
        changed = apply_overrides(data, overrides)
    except PathError as error:
        raise DesignError("", str(error)) from None
    return parse_design(design_text(changed), path)


def check_paths(path: str | Path, overrides: dict[str, list]) -> None:
    """Refuse any override path that is not a field of the design format.

    ``overrides``: path -> the values it takes. Each path is tried alone on the
    base design with its first value: an unknown field on the way, a mapping or
    list that is not there, raise a :class:`DesignError` naming the path. (A
    value the field refuses is a design's outcome, not the sweep's error.) The
    base design must be valid (the caller reads it first).
    """
    from . import parse_design

    path = Path(path)
    data = base_data(path)
    for field, values in overrides.items():
        try:
            keys = path_keys(field)
            changed = apply_overrides(data, [(field, values[0])])
        except PathError as error:
            raise DesignError(field, str(error)) from None
        concrete = _text(tuple(0 if k == "*" else k for k in keys))
        try:
            parse_design(design_text(changed), path)
        except DesignError as error:
            on_path = concrete == error.field or concrete.startswith(f"{error.field}.") \
                or concrete.startswith(f"{error.field}[")
            if error.field and on_path and error.reason.startswith(("unknown field", "must be a mapping")):
                reason = error.reason if error.field == concrete else f"{error.field}: {error.reason}"
                raise DesignError(field, reason) from None

"""The sweep file: a base design and the overrides of each design, as a grid or a list.

::

    fabgen_sweep: 1
    name: flexure-lengths             # optional; the file's stem by default (names the output folder)
    base: soft-sixthfinger.yaml       # relative to this file
    grid:                             # every combination, the first path varying slowest
      module.flexure.length_mm: [11, 13, 15]
      fingers[0].actuation.max_force_n: [1.0, 1.5, 2.0]
    # or, instead of grid, one mapping of overrides per design:
    # list:
    #   - {module.flexure.length_mm: 11}
    #   - {module.flexure.length_mm: 15, material.flexure: my-table.csv}

Paths are those of :mod:`fabgen.design.overrides` (``fingers[*]`` for every
finger); a path the design format does not have is refused before anything is
built. Each design's row key is a hash of the base design's text and its
overrides, so a resumed sweep knows the rows it has.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..design import parse_design
from ..design.fields import mapping, name, shown
from ..design.overrides import check_paths
from ..design.reading import load_yaml, read_text
from ..design.records import LIMITS
from ..errors import DesignError

FORMAT_VERSION = 1
#: most designs one sweep file may describe (its table then has as many rows)
MAX_DESIGNS = 1_000_000


@dataclass(frozen=True)
class SweepDesign:
    """One design of the sweep: its key and the values of the sweep's paths it sets."""

    key: str
    overrides: tuple[tuple[str, Any], ...]  # (path, value), in the sweep's path order


@dataclass(frozen=True)
class Sweep:
    name: str
    source: Path  # the sweep file
    base: Path  # the base design
    paths: tuple[str, ...]  # every override path, in the order of the file (the table's columns)
    designs: tuple[SweepDesign, ...]


def design_key(base_sha256: str, overrides) -> str:
    """16 hex digits of SHA-256 over the base design's hash and the overrides (canonical JSON)."""
    text = json.dumps({"base": base_sha256, "overrides": [[p, v] for p, v in overrides]},
                      sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]


def _values(raw: Any, where: str) -> list:
    if not isinstance(raw, list) or not raw:
        raise DesignError(where, f"must be a non-empty list of values, got {shown(raw)}")
    return raw


def _grid(raw: Any) -> tuple[tuple[str, ...], list[list[tuple[str, Any]]], dict[str, list]]:
    if not isinstance(raw, dict) or not raw:
        raise DesignError("grid", f"must be a mapping of field paths to lists of values, got {shown(raw)}")
    columns = {str(path): _values(values, f"grid.{path}") for path, values in raw.items()}
    total = math.prod(len(v) for v in columns.values())
    if total > MAX_DESIGNS:
        raise DesignError("grid", f"makes {total} designs, more than the {MAX_DESIGNS} a sweep may have")
    paths = tuple(columns)
    rows = [list(zip(paths, combo)) for combo in itertools.product(*columns.values())]
    return paths, rows, columns


def _list(raw: Any) -> tuple[tuple[str, ...], list[list[tuple[str, Any]]], dict[str, list]]:
    if not isinstance(raw, list) or not raw:
        raise DesignError("list", f"must be a non-empty list of mappings of overrides, got {shown(raw)}")
    if len(raw) > MAX_DESIGNS:
        raise DesignError("list", f"has {len(raw)} designs, more than the {MAX_DESIGNS} a sweep may have")
    paths: dict[str, list] = {}
    rows = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict):
            raise DesignError(f"list[{i}]", f"must be a mapping of field paths to values, got {shown(item)}")
        for path, value in item.items():
            paths.setdefault(str(path), []).append(value)
        rows.append([(str(p), v) for p, v in item.items()])
    order = tuple(paths)
    rows = [sorted(r, key=lambda pv: order.index(pv[0])) for r in rows]
    return order, rows, paths


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; raises :class:`DesignError` (one line, exit 2)."""
    from ..design.trajectory import sha256

    path = Path(path)
    raw = load_yaml(read_text(path, "sweep", LIMITS.design_file_bytes), path.name)
    raw = mapping(raw if raw is not None else {}, "", ("fabgen_sweep", "name", "base", "grid", "list"))
    if type(raw.get("fabgen_sweep")) is not int or raw["fabgen_sweep"] != FORMAT_VERSION:
        raise DesignError("fabgen_sweep", f"must be {FORMAT_VERSION} (the sweep file format version), "
                                          f"got {shown(raw.get('fabgen_sweep'))}")
    sweep_name = name(raw.get("name", path.stem), "name")
    if not isinstance(raw.get("base"), str) or not raw["base"]:
        raise DesignError("base", f"must name the base design file, got {shown(raw.get('base'))}")
    base = path.parent / raw["base"]
    if ("grid" in raw) == ("list" in raw):
        raise DesignError("", f"{path.name}: must give exactly one of grid or list")
    paths, rows, values = _grid(raw["grid"]) if "grid" in raw else _list(raw["list"])
    base_text = read_text(base, "base", LIMITS.design_file_bytes)
    try:
        parse_design(base_text, base)
    except DesignError as error:
        raise error.within("base") from None
    try:
        check_paths(base, values)
    except DesignError as error:
        raise error.within("grid" if "grid" in raw else "list") from None
    base_sha = sha256(base_text)
    designs = tuple(SweepDesign(design_key(base_sha, row), tuple(row)) for row in rows)
    if len({d.key for d in designs}) != len(designs):
        seen: set[str] = set()
        first = next(i for i, d in enumerate(designs) if d.key in seen or seen.add(d.key))
        raise DesignError("list" if "list" in raw else "grid",
                          f"design {first + 1} repeats an earlier one (the same overrides)")
    return Sweep(name=sweep_name, source=path, base=base, paths=paths, designs=designs)

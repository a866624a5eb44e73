"""Test helper: attribute the filament a G-code file extrudes to objects and feature types.

Reads PrusaSlicer's comments: ``; printing object NAME id:N copy M`` /
``; stop printing object NAME ...`` (with ``--gcode-label-objects``) set the
current object, and ``;TYPE:Internal infill`` sets the current feature (it
stays in force across objects until the next ``;TYPE:``). Extrusion is the
positive E advance of G0/G1/G2/G3 moves that also move in X or Y; retractions,
de-retractions (E-only moves) and wipes (negative E) are not extrusion.
Absolute (``M82``) and relative (``M83``) E, and ``G92 E`` resets, are followed.
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass, field

_OBJECT_START = re.compile(r"^; printing object (.+?)(?: id:\d+ copy \d+)?\s*$")
_OBJECT_STOP = re.compile(r"^; stop printing object (.+?)(?: id:\d+ copy \d+)?\s*$")
_WORD = re.compile(r"([A-Z])([-+]?(?:\d+\.?\d*|\.\d+))")


@dataclass
class Extrusion:
    """Filament length (mm) extruded per (object, feature); object None is outside every label."""

    by_object_feature: dict[tuple[str | None, str | None], float] = field(default_factory=lambda: defaultdict(float))
    errors: list[str] = field(default_factory=list)

    def of(self, name: str | None, feature: str | None = None) -> float:
        """Filament of one object (all features when ``feature`` is None)."""
        return sum(v for (obj, feat), v in self.by_object_feature.items()
                   if obj == name and (feature is None or feat == feature))

    @property
    def objects(self) -> set[str]:
        return {obj for obj, _ in self.by_object_feature if obj is not None}

    @property
    def features(self) -> set[str]:
        return {feat for _, feat in self.by_object_feature if feat is not None}


def parse_extrusion(text: str) -> Extrusion:
    """Filament extruded per object and ``;TYPE:`` feature in a G-code text."""
    result = Extrusion()
    relative = False
    e = 0.0
    current_object: str | None = None
    feature: str | None = None
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith(";"):
            if line.startswith(";TYPE:"):
                feature = line[len(";TYPE:"):].strip()
            elif (match := _OBJECT_START.match(line)):
                if current_object is not None:
                    result.errors.append(f"{match[1]!r} starts inside {current_object!r}")
                current_object = match[1]
            elif (match := _OBJECT_STOP.match(line)):
                if match[1] != current_object:
                    result.errors.append(f"stop of {match[1]!r} while in {current_object!r}")
                current_object = None
            continue
        code = line.split(";", 1)[0].strip().upper()
        if not code:
            continue
        command = code.split()[0]
        if command == "M82":
            relative = False
        elif command == "M83":
            relative = True
        elif command == "G92":
            words = dict(_WORD.findall(code[len(command):]))
            if "E" in words:
                e = float(words["E"])
        elif command in ("G0", "G1", "G2", "G3"):
            words = dict(_WORD.findall(code[len(command):]))
            if "E" not in words:
                continue
            value = float(words["E"])
            delta = value if relative else value - e
            e = e + value if relative else value
            if delta > 0 and ("X" in words or "Y" in words):
                result.by_object_feature[current_object, feature] += delta
    if current_object is not None:
        result.errors.append(f"{current_object!r} is never stopped")
    return result


def config_values(text: str) -> dict[str, str]:
    """The ``; key = value`` configuration block PrusaSlicer writes at the end of a G-code file."""
    values = {}
    for line in text.splitlines():
        match = re.match(r"^; ([a-z0-9_]+) = (.*)$", line)
        if match:
            values[match[1]] = match[2]
    return values

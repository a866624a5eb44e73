"""Test helper: attribute the filament a G-code file extrudes to objects, feature types, layers and places.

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

import numpy as np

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
    """Filament extruded per object and ``;TYPE:`` feature in a PrusaSlicer G-code text."""
    path = parse_toolpath(text)
    result = Extrusion(errors=list(path.errors))
    for name, feature, e in zip(path.objects, path.features, path.e.tolist()):
        result.by_object_feature[name, feature] += e
    return result


def config_values(text: str) -> dict[str, str]:
    """The ``; key = value`` configuration block PrusaSlicer writes at the end of a G-code file."""
    values = {}
    for line in text.splitlines():
        match = re.match(r"^; ([a-z0-9_]+) = (.*)$", line)
        if match:
            values[match[1]] = match[2]
    return values


# ---------------------------------------------------------------- toolpaths with positions

PRUSA_FEATURES = {"perimeter": ("Perimeter", "External perimeter", "Overhang perimeter"),
                  "solid": ("Solid infill", "Top solid infill", "Bridge infill", "Gap fill"),
                  "sparse": ("Internal infill",)}
"""PrusaSlicer 2.5 ``;TYPE:`` names by kind of extrusion."""
CURA_FEATURES = {"perimeter": ("WALL-OUTER", "WALL-INNER"), "solid": ("SKIN",), "sparse": ("FILL",)}
"""CuraEngine 4.13 ``;TYPE:`` names by kind of extrusion."""

_CURA_MESH = re.compile(r"^;MESH:(.+?)\s*$")


@dataclass
class Toolpath:
    """Every extruding XY move of a G-code file, as parallel arrays (one row per move).

    ``z`` is the top of the move's layer and ``height`` the layer's height
    (PrusaSlicer's ``;Z:``/``;HEIGHT:``; for Cura the nozzle's Z and its
    difference to the next lower layer that extrudes). ``tool`` is the active
    ``T`` number. Cura's objects are its ``;MESH:`` names (the STL paths).
    """

    objects: list[str | None]
    features: list[str | None]
    tool: np.ndarray
    z: np.ndarray
    height: np.ndarray
    start: np.ndarray  # (n, 2) XY
    end: np.ndarray  # (n, 2)
    e: np.ndarray  # filament length, mm
    tool_changes: list[tuple[float, int, int]]  # (z, tool, moves before it) per T command, in order
    errors: list[str] = field(default_factory=list)  # object labels that do not nest

    def mask(self, name: str | None = None, features=None) -> np.ndarray:
        chosen = np.ones(len(self.e), dtype=bool)
        if name is not None:
            chosen &= np.array([o == name for o in self.objects], dtype=bool)
        if features is not None:
            chosen &= np.array([f in features for f in self.features], dtype=bool)
        return chosen

    def clipped_e(self, chosen: np.ndarray, x_range: tuple[float, float] | None = None,
                  origin=(0.0, 0.0), axis=(1.0, 0.0)) -> np.ndarray:
        """Each move's filament inside a band ``lo <= (p - origin) · axis <= hi`` (by length, 0 outside)."""
        e = np.where(chosen, self.e, 0.0)
        if x_range is None:
            return e
        u0 = (self.start - origin) @ np.asarray(axis, dtype=float)
        u1 = (self.end - origin) @ np.asarray(axis, dtype=float)
        lo, hi = x_range
        span = u1 - u0
        moving = np.abs(span) > 1e-12
        t_lo = np.where(moving, (lo - u0) / np.where(moving, span, 1), 0.0)
        t_hi = np.where(moving, (hi - u0) / np.where(moving, span, 1), 1.0)
        enter, leave = np.minimum(t_lo, t_hi), np.maximum(t_lo, t_hi)
        fraction = np.clip(np.minimum(leave, 1.0) - np.maximum(enter, 0.0), 0.0, 1.0)
        inside_point = (u0 >= lo) & (u0 <= hi)
        fraction = np.where(moving, fraction, inside_point.astype(float))
        return e * fraction


def parse_toolpath(text: str, flavour: str = "prusaslicer") -> Toolpath:
    """The extruding XY moves of a PrusaSlicer or CuraEngine G-code, with object, feature, layer and tool."""
    objects, features, tools, zs, heights, starts, ends, es = [], [], [], [], [], [], [], []
    tool_changes: list[tuple[float, int, int]] = []
    errors: list[str] = []
    relative, e, x, y = False, 0.0, 0.0, 0.0
    z = height = 0.0
    current_object: str | None = None
    feature: str | None = None
    tool = 0
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith(";"):
            if line.startswith(";TYPE:"):
                feature = line[len(";TYPE:"):].strip()
            elif flavour == "prusaslicer" and line.startswith(";Z:"):
                z = float(line[3:])
            elif flavour == "prusaslicer" and line.startswith(";HEIGHT:"):
                height = float(line[8:])
            elif flavour == "prusaslicer" and (match := _OBJECT_START.match(line)):
                if current_object is not None:
                    errors.append(f"{match[1]!r} starts inside {current_object!r}")
                current_object = match[1]
            elif flavour == "prusaslicer" and (match := _OBJECT_STOP.match(line)):
                if match[1] != current_object:
                    errors.append(f"stop of {match[1]!r} while in {current_object!r}")
                current_object = None
            elif flavour == "cura" and (match := _CURA_MESH.match(line)):
                current_object = None if match[1] == "NONMESH" else match[1]
            elif flavour == "cura" and line.startswith(";LAYER:"):
                feature = None
            continue
        code = line.split(";", 1)[0].strip().upper()
        if not code:
            continue
        command = code.split()[0]
        if command == "M82":
            relative = False
        elif command == "M83":
            relative = True
        elif command.startswith("T") and command[1:].isdigit():
            tool = int(command[1:])
            tool_changes.append((z, tool, len(es)))
        elif command == "G92":
            words = dict(_WORD.findall(code[len(command):]))
            if "E" in words:
                e = float(words["E"])
        elif command in ("G0", "G1", "G2", "G3"):
            words = dict(_WORD.findall(code[len(command):]))
            nx, ny = float(words.get("X", x)), float(words.get("Y", y))
            if "Z" in words and flavour == "cura":  # Cura moves to the next layer before its ;LAYER: line
                z = float(words["Z"])
            if "E" in words:
                value = float(words["E"])
                delta = value if relative else value - e
                e = e + value if relative else value
                if delta > 0 and ("X" in words or "Y" in words):
                    objects.append(current_object)
                    features.append(feature)
                    tools.append(tool)
                    zs.append(z)
                    heights.append(height)
                    starts.append((x, y))
                    ends.append((nx, ny))
                    es.append(delta)
            x, y = nx, ny
    if flavour == "prusaslicer" and current_object is not None:
        errors.append(f"{current_object!r} is never stopped")
    if flavour == "cura":  # a layer is as high as it is above the one below
        levels = np.unique(zs)
        below = dict(zip(levels.tolist(), np.concatenate([[0.0], levels[:-1]]).tolist()))
        heights = [value - below[value] for value in zs]
    return Toolpath(objects=objects, features=features, tool=np.array(tools, dtype=int), z=np.array(zs),
                    height=np.array(heights), start=np.array(starts, dtype=float).reshape(-1, 2),
                    end=np.array(ends, dtype=float).reshape(-1, 2), e=np.array(es), tool_changes=tool_changes,
                    errors=errors)

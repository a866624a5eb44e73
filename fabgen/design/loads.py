"""The design's load fields: the finger's own weight, its parts' measured masses, where it grasps,
and the actuator that pulls it.

::

    loads:                                   # every finger (each key overridable per finger)
      gravity: none                          # default: weightless, today's results exactly
      # gravity: {direction: -y, magnitude_m_per_s2: 9.81}
      #   direction: x, y or z with a sign (+x, -y, ...), or [x, y, z] (made a unit vector), in
      #   the finger's base frame: x along the straight finger, y toward the side straight
      #   routing curls it, z across the width (the README's figure)
      masses_g: {link-00: 3.1, flexure-01: 0.84}   # measured, per part (link-NN, flexure-NN);
      #   the rest are estimated from the mesh and its print settings
      grasp_samples: [-1]                    # target samples whose grasp force is reported
      #   (0-based; negative counts from the end; default the last)
    fingers:
      - actuation: {max_force_n: 1.5, spool_radius_mm: 10, closing_time_s: 1}
        loads: {gravity: {direction: +z}}    # this finger's own (a key replaces the design's)

One gravity: the MuJoCo files simulate the one ``loads.gravity`` (the hand's
file holds it once, so the fingers' mounts must turn their base frames' gravity
into the same vector: :func:`check_one_gravity`); ``simulation.gravity_m_per_s2``
is gone, and says so.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DesignError
# .fields is imported where it is used: it needs .records, which holds these records

#: the largest gravity the statics take, m/s² (a centrifuge's 100 g)
MAX_GRAVITY_M_PER_S2 = 1000.0
#: the heaviest part, g
MAX_PART_G = 10_000.0
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_AXIS = re.compile(r"^([+-]?)([xyz])$")
_PART = re.compile(r"^(link|flexure)-(\d{2,3})$")
LOADS_FIELDS = ("gravity", "masses_g", "grasp_samples")


@dataclass(frozen=True)
class GravitySpec:
    """Gravity in the finger's base frame: a unit direction and a magnitude (m/s²)."""

    direction: tuple[float, float, float]
    magnitude_m_per_s2: float = 9.81

    @property
    def acceleration_m_per_s2(self) -> tuple[float, float, float]:
        x, y, z = (self.magnitude_m_per_s2 * d for d in self.direction)
        return (x, y, z)


@dataclass(frozen=True)
class LoadsSpec:
    """``loads``: gravity (None: weightless), measured masses by part, grasp samples."""

    gravity: GravitySpec | None = None
    masses_g: tuple[tuple[str, float], ...] = ()  # (part, grams), e.g. ("link-00", 3.1)
    grasp_samples: tuple[int, ...] = (-1,)

    def measured_g(self, part: str) -> float | None:
        return dict(self.masses_g).get(part)


def _direction(raw: Any, where: str) -> tuple[float, float, float]:
    from .fields import number, shown

    if isinstance(raw, str):
        match = _AXIS.match(raw.strip())
        if not match:
            raise DesignError(where, f"must be x, y or z with a sign (+x, -y, ...) or [x, y, z], "
                                     f"got {shown(raw)}")
        sign = -1.0 if match[1] == "-" else 1.0
        x, y, z = (sign * v for v in _AXES[match[2]])
        return (x + 0.0, y + 0.0, z + 0.0)
    if not isinstance(raw, list) or len(raw) != 3:
        raise DesignError(where, f"must be x, y or z with a sign (+x, -y, ...) or a list of 3 "
                                 f"numbers, got {shown(raw)}")
    vector = np.array([number(v, f"{where}[{i}]", -1e6, 1e6) for i, v in enumerate(raw)])
    size = float(np.linalg.norm(vector))
    if not size > 0:
        raise DesignError(where, "must not be [0, 0, 0] (no direction); for no gravity give "
                                 "gravity: none")
    x, y, z = (float(v) / size for v in vector)
    return (x, y, z)


def parse_gravity(raw: Any, where: str) -> GravitySpec | None:
    """``gravity``: ``none`` or ``{direction, magnitude_m_per_s2}``."""
    from .fields import mapping, number, shown

    if raw is None or raw == "none":
        return None
    if not isinstance(raw, dict):
        raise DesignError(where, f"must be none or a mapping of direction and magnitude_m_per_s2, "
                                 f"got {shown(raw)}")
    raw = mapping(raw, where, ("direction", "magnitude_m_per_s2"))
    if "direction" not in raw:
        raise DesignError(f"{where}.direction", "required (x, y or z with a sign, or [x, y, z])")
    magnitude = number(raw.get("magnitude_m_per_s2", 9.81), f"{where}.magnitude_m_per_s2",
                       0.0, MAX_GRAVITY_M_PER_S2, unit=" m/s²")
    if magnitude == 0:
        return None
    return GravitySpec(direction=_direction(raw["direction"], f"{where}.direction"),
                       magnitude_m_per_s2=magnitude)


def _masses(raw: Any, where: str) -> tuple[tuple[str, float], ...]:
    from .fields import number, shown

    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise DesignError(where, f"must be a mapping of part (link-NN, flexure-NN) to grams, "
                                 f"got {shown(raw)}")
    out = []
    for part, grams in raw.items():
        if not isinstance(part, str) or not _PART.match(part):
            raise DesignError(where, f"a part is named link-NN or flexure-NN (its module, e.g. "
                                     f"link-00 for the base), got {shown(part)}")
        out.append((part, number(grams, f"{where}.{part}", 0.0, MAX_PART_G, low_open=True,
                                 unit=" g")))
    return tuple(sorted(out))


def _samples(raw: Any, where: str) -> tuple[int, ...]:
    from .fields import shown

    if not isinstance(raw, list) or not raw:
        raise DesignError(where, f"must be a list of target sample indices, got {shown(raw)}")
    out = []
    for i, value in enumerate(raw):
        if isinstance(value, bool) or not isinstance(value, int) or abs(value) > 10**6:
            raise DesignError(f"{where}[{i}]", f"must be a sample index (0-based, negative from the "
                                               f"end), got {shown(value)}")
        out.append(value)
    return tuple(out)


def parse_loads(raw: Any, where: str, base: LoadsSpec = LoadsSpec()) -> LoadsSpec:
    """``loads`` (every key optional): each key given replaces ``base``'s."""
    from .fields import mapping

    raw = mapping(raw, where, LOADS_FIELDS)
    return LoadsSpec(
        gravity=parse_gravity(raw["gravity"], f"{where}.gravity") if "gravity" in raw else base.gravity,
        masses_g=_masses(raw["masses_g"], f"{where}.masses_g") if "masses_g" in raw else base.masses_g,
        grasp_samples=(_samples(raw["grasp_samples"], f"{where}.grasp_samples")
                       if "grasp_samples" in raw else base.grasp_samples))


def check_loads(loads: LoadsSpec, where: str, modules: int, samples: int) -> None:
    """The parts and samples a finger's loads name exist."""
    for part, _ in loads.masses_g:
        kind, index = _PART.match(part).groups()
        low, top = (0, modules) if kind == "link" else (1, modules)
        if not low <= int(index) <= top:
            raise DesignError(f"{where}.masses_g.{part}", (
                f"the finger has {kind}s {low:02d} to {top:02d}"))
    for i, sample in enumerate(loads.grasp_samples):
        if not -samples <= sample < samples:
            raise DesignError(f"{where}.grasp_samples[{i}]", (
                f"the target has {samples} samples (0 to {samples - 1}, or -{samples} to -1), "
                f"got {sample}"))


def check_one_gravity(fingers, rotations) -> None:
    """Every finger's gravity, turned into the hand's frame by its mount, is one vector (the hand's
    MuJoCo file holds one), or every finger is weightless."""
    vectors = []
    for finger, rotation in zip(fingers, rotations):
        g = finger.loads.gravity
        vectors.append(np.zeros(3) if g is None else rotation @ np.array(g.acceleration_m_per_s2))
    for i, vector in enumerate(vectors[1:], start=1):
        if not np.allclose(vector, vectors[0], atol=1e-9 * max(1.0, float(np.linalg.norm(vector)))):
            first = ", ".join(f"{v:.4g}" for v in vectors[0])
            this = ", ".join(f"{v:.4g}" for v in vector)
            raise DesignError(f"fingers[{i}].loads.gravity", (
                f"held in the hand by its mount, it is [{this}] m/s² in the hand's frame, but "
                f"fingers[0]'s is [{first}]: one hand has one gravity (give each finger the "
                "direction its own base frame sees)"))

"""The design's simulation fields: how the MuJoCo files model the finger, and where each finger sits.

::

    simulation:
      hinges_per_flexure: 8              # N hinges of stiffness N·k model one flexure (default:
                                         # 8, fewer where a long finger would nest too deep)
    fingers:
      - name: sixth
        mount: {pos_mm: [0, 0, 30], rpy_deg: [0, 0, 90]}   # the finger's base frame in the hand

``mount`` places a finger's base frame (the finger frame of the manifest) in
the hand file ``<design>.xml``: ``pos_mm`` its origin, ``rpy_deg`` roll, pitch
and yaw about the hand's fixed x, y and z axes, applied in that order
(``R = Rz(yaw) Ry(pitch) Rx(roll)``, :func:`rpy_rotation`). A finger without a
mount stands beside the previous one along z (:func:`mount_of`). Gravity is
the design's one ``loads.gravity`` (:mod:`.loads`), given in each finger's base
frame: the hand's file holds ``R g``, the same for every finger, and each
finger's own file ``g``, so both files simulate the same thing; off when the
loads have none.

MuJoCo's XML reader (tinyxml2) refuses elements nested 500 deep (measured
with mujoco 4.0.1: 495 nested bodies load, 497 do not), and each flexure
nests ``N + 1`` bodies: :data:`MAX_BODY_DEPTH` bounds
``1 + modules * (N + 1)``. A finger given no ``hinges_per_flexure`` gets
:data:`DEFAULT_HINGES` or as many as fit (:func:`hinges_for`: 3 for 100
modules); one given too many is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DesignError

# .fields is imported where it is used: it needs .records, which holds these records

#: deepest chain of nested bodies a finger may have (MuJoCo reads at most about 495)
MAX_BODY_DEPTH = 490
#: hinges per flexure; far beyond where the error stops mattering (0.0019 rad at 8)
MAX_HINGES = 64
#: largest mount offset, mm
MAX_MOUNT_MM = 10_000.0
#: hinges per flexure when the design does not say
DEFAULT_HINGES = 8
#: gap between fingers placed side by side by default, mm
MOUNT_GAP_MM = 5.0


@dataclass(frozen=True)
class SimulationSpec:
    """How the MJCF files model the fingers (gravity: the design's ``loads.gravity``)."""

    hinges_per_flexure: int | None = None  # None: DEFAULT_HINGES, fewer where too deep (hinges_for)


@dataclass(frozen=True)
class MountSpec:
    """A finger's base frame in the hand: origin (mm) and roll, pitch, yaw about fixed x, y, z (deg)."""

    pos_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _vector(raw: Any, where: str, bound: float, unit: str) -> tuple[float, float, float]:
    from .fields import number, shown

    if not isinstance(raw, list) or len(raw) != 3:
        raise DesignError(where, f"must be a list of 3 numbers (x, y, z), got {shown(raw)}")
    x, y, z = (number(v, f"{where}[{i}]", -bound, bound, unit=unit) for i, v in enumerate(raw))
    return (x, y, z)


def parse_simulation(raw: Any) -> SimulationSpec:
    """The ``simulation`` mapping (every key optional)."""
    from .fields import count, mapping

    if isinstance(raw, dict) and "gravity_m_per_s2" in raw:
        raise DesignError("simulation.gravity_m_per_s2", (
            "moved to loads.gravity (a direction in the finger's base frame and a magnitude, "
            "e.g. loads: {gravity: {direction: -y}}), which the statics and the MuJoCo files share"))
    raw = mapping(raw, "simulation", ("hinges_per_flexure",))
    hinges = raw.get("hinges_per_flexure")
    if hinges is not None:
        hinges = count(hinges, "simulation.hinges_per_flexure", 1, MAX_HINGES, "hinges")
    return SimulationSpec(hinges_per_flexure=hinges)


def parse_mount(raw: Any, where: str) -> MountSpec | None:
    """A finger's ``mount`` (``None`` when not given: :func:`mount_of` places it)."""
    from .fields import mapping

    if raw is None:
        return None
    raw = mapping(raw, where, ("pos_mm", "rpy_deg"))
    pos = _vector(raw["pos_mm"], f"{where}.pos_mm", MAX_MOUNT_MM, " mm") if "pos_mm" in raw \
        else MountSpec().pos_mm
    rpy = _vector(raw["rpy_deg"], f"{where}.rpy_deg", 360.0, " deg") if "rpy_deg" in raw \
        else MountSpec().rpy_deg
    return MountSpec(pos_mm=pos, rpy_deg=rpy)


def hinges_for(modules: int, simulation: SimulationSpec) -> int:
    """Hinges per flexure of a finger of ``modules``: the design's, or 8 or as many as nest."""
    if simulation.hinges_per_flexure is not None:
        return simulation.hinges_per_flexure
    return max(1, min(DEFAULT_HINGES, (MAX_BODY_DEPTH - 1) // modules - 1))


def check_nesting(fingers, simulation: SimulationSpec) -> None:
    """Refuse hinges a finger's MJCF body chain could not nest (:data:`MAX_BODY_DEPTH`)."""
    if simulation.hinges_per_flexure is None:
        return
    for finger in fingers:
        depth = 1 + finger.n_joints * (simulation.hinges_per_flexure + 1)
        if depth > MAX_BODY_DEPTH:
            raise DesignError("simulation.hinges_per_flexure", (
                f"{finger.name} has {finger.n_joints} modules: with {simulation.hinges_per_flexure} "
                f"hinges per flexure its MuJoCo file nests {depth} bodies, more than the "
                f"{MAX_BODY_DEPTH} MuJoCo's XML reader takes"))


def rpy_rotation(rpy_deg) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``: roll, pitch, yaw about the fixed x, y, z axes."""
    r, p, y = np.radians(np.asarray(rpy_deg, dtype=float))
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def mount_of(fingers, index: int) -> MountSpec:
    """Finger ``index``'s mount: its own, or beside the previous finger along the hand's +z, unrotated.

    A default-mounted finger's base sits ``MOUNT_GAP_MM`` beyond the previous
    finger's widest link (half of each width on either side of the gap).
    """
    finger = fingers[index]
    if finger.mount is not None:
        return finger.mount
    if index == 0:
        return MountSpec()
    previous = mount_of(fingers, index - 1)
    step = (_width_mm(fingers[index - 1]) + _width_mm(finger)) / 2 + MOUNT_GAP_MM
    x, y, z = previous.pos_mm
    return MountSpec(pos_mm=(x, y, z + step))


def _width_mm(finger) -> float:
    return max([finger.base_link.width_mm] + [m.link.width_mm for m in finger.modules])

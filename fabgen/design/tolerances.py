"""The design fields of the printed finger: tendon friction, the target's tolerance, fabrication tolerances.

- ``module.tendon.friction: {mu: 0.15}`` (any module level, like every module field;
  the same along a finger): the capstan coefficient of :mod:`fabgen.mechanics.friction`.
  Without it ``mu = 0``, the frictionless finger.
- ``fingers[].target.tolerance_mm``: the printed finger's RMS fingertip error above
  which ``fabgen build`` fails (exit 1) and writes nothing.
- ``tolerances:`` (top level): the fabrication errors ``fabgen tolerance`` samples,
  each with a default the README states and sources
  (:class:`~fabgen.design.records.ToleranceSpec`).
"""

from __future__ import annotations

from typing import Any

from ..errors import DesignError
from .fields import count, mapping, number, shown
from .records import LIMITS, FrictionSpec, ModuleSpec, ToleranceSpec

TOLERANCE_FIELDS = ("infill_sd_pct", "thickness_sd_mm", "joint_play_rad", "mu_range", "samples",
                    "seed")


def split_friction(raw_tendon: Any, base: FrictionSpec, where: str) -> tuple[Any, FrictionSpec]:
    """``module.tendon`` without its ``friction`` entry, and the friction it gives."""
    if not isinstance(raw_tendon, dict) or "friction" not in raw_tendon:
        return raw_tendon, base
    rest = {key: value for key, value in raw_tendon.items() if key != "friction"}
    raw = mapping(raw_tendon["friction"], f"{where}.friction", ("mu",))
    if "mu" not in raw:
        return rest, base
    return rest, FrictionSpec(mu=number(raw["mu"], f"{where}.friction.mu", 0.0, LIMITS.friction_mu))


def check_same_friction(modules: tuple[ModuleSpec, ...], where: str) -> None:
    """One tendon, one coefficient: every module of a finger has the same ``mu``."""
    for i, m in enumerate(modules[1:], start=1):
        if m.friction != modules[0].friction:
            raise DesignError(f"{where}.modules[{i}].tendon.friction.mu", (
                f"must be the same in every module of a finger (one tendon), got {m.friction.mu:g} "
                f"after {modules[0].friction.mu:g}"))


def target_tolerance(raw_target: dict, where: str) -> float | None:
    """``target.tolerance_mm``, or None."""
    if "tolerance_mm" not in raw_target:
        return None
    return number(raw_target["tolerance_mm"], f"{where}.tolerance_mm", *LIMITS.length_mm, unit=" mm")


def _mu_range(raw: Any, where: str) -> tuple[float, float]:
    if not isinstance(raw, list) or len(raw) != 2:
        raise DesignError(where, f"must be a list [low, high] of two coefficients, got {shown(raw)}")
    low = number(raw[0], f"{where}[0]", 0.0, LIMITS.friction_mu)
    high = number(raw[1], f"{where}[1]", 0.0, LIMITS.friction_mu)
    if high < low:
        raise DesignError(where, f"must be [low, high] with low <= high, got [{low:g}, {high:g}]")
    return low, high


def _seed(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**63:
        raise DesignError(where, f"must be a whole number from 0 to 2**63 - 1, got {shown(value)}")
    return value


def parse_tolerances(raw: Any, where: str = "tolerances") -> ToleranceSpec:
    """The ``tolerances:`` mapping; every field optional (defaults: :class:`ToleranceSpec`)."""
    raw = mapping(raw, where, TOLERANCE_FIELDS)
    base = ToleranceSpec()
    play = raw.get("joint_play_rad", "geometry")
    if play != "geometry":
        play = number(play, f"{where}.joint_play_rad", 0.0, 0.5, unit=" rad")
    return ToleranceSpec(
        infill_sd_pct=number(raw.get("infill_sd_pct", base.infill_sd_pct), f"{where}.infill_sd_pct",
                             0.0, 50.0),
        thickness_sd_mm=number(raw.get("thickness_sd_mm", base.thickness_sd_mm),
                               f"{where}.thickness_sd_mm", 0.0, 1.0, unit=" mm"),
        joint_play_rad=None if play == "geometry" else play,
        mu_range=_mu_range(raw["mu_range"], f"{where}.mu_range") if "mu_range" in raw else base.mu_range,
        samples=count(raw.get("samples", base.samples), f"{where}.samples", 1,
                      LIMITS.tolerance_samples, "samples"),
        seed=_seed(raw.get("seed", base.seed), f"{where}.seed"),
    )

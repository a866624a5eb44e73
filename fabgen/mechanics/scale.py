"""Absolute scale of the stiffness vector, Remark 1.

The trajectory fixes only the *ratios* of the joint stiffnesses: scaling the
tendon force by ``alpha`` and the stiffness by ``alpha`` gives the same motion
(``k q = f J(q)`` is homogeneous in ``(k, f)``). The material's range admits a
window of scale factors (:func:`material_window`); the scale is then fixed
either by the actuator's force (``fixed-force``) or by the material
(``fit-material``: the stiffest joint at the top of the material's range, as
the paper does), :meth:`ScaleWindow.scaling`.

With the finger's weight the motion is no longer homogeneous: the weight's
share of the stiffness (``offset``, :mod:`.stiffness`) does not scale, and the
stiffness at a factor ``alpha`` is ``alpha k + offset``; the window is the
factors that keep that inside the material's range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..enums import ScaleMode
from ..errors import SolveError


@dataclass(frozen=True)
class Scaling:
    """Result of Remark 1: ``stiffness = factor * relative stiffness``, ``force = factor * force``."""

    factor: float
    stiffness_nmm_per_rad: np.ndarray
    max_force_n: float  # tendon force at the last, fullest sample


def _inward(low: float, high: float, significant: int = 4) -> tuple[str, str] | None:
    """``low`` rounded up and ``high`` rounded down to ``significant`` digits, as text.

    None when the window is narrower than that: rounded inward, nothing (or one point) is left.
    """
    def digits(value: float) -> float:
        return 10.0 ** (math.floor(math.log10(abs(value))) - significant + 1)

    lo, hi = math.ceil(low / digits(low)) * digits(low), math.floor(high / digits(high)) * digits(high)
    if lo >= hi:
        return None
    return f"{lo:.{significant}g}", f"{hi:.{significant}g}"


def _force_window_text(low_n: float, high_n: float, span: float) -> str:
    """Which forces fit, with as many digits as the window needs (up to 8); "no force fits" beyond."""
    for significant in (4, 6, 8):
        window = _inward(low_n, high_n, significant)
        if window is not None:
            return f"a force between {window[0]} and {window[1]} N fits"
    return (f"no force fits: the stiffness ratios span {span:.6g}x, all the material covers, which "
            f"leaves only {low_n:.8g} N (use scale: fit-material)")


def _joint_list(indices) -> str:
    return ", ".join(str(int(i) + 1) for i in indices)


@dataclass(frozen=True, eq=False)
class ScaleWindow:
    """The scale factors that keep every joint of a relative stiffness vector in its range."""

    relative_nmm_per_rad: np.ndarray
    reference_max_force_n: float  # the force the relative vector was designed for
    lowest: np.ndarray  # per joint: the smallest admissible factor, (k_min - offset) / k
    highest: np.ndarray  # per joint: the largest, (k_max - offset) / k
    offset_nmm_per_rad: np.ndarray | None = None  # the weight's share, which does not scale

    @property
    def factor_range(self) -> tuple[float, float]:
        return float(self.lowest.max()), float(self.highest.min())

    def scaled(self, factor: float) -> Scaling:
        stiffness = factor * self.relative_nmm_per_rad
        if self.offset_nmm_per_rad is not None:
            stiffness = stiffness + self.offset_nmm_per_rad
        return Scaling(factor=factor, stiffness_nmm_per_rad=stiffness,
                       max_force_n=factor * self.reference_max_force_n)

    def scaling(self, mode: ScaleMode | str, max_force_n: float | None = None) -> Scaling:
        """The scale ``mode`` picks (Remark 1).

        ``fit-material`` takes the largest factor of the window (with one range
        for all joints: the stiffest joint at the top, as in the paper);
        ``fixed-force`` the factor that makes the last sample's force
        ``max_force_n``, and raises :class:`SolveError` naming the joints it
        would put outside their range, and the forces that would fit.
        """
        factor_lo, factor_hi = self.factor_range
        if ScaleMode(mode) is ScaleMode.FIT_MATERIAL:
            return self.scaled(factor_hi)
        if max_force_n is None:
            raise SolveError("", "required with scale: fixed-force")
        factor = max_force_n / self.reference_max_force_n
        low = np.flatnonzero(factor < self.lowest * (1 - 1e-12))
        high = np.flatnonzero(factor > self.highest * (1 + 1e-12))
        if low.size or high.size:
            where = "; ".join(p for p in (
                f"joints {_joint_list(low)} below" if low.size else "",
                f"joints {_joint_list(high)} above" if high.size else "") if p)
            span = float(np.max(self.relative_nmm_per_rad) / np.min(self.relative_nmm_per_rad))
            fits = _force_window_text(factor_lo * self.reference_max_force_n,
                                      factor_hi * self.reference_max_force_n, span)
            raise SolveError("", f"{where} the material range at {max_force_n:g} N; {fits}")
        return self.scaled(factor)


def material_window(
    relative_nmm_per_rad: np.ndarray,
    reference_max_force_n: float,
    min_nmm_per_rad,
    max_nmm_per_rad,
    offset_nmm_per_rad=None,
) -> ScaleWindow:
    """The window of scale factors for a stiffness vector designed at ``reference_max_force_n``.

    ``min_nmm_per_rad`` and ``max_nmm_per_rad`` are the material's range, per
    joint or one for all; ``offset_nmm_per_rad`` the weight's share, which does not
    scale (None: a weightless finger). Raises :class:`SolveError` when no factor keeps
    every joint in range: the ratios span more than the material does.
    """
    k = np.asarray(relative_nmm_per_rad, dtype=float)
    k_lo = np.broadcast_to(np.asarray(min_nmm_per_rad, dtype=float), k.shape)
    k_hi = np.broadcast_to(np.asarray(max_nmm_per_rad, dtype=float), k.shape)
    if offset_nmm_per_rad is not None:
        return _weighted_window(k, float(reference_max_force_n), k_lo, k_hi,
                                np.asarray(offset_nmm_per_rad, dtype=float))
    window = ScaleWindow(relative_nmm_per_rad=k, reference_max_force_n=float(reference_max_force_n),
                         lowest=k_lo / k, highest=k_hi / k)
    factor_lo, factor_hi = window.factor_range
    if factor_lo > factor_hi * (1 + 1e-12):
        weak, stiff = int(np.argmax(window.lowest)), int(np.argmin(window.highest))
        raise SolveError("", (
            f"stiffness ratios span {k[stiff] / k[weak]:.3g}x (joint {weak + 1} to joint "
            f"{stiff + 1}) but the material covers only {k_hi[stiff] / k_lo[weak]:.3g}x "
            f"({k_lo[weak]:.4g} to {k_hi[stiff]:.4g} N·mm/rad)"))
    return window



def _weighted_window(k, reference_max_force_n, k_lo, k_hi, offset) -> ScaleWindow:
    """:func:`material_window` of a finger with weight: ``alpha k + offset`` in the range."""
    window = ScaleWindow(relative_nmm_per_rad=k, reference_max_force_n=reference_max_force_n,
                         lowest=(k_lo - offset) / k, highest=(k_hi - offset) / k,
                         offset_nmm_per_rad=offset)
    factor_lo, factor_hi = window.factor_range
    if factor_hi <= 0 or factor_lo > factor_hi * (1 + 1e-12):
        weak, stiff = int(np.argmax(window.lowest)), int(np.argmin(window.highest))
        raise SolveError("", (
            f"with the finger's weight no tendon force keeps every joint inside the material's "
            f"range: joint {weak + 1} needs a factor of at least {window.lowest[weak]:.3g}, joint "
            f"{stiff + 1} allows at most {window.highest[stiff]:.3g} (the weight's share of their "
            f"stiffness, dQ/dq = {offset[weak]:.3g} and {offset[stiff]:.3g} N·mm/rad, does not "
            "scale with the tendon force)"))
    return window

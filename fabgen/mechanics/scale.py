"""Absolute scale of the stiffness vector, Remark 1.

The trajectory fixes only the *ratios* of the joint stiffnesses: scaling the
tendon force by ``alpha`` and the stiffness by ``alpha`` gives the same motion
(``k q = f J(q)`` is homogeneous in ``(k, f)``). The scale is fixed either by
the actuator's force (``fixed-force``) or by the material (``fit-material``:
the stiffest joint at the top of the material's range, as the paper does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import SolveError

ScaleMode = Literal["fit-material", "fixed-force"]


@dataclass(frozen=True)
class Scaling:
    """Result of Remark 1: ``stiffness = factor * relative stiffness``, ``force = factor * force``."""

    factor: float
    stiffness_nmm_per_rad: np.ndarray
    max_force_n: float  # tendon force at the last, fullest sample


def _inward(low: float, high: float) -> tuple[str, str]:
    """``low`` rounded up and ``high`` rounded down to 4 significant digits, as text."""
    def digits(value: float) -> float:
        return 10.0 ** (math.floor(math.log10(abs(value))) - 3)

    lo, hi = math.ceil(low / digits(low)) * digits(low), math.floor(high / digits(high)) * digits(high)
    return f"{lo:.4g}", f"{hi:.4g}"


def _joint_list(indices) -> str:
    return ", ".join(str(int(i) + 1) for i in indices)


def scale_stiffness(
    relative_nmm_per_rad: np.ndarray,
    reference_max_force_n: float,
    min_nmm_per_rad,
    max_nmm_per_rad,
    mode: ScaleMode,
    max_force_n: float | None = None,
) -> Scaling:
    """Scale a stiffness vector designed for ``reference_max_force_n`` (Remark 1).

    ``min_nmm_per_rad`` and ``max_nmm_per_rad`` are the material's range, per
    joint or one for all. ``fixed-force`` scales the vector to ``max_force_n``;
    ``fit-material`` takes the largest scale that keeps every joint at or below
    its top (with one range: the stiffest joint at the top, as in the paper).
    A joint outside its range raises :class:`SolveError` naming the joints.
    """
    k = np.asarray(relative_nmm_per_rad, dtype=float)
    k_lo = np.broadcast_to(np.asarray(min_nmm_per_rad, dtype=float), k.shape)
    k_hi = np.broadcast_to(np.asarray(max_nmm_per_rad, dtype=float), k.shape)
    lowest, highest = k_lo / k, k_hi / k  # admissible scale factors per joint
    factor_lo, factor_hi = float(lowest.max()), float(highest.min())
    if factor_lo > factor_hi * (1 + 1e-12):
        weak, stiff = int(np.argmax(lowest)), int(np.argmin(highest))
        raise SolveError("", (
            f"stiffness ratios span {k[stiff] / k[weak]:.3g}x (joint {weak + 1} to joint "
            f"{stiff + 1}) but the material covers only {k_hi[stiff] / k_lo[weak]:.3g}x "
            f"({k_lo[weak]:.4g} to {k_hi[stiff]:.4g} N·mm/rad)"))
    if mode == "fit-material":
        factor = factor_hi
    else:
        if max_force_n is None:
            raise SolveError("actuation.max_force_n", "required with scale: fixed-force")
        factor = max_force_n / reference_max_force_n
        low = np.flatnonzero(factor < lowest * (1 - 1e-12))
        high = np.flatnonzero(factor > highest * (1 + 1e-12))
        if low.size or high.size:
            where = "; ".join(p for p in (
                f"joints {_joint_list(low)} below" if low.size else "",
                f"joints {_joint_list(high)} above" if high.size else "") if p)
            low_n, high_n = _inward(factor_lo * reference_max_force_n,
                                    factor_hi * reference_max_force_n)
            raise SolveError("actuation.max_force_n", (
                f"{where} the material range at {max_force_n:g} N; a force between "
                f"{low_n} and {high_n} N fits"))
    return Scaling(factor=factor, stiffness_nmm_per_rad=factor * k,
                   max_force_n=factor * reference_max_force_n)

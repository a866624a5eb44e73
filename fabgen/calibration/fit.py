"""``fabgen calibrate fit``: the coupons' readings to a material table (k per infill level).

Per coupon, :func:`~fabgen.mechanics.coupon_fit.fit_coupon` fits ``k`` and an
angle offset to every reading (loading and unloading together, which cancels
most of the creep), with the coupon's own loads from its manifest (lever, tab,
free length). It then fits loading and unloading apart, at that offset, and
measures the hysteresis: the mean angle by which unloading exceeds loading at
the same mass. Per infill level: the mean ``k`` over the coupons, their sample
standard deviation (the fit's own standard error when there is one coupon),
``n`` and the pooled R² of the angles.

The table is checked before anything is written: two levels or more, ``k``
rising strictly with infill (the infill mapping inverts it). Compared with
Table I rescaled by eq. (13) to the coupons' flexure, a level more than
:data:`TABLE_I_FACTOR` x off is warned about.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import FieldError
from ..manifest.coupons import CouponManifest, StiffnessCoupon
from ..materials import FlexureGeometry, builtin_table, scale_to_geometry, stiffness_at
from ..mechanics.coupon_fit import CouponFit, fit_coupon
from .coupons import loading_of
from .measurements import Readings
from .sheet import HOLD_S

METHOD = "coupon-elastica"
"""The ``method`` column: k from the large-angle coupon model, mean over the coupons of a level."""
METHOD_SINGLE = "coupon-elastica-1"
"""One coupon at that level: ``k_sd`` is the fit's own standard error."""
TABLE_I_FACTOR = 2.0
R2_WARNING = 0.98
OFFSET_WARNING_DEG = 5.0


@dataclass(frozen=True)
class CouponResult:
    """One coupon's fit."""

    coupon: StiffnessCoupon
    rows: tuple[int, ...]
    fit: CouponFit
    loading_nmm_per_rad: float  # NaN without loading readings
    unloading_nmm_per_rad: float
    hysteresis_deg: float  # mean (unloading - loading) angle at the masses read both ways; NaN if none
    span_deg: float  # largest minus smallest angle read
    spread_rad2: float  # sum of the squared deviations of its angles from their mean (R²'s denominator)


@dataclass(frozen=True)
class LevelResult:
    infill_pct: float
    stiffness_nmm_per_rad: float
    k_sd_nmm_per_rad: float
    n: int
    method: str
    r2: float
    hysteresis_deg: float
    table1_nmm_per_rad: float  # Table I rescaled by eq. (13) to the coupons' flexure

    @property
    def ratio_to_table1(self) -> float:
        return self.stiffness_nmm_per_rad / self.table1_nmm_per_rad


@dataclass(frozen=True)
class Calibration:
    geometry: FlexureGeometry
    coupons: tuple[CouponResult, ...]
    levels: tuple[LevelResult, ...]
    warnings: tuple[str, ...]


def _directional(coupon, mass, arm, across, angle, loading: np.ndarray, offset: float) -> tuple[float, float]:
    out = []
    for chosen in (loading, ~loading):
        has_mass = chosen & (mass > 0)
        out.append(fit_coupon(coupon, mass[chosen], arm[chosen], angle[chosen], offset_rad=offset,
                              across_mm=across[chosen]).stiffness_nmm_per_rad if has_mass.any() else math.nan)
    return out[0], out[1]


def _hysteresis_deg(mass: np.ndarray, angle_deg: np.ndarray, loading: np.ndarray) -> float:
    both = sorted(set(mass[loading]) & set(mass[~loading]))
    if not both:
        return math.nan
    gaps = [angle_deg[~loading & (mass == m)].mean() - angle_deg[loading & (mass == m)].mean() for m in both]
    return float(np.mean(gaps))


def fit_one(coupon: StiffnessCoupon, readings: Readings) -> CouponResult:
    """The fits of one coupon's readings."""
    chosen = readings.of(coupon.id)
    mass, arm = readings.mass_g[chosen], readings.arm_mm[chosen]
    angle_deg, loading = readings.angle_deg[chosen], readings.loading[chosen]
    weighed = readings.lever_mass_g[chosen]
    model = loading_of(coupon, float(weighed[np.isfinite(weighed)][0]) if np.isfinite(weighed).any() else None)
    across = np.array([coupon.across_mm(a) for a in arm])
    try:
        both = fit_coupon(model, mass, arm, np.radians(angle_deg), across_mm=across)
        load, unload = _directional(model, mass, arm, across, np.radians(angle_deg), loading, both.offset_rad)
    except ValueError as error:
        raise FieldError(f"{readings.source} row {int(readings.rows[chosen[0]])}, column angle_deg",
                         f"coupon {coupon.id}: {error}") from None
    return CouponResult(coupon=coupon, rows=tuple(int(r) for r in readings.rows[chosen]), fit=both,
                        loading_nmm_per_rad=load, unloading_nmm_per_rad=unload,
                        hysteresis_deg=_hysteresis_deg(mass, angle_deg, loading),
                        span_deg=float(np.ptp(angle_deg)),
                        spread_rad2=float(np.sum((np.radians(angle_deg) - np.radians(angle_deg).mean()) ** 2)))


def _level(infill: float, results: list[CouponResult], table1) -> LevelResult:
    k = np.array([r.fit.stiffness_nmm_per_rad for r in results])
    residual = np.concatenate([r.fit.residual_rad for r in results])
    spread = sum(r.spread_rad2 for r in results)
    ss = float(residual @ residual)
    hysteresis = [r.hysteresis_deg for r in results if not math.isnan(r.hysteresis_deg)]
    single = len(results) == 1
    return LevelResult(
        infill_pct=infill, stiffness_nmm_per_rad=float(k.mean()),
        k_sd_nmm_per_rad=float(results[0].fit.stiffness_se_nmm_per_rad if single else k.std(ddof=1)),
        n=len(results), method=METHOD_SINGLE if single else METHOD,
        r2=1.0 - ss / spread if spread > 0 else math.nan,
        hysteresis_deg=float(np.mean(hysteresis)) if hysteresis else math.nan,
        table1_nmm_per_rad=float(stiffness_at(table1, infill, "pchip")))


def _checked(levels: list[LevelResult], source: str) -> None:
    unknown = [lv for lv in levels if math.isnan(lv.k_sd_nmm_per_rad)]
    if unknown:
        raise FieldError(source, f"the one coupon at {unknown[0].infill_pct:g} % has two readings, which fit "
                                 "k exactly and leave no spread to state as k_sd: read more masses, or more "
                                 "coupons of that level")
    if len(levels) < 2:
        raise FieldError(source, f"the readings cover {len(levels)} infill level(s); a table needs two or more")
    for low, high in zip(levels, levels[1:]):
        if not high.stiffness_nmm_per_rad > low.stiffness_nmm_per_rad:
            raise FieldError(source, (
                f"k at {high.infill_pct:g} % ({high.stiffness_nmm_per_rad:.3g} ± {high.k_sd_nmm_per_rad:.2g} "
                f"N·mm/rad) is not above k at {low.infill_pct:g} % ({low.stiffness_nmm_per_rad:.3g} ± "
                f"{low.k_sd_nmm_per_rad:.2g}): a table must rise with infill; measure more coupons "
                "or leave one of the two levels out"))


def _warnings(coupons: list[CouponResult], levels: list[LevelResult], readings: Readings) -> list[str]:
    out = []
    off = [f"{lv.infill_pct:g} % ({lv.ratio_to_table1:.2f}x)" for lv in levels
           if not 1 / TABLE_I_FACTOR <= lv.ratio_to_table1 <= TABLE_I_FACTOR]
    if off:
        out.append(f"your printer's k differs from Table I (rescaled by eq. 13 to the coupons' flexure) by "
                   f"more than {TABLE_I_FACTOR:g}x at {', '.join(off)}: use this table, not Table I")
    short = int(np.count_nonzero(readings.hold_s < HOLD_S[0]))
    if short:
        out.append(f"{short} reading(s) held less than {HOLD_S[0]} s: TPU creeps, so their angles are low "
                   f"when loading and high when unloading; wait {HOLD_S[0]}-{HOLD_S[1]} s")
    for r in coupons:
        if r.fit.r2 < R2_WARNING:
            out.append(f"coupon {r.coupon.id}: the model explains only R² = {r.fit.r2:.3f} of its angles; "
                       "check its clamping, its tabs and its readings")
        if abs(math.degrees(r.fit.offset_rad)) > OFFSET_WARNING_DEG:
            out.append(f"coupon {r.coupon.id}: the angles are offset by {math.degrees(r.fit.offset_rad):.1f} "
                       "degrees (a marker stuck askew, or a tab rocking in its pocket)")
    return out


def calibrate(readings: Readings, manifest: CouponManifest) -> Calibration:
    """Fit every coupon read, then every infill level; checked as a table."""
    first = manifest.stiffness[0].flexure
    geometry = FlexureGeometry(first.length_mm, first.thickness_mm, first.width_mm)
    table1 = scale_to_geometry(builtin_table("tpu-table1"), geometry)
    coupons = [fit_one(c, readings) for c in manifest.stiffness if readings.of(c.id).size]
    levels = []
    for infill in sorted({r.coupon.infill_pct for r in coupons}):
        levels.append(_level(infill, [r for r in coupons if r.coupon.infill_pct == infill], table1))
    _checked(levels, readings.source)
    return Calibration(geometry=geometry, coupons=tuple(coupons), levels=tuple(levels),
                       warnings=tuple(_warnings(coupons, levels, readings)))

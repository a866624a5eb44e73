"""``fabgen calibrate friction``: the tendon's friction coefficient by the capstan method (ASTM D3108).

A tendon that slides over a wrap of total angle ``theta`` needs ``T2 = T1
exp(mu theta)`` to lift ``T1`` (the capstan, or Euler-Eytelwein, equation). Per
element of the friction block (drum, straight channel, switched channel),
``ln(T2 / T1) = mu theta`` is fitted through the origin over its readings by
least squares: ``mu = sum(theta y) / sum(theta^2)``, with its standard error.
``theta`` is the wrap the user set up outside the element plus the element's
own turning from the coupon manifest (the switched channel's bends).
``T2 / T1`` is ``pull_g / mass_g``: grams-force on both sides, so g cancels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import FieldError
from ..export.calibration_table import export_csv
from ..manifest.coupons import CouponManifest
from .measurements import FrictionReadings

COLUMNS = ("channel", "mu", "mu_se", "n", "r2", "turning_deg")


@dataclass(frozen=True)
class FrictionResult:
    channel: str
    mu: float
    mu_se: float  # NaN with one reading
    n: int
    r2: float  # of ln(T2/T1) through the origin; NaN when every reading has the same ratio
    turning_deg: float


def fit_friction(readings: FrictionReadings, manifest: CouponManifest) -> tuple[FrictionResult, ...]:
    """mu per element read (in the manifest's order)."""
    out = []
    for element in manifest.friction.elements:
        chosen = np.flatnonzero(np.array([c == element.channel for c in readings.channel]))
        if not chosen.size:
            continue
        theta = np.radians(readings.wrap_deg[chosen] + element.turning_deg)
        y = np.log(readings.pull_g[chosen] / readings.mass_g[chosen])
        first = int(readings.rows[chosen[0]])
        if chosen.size < 2:
            raise FieldError(f"{readings.source} row {first}, column channel",
                             f"{element.channel} has a single reading; mu needs two or more")
        if not np.any(theta > 0):
            raise FieldError(f"{readings.source} row {first}, column wrap_deg",
                             f"every {element.channel} reading has no wrap: mu needs a wrap above 0")
        mu = float(theta @ y / (theta @ theta))
        residual = y - mu * theta
        spread = float(np.sum((y - y.mean()) ** 2))
        out.append(FrictionResult(
            channel=element.channel, mu=mu,
            mu_se=float(math.sqrt(residual @ residual / (chosen.size - 1) / (theta @ theta))),
            n=int(chosen.size), r2=1.0 - float(residual @ residual) / spread if spread > 0 else math.nan,
            turning_deg=element.turning_deg))
    return tuple(out)


def friction_warnings(results: tuple[FrictionResult, ...]) -> tuple[str, ...]:
    return tuple(f"{r.channel}: mu = {r.mu:.3f} is below 0: the pull was read while the mass came down, or "
                 "the scale reads low" for r in results if r.mu < 0)


def friction_bytes(results: tuple[FrictionResult, ...], manifest: CouponManifest, source_sha256: str) -> bytes:
    """The coefficients as CSV, with the design field that takes them."""
    f = manifest.friction
    rows = [(r.channel, r.mu, None if math.isnan(r.mu_se) else r.mu_se, r.n,
             None if math.isnan(r.r2) else r.r2, r.turning_deg) for r in results]
    channel = next((r for r in results if r.channel == "straight"), results[0] if results else None)
    hint = (f"design field: module.tendon.friction: {{mu: {channel.mu:.3g}}} (the {channel.channel} "
            "channel's)" if channel else "")
    return export_csv(COLUMNS, rows, (
        "fabgen capstan friction: mu = ln(pull / mass) / wrap, fitted through the origin per element",
        f"tendon {f.tendon_diameter_mm:g} mm in {f.channel_diameter_mm:g} mm channels; "
        f"readings sha256 {source_sha256}", hint))

"""Tolerance analysis: the printed finger under the fabrication errors a user would name.

Monte Carlo over ``N`` sampled fingers, every one at the printed finger's tendon
forces on the flexing branch, vectorised over samples, forces and joints
(:func:`.statics.equilibrium` on a batch). Each sample draws, independently per
flexure unless said otherwise:

- **infill error**: the slicer's achieved infill against the request, normal with
  sd ``infill_sd_pct`` percentage points (clipped to the table); the stiffness is the
  table's at the achieved infill;
- **flexure thickness error**: normal, sd ``thickness_sd_mm``; the stiffness scales
  as ``t^3`` (eq. 13);
- **joint play**: each of a flexure's two tabs sits anywhere in its pocket's play,
  uniform in ``+-play`` (:func:`fabgen.geometry.shapes.pocket_play_rad`); a rigid
  rotation of the links about the tab's end, so kinematics only;
- **friction**: ``mu`` uniform over ``mu_range``, one per finger (one tendon);
- **the table's own scatter**, when the table gives one per row: normal, relative,
  the row's scatter interpolated at the infill.

The nominal finger is the printed one (its own ``mu``). The all-sources run gives,
per target sample, the fingertip's mean and covariance and so its 95 % ellipse
(semi-axes ``sqrt(chi2_2(0.95) lambda)``, ``chi2_2(0.95) = -2 ln 0.05``); one run per
source alone, with the same draws (common random numbers), gives the RMS distance
from the nominal fingertip that source causes: the sensitivity ranking. A sample
whose finger would leave the statics' range at some force is left out and counted.
Deterministic for a given seed; the samples are drawn in one fixed order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..enums import Branch
from .chain import Chain, arc_chord_mm
from .statics import equilibrium

#: chi-squared quantile of two degrees of freedom at 95 %: -2 ln(0.05)
CHI2_2_95 = float(-2.0 * np.log(0.05))
#: sampled fingers per batch of the statics (bounds memory: batch × forces × joints arrays)
CHUNK = 2000
SOURCES = ("infill", "thickness", "joint play", "friction", "table scatter")


@dataclass(frozen=True)
class Tolerances:
    """What is sampled: standard deviations, the play per pocket and the friction range."""

    infill_sd_pct: float
    thickness_sd_mm: float
    play_rad: np.ndarray  # (n,) per pocket, +- (uniform)
    mu_range: tuple[float, float]


@dataclass(frozen=True, eq=False)
class PrintedFinger:
    """The nominal printed finger, and how its stiffness follows infill and thickness."""

    chain: Chain
    sides: np.ndarray  # (n,)
    infill_pct: np.ndarray  # (n,) as printed
    infill_range_pct: tuple[np.ndarray, np.ndarray]  # per joint, the table's (low, high)
    thickness_mm: np.ndarray  # (n,)
    force_n: np.ndarray  # (S,) the printed finger's tendon force per target sample
    stiffness_at: Callable[[np.ndarray], np.ndarray]  # infill (..., n) -> stiffness (..., n)
    scatter_at: Callable[[np.ndarray], np.ndarray] | None = None  # relative sd of the table


@dataclass(frozen=True)
class SourceSpread:
    name: str
    rms_spread_mm: float  # RMS over samples and forces of |tip - nominal tip|
    share: float  # of the sum of the squared spreads


@dataclass(frozen=True, eq=False)
class ToleranceResult:
    """The sampled fingertips (all sources), their 95 % ellipses, and the ranking of sources."""

    nominal_mm: np.ndarray  # (S, 2)
    tips_mm: np.ndarray  # (N', S, 2): the samples inside the statics' range
    centre_mm: np.ndarray  # (S, 2) mean
    semi_axes_mm: np.ndarray  # (S, 2) major, minor of the 95 % ellipse
    angle_rad: np.ndarray  # (S,) of the major axis from x
    rms_spread_mm: float
    outside_range: int
    sources: tuple[SourceSpread, ...]  # largest first
    samples: int
    seed: int


def tip_with_play_mm(chain: Chain, angle_rad: np.ndarray, play_in: np.ndarray,
                     play_out: np.ndarray) -> np.ndarray:
    """Fingertips (..., S, 2) at joint angles (..., S, n) with each flexure's tabs rotated by
    ``play_in`` (in the proximal link's pocket, about the arc's start) and ``play_out`` (in the
    distal link's, about its end), (..., n) each."""
    q = np.asarray(angle_rad, dtype=float)
    play_in, play_out = play_in[..., None, :], play_out[..., None, :]
    after = np.cumsum(q + play_in + play_out, axis=-1)  # heading after module i
    before_arc = after - q - play_out  # heading at the arc's start (its proximal play included)
    dx, dy = arc_chord_mm(q, chain.flexure_length_mm)
    c, s = np.cos(before_arc), np.sin(before_arc)
    arc_x, arc_y = c * dx - s * dy, s * dx + c * dy
    link_x, link_y = chain.link_length_mm * np.cos(after), chain.link_length_mm * np.sin(after)
    return np.stack([np.sum(arc_x + link_x, axis=-1), np.sum(arc_y + link_y, axis=-1)], axis=-1)


def _draws(finger: PrintedFinger, tol: Tolerances, count: int, rng: np.random.Generator) -> dict:
    """Every source's random draws, in one fixed order (the seed fixes all of them)."""
    n = finger.chain.n_joints
    return {
        "infill": rng.standard_normal((count, n)) * tol.infill_sd_pct,
        "thickness": rng.standard_normal((count, n)) * tol.thickness_sd_mm,
        "joint play": (rng.uniform(-1, 1, (count, n)) * tol.play_rad,
                       rng.uniform(-1, 1, (count, n)) * tol.play_rad),
        "friction": rng.uniform(tol.mu_range[0], tol.mu_range[1], count),
        "table scatter": rng.standard_normal((count, n)),
    }


def _sampled_tips(finger: PrintedFinger, draws: dict, active: set[str]):
    """Fingertips (N, S, 2) of the sampled fingers with the ``active`` sources, and which are in
    the statics' range."""
    count = draws["friction"].shape[0]
    infill = np.broadcast_to(finger.infill_pct, (count, finger.chain.n_joints))
    if "infill" in active:
        low, high = finger.infill_range_pct
        infill = np.clip(infill + draws["infill"], low, high)
    k = finger.stiffness_at(infill)
    if "thickness" in active:
        k = k * ((finger.thickness_mm + draws["thickness"]) / finger.thickness_mm) ** 3
    if "table scatter" in active and finger.scatter_at is not None:
        k = k * np.maximum(1.0 + finger.scatter_at(infill) * draws["table scatter"], 1e-3)
    mu = draws["friction"] if "friction" in active else np.full(count, finger.chain.friction_mu)
    eq = equilibrium(finger.chain, k, finger.sides, finger.force_n, Branch.FLEXING, friction_mu=mu)
    ok = np.all(eq.ok, axis=(1, 2))
    q = np.where(eq.ok, eq.angle_rad, 0.0)
    zero = np.zeros_like(k)
    play_in, play_out = draws["joint play"] if "joint play" in active else (zero, zero)
    return tip_with_play_mm(finger.chain, q, play_in, play_out), ok


def _ellipses(tips: np.ndarray):
    centre = tips.mean(axis=0)
    rel = tips - centre
    cov = np.einsum("nsi,nsj->sij", rel, rel) / max(tips.shape[0] - 1, 1)
    values, vectors = np.linalg.eigh(cov)  # ascending
    axes = np.sqrt(CHI2_2_95 * np.maximum(values[:, ::-1], 0.0))
    major = vectors[:, :, 1]
    return centre, axes, np.arctan2(major[:, 1], major[:, 0])


def analyse(finger: PrintedFinger, tol: Tolerances, samples: int, seed: int) -> ToleranceResult:
    """The Monte Carlo of the module docstring: ``samples`` fingers, deterministic per ``seed``."""
    nominal_eq = equilibrium(finger.chain, finger.stiffness_at(finger.infill_pct[None]),
                             finger.sides, finger.force_n, Branch.FLEXING)
    zero = np.zeros((1, finger.chain.n_joints))
    nominal = tip_with_play_mm(finger.chain, np.nan_to_num(nominal_eq.angle_rad), zero, zero)[0]
    draws = _draws(finger, tol, samples, np.random.default_rng(seed))
    runs = {"all": set(SOURCES), **{name: {name} for name in SOURCES}}
    if finger.scatter_at is None:
        del runs["table scatter"]
    tips, inside = {}, {}
    for name, active in runs.items():
        parts = [_sampled_tips(finger, _chunk(draws, i), active) for i in range(0, samples, CHUNK)]
        tips[name] = np.concatenate([t for t, _ in parts])
        inside[name] = np.concatenate([o for _, o in parts])
    spread = {name: _rms(tips[name][inside[name]] - nominal) for name in runs if name != "all"}
    total = sum(v**2 for v in spread.values()) or 1.0
    ranked = sorted(spread, key=lambda name: -spread[name])
    kept = tips["all"][inside["all"]]
    centre, axes, angle = _ellipses(kept) if kept.shape[0] > 1 else (
        nominal, np.zeros_like(nominal), np.zeros(nominal.shape[0]))
    return ToleranceResult(
        nominal_mm=nominal, tips_mm=kept, centre_mm=centre, semi_axes_mm=axes, angle_rad=angle,
        rms_spread_mm=_rms(kept - nominal), outside_range=int(np.sum(~inside["all"])),
        sources=tuple(SourceSpread(name, spread[name], spread[name] ** 2 / total) for name in ranked),
        samples=samples, seed=seed)


def _chunk(draws: dict, start: int) -> dict:
    stop = start + CHUNK
    return {name: (tuple(v[start:stop] for v in value) if isinstance(value, tuple) else value[start:stop])
            for name, value in draws.items()}


def _rms(deviation: np.ndarray) -> float:
    if deviation.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(deviation**2, axis=-1))))

"""Synthetic coupon measurements: what a user with a known printer would read, noise, creep and all.

The truth is the elastica of each coupon (:mod:`fabgen.mechanics.elastica`) at a
chosen joint stiffness; the plan's masses are hung in the plan's order. The
user records each mass with a scale error, reads each angle with a reading
error and a marker stuck slightly askew, and waits ``hold_s`` after each step
while the TPU creeps.

**Creep** is linear viscoelastic: a standard linear solid with two delayed
modes (Boltzmann superposition over the steps of the angle), step response
``r(t) = 1 - sum c_i exp(-t / tau_i)``: 15 % of the compliance delayed, with
time constants of 3 s and 15 s, the kind of creep the sheet's 30-60 s wait
is for. The truth is the settled stiffness. (A slow, logarithmic creep that
never settles has no single stiffness to recover; the test module shows what
it does to the table.)
"""

from __future__ import annotations

import math

import numpy as np

from fabgen.calibration.coupons import loading_of

CREEP_MODES = ((0.08, 3.0), (0.07, 15.0))  # (fraction of a step delayed, time constant s)


def creep_response(t_since_s, modes=CREEP_MODES, log_per_e_fold: float = 0.0,
                   reference_s: float = 45.0) -> np.ndarray:
    """The fraction of a settled angle step reached ``t_since_s`` after it.

    ``log_per_e_fold`` adds a creep that never settles, ``1 + beta ln(t / reference)``.
    """
    t = np.maximum(np.asarray(t_since_s, dtype=float), 1.0)
    settling = 1.0 - sum(c * np.exp(-t / tau) for c, tau in modes)
    return settling * (1.0 + log_per_e_fold * np.log(t / reference_s))


def _last_mass(coupon, model, k_true: float, stop_deg: float) -> float:
    """The largest planned mass the user hangs before the lever would pass ``stop_deg``."""
    masses = sorted({s.mass_g for s in coupon.steps})
    angles = np.degrees(model.angle_rad(k_true, np.array(masses), coupon.arm_mm, coupon.across_mm(coupon.arm_mm)))
    kept = [m for m, a in zip(masses, angles) if a <= stop_deg]
    return kept[-1] if len(kept) > 2 else masses[2]


def coupon_readings(coupon, k_true: float, rng, mass_error_g: float = 1.0, angle_error_deg: float = 0.5,
                    offset_deg: float = 1.0, hold_s=(30.0, 60.0), handling_s: float = 10.0, creep=True,
                    log_creep: float = 0.0, stop_deg: float = 75.0):
    """Rows (coupon_id, infill_pct, arm_mm, mass_g, angle_deg, direction, hold_s) for one coupon.

    Errors are uniform within ±``mass_error_g`` and ±``angle_error_deg``; the
    marker offset is uniform within ±``offset_deg``, one per coupon. As the
    sheet says, the user stops loading at the first mass that would bend the
    lever past ``stop_deg`` and unloads from the one before.
    """
    model = loading_of(coupon)
    steps = [s for s in coupon.steps if s.mass_g <= _last_mass(coupon, model, k_true, stop_deg)]
    masses = np.array([s.mass_g for s in steps])
    equilibrium = np.degrees(model.angle_rad(k_true, masses, coupon.arm_mm, coupon.across_mm(coupon.arm_mm)))
    holds = rng.uniform(*hold_s, size=masses.size)
    starts = np.cumsum(np.r_[0.0, holds[:-1] + handling_s])  # when each step is made
    reads = starts + holds
    jumps = np.diff(np.r_[0.0, equilibrium])  # the first: the lever's own weight, put on at t = 0
    observed = np.array([np.sum(jumps[:i + 1] * creep_response(reads[i] - starts[:i + 1],
                                                               log_per_e_fold=log_creep))
                         if creep else equilibrium[i] for i in range(masses.size)])
    offset = rng.uniform(-offset_deg, offset_deg)
    angle = observed + offset + rng.uniform(-angle_error_deg, angle_error_deg, size=masses.size)
    recorded = np.where(masses > 0, masses + rng.uniform(-mass_error_g, mass_error_g, size=masses.size), 0.0)
    angle = np.maximum(angle, 0.0)  # a baseline read below zero is written as 0 (a negative angle is refused)
    return [(coupon.id, coupon.infill_pct, coupon.arm_mm, round(float(m), 2), round(float(a), 2),
             s.direction, round(float(h), 1)) for m, a, s, h in zip(recorded, angle, steps, holds)]


def measurement_csv(manifest, k_true_by_infill, seed: int = 0, **noise) -> str:
    rng = np.random.default_rng(seed)
    lines = ["coupon_id,infill_pct,arm_mm,mass_g,angle_deg,direction,hold_s"]
    for coupon in manifest.stiffness:
        for row in coupon_readings(coupon, k_true_by_infill[coupon.infill_pct], rng, **noise):
            lines.append(",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in row))
    return "\n".join(lines) + "\n"


TRUE_MU = {"drum": 0.12, "straight": 0.20, "switched": 0.25}


def friction_csv(manifest, seed: int, mu=TRUE_MU, error_g: float = 1.0) -> str:
    """Capstan readings: every planned wrap and mass, the pull from ``T2 = T1 exp(mu theta)``
    (``theta``: the wrap plus the element's own turning), ±``error_g`` uniform on mass and pull."""
    rng = np.random.default_rng(seed)
    lines = ["channel,wrap_deg,mass_g,pull_g"]
    for e in manifest.friction.elements:
        for wrap in e.wraps_deg:
            for mass in manifest.friction.masses_g:
                pull = mass * math.exp(mu[e.channel] * math.radians(wrap + e.turning_deg))
                lines.append(f"{e.channel},{wrap:g},{mass + rng.uniform(-error_g, error_g):.1f},"
                             f"{pull + rng.uniform(-error_g, error_g):.1f}")
    return "\n".join(lines) + "\n"

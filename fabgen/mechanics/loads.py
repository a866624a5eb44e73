"""What the printed finger carries, grasps with and needs: its weight's moments and sag, the grasp
force at chosen target samples, and the actuator that pulls it.

- **The weight's moment** at joint ``i``: the largest ``|Q_i|`` (:mod:`.gravity`) over the
  rest pose and the printed finger's target samples, against the tendon's moment at full
  force, ``f_full h_i`` (eq. 12's arm); :data:`WEIGHT_WARN_FRACTION` of it or more and the
  weight, not the tendon, shapes the motion (a warning).
- **Out of the bending plane** (gravity across the width): each joint's lateral and
  torsional deflection and the fingertip's sag at every sample (:func:`.gravity.out_of_plane`),
  with a warning above :data:`SAG_WARN_MM`.
- **The grasp** (:mod:`.grasp`) at each chosen sample, from that sample's tendon force to
  full force in :data:`GRASP_LEVELS` levels.
- **The actuator**: a spool of radius ``r`` winds the tendon. Its torque at full force is
  ``f_full r``; the tendon's travel from the rest sample to the last, ``sum dl(q_last) - sum
  dl(q_first)`` (eq. 10), needs the rotation ``travel / r``; closing in ``T`` at a constant
  speed ``v = travel / T`` takes the power ``f v``, the most at full force: ``f_full travel /
  T`` (a profile that starts and stops from rest, e.g. a triangular speed profile, needs
  twice that at its peak speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .grasp import Grasp, hold
from .gravity import OutOfPlane, generalised_force, out_of_plane

#: warn when the weight's moment at a joint is at least this fraction of the tendon's at full force
WEIGHT_WARN_FRACTION = 0.25
#: warn when the fingertip sags out of the bending plane by more than this (mm)
SAG_WARN_MM = 2.0
#: tendon force levels of a grasp curve (its sample's force to full force)
GRASP_LEVELS = 11


@dataclass(frozen=True, eq=False)
class WeightMoments:
    """Per joint: the weight's largest moment (N·mm) and the tendon's at full force."""

    weight_nmm: np.ndarray  # (n,)
    tendon_nmm: np.ndarray  # (n,)

    @property
    def ratio(self) -> np.ndarray:
        return self.weight_nmm / self.tendon_nmm


@dataclass(frozen=True)
class Actuator:
    """What a servo or motor must deliver: spool torque, rotation and power."""

    spool_radius_mm: float
    full_force_n: float
    torque_nmm: float  # at full force
    travel_mm: float  # tendon travel from the rest sample to the last
    rotation_rad: float
    closing_time_s: float
    peak_power_w: float  # at constant speed, at full force

    @property
    def rotation_deg(self) -> float:
        return math.degrees(self.rotation_rad)


@dataclass(frozen=True, eq=False)
class FingerLoads:
    """The printed finger's loads (module docstring); ``moments`` and ``sag`` only under gravity."""

    actuator: Actuator
    grasps: tuple[Grasp, ...]
    moments: WeightMoments | None = None
    sag: OutOfPlane | None = None

    @property
    def warnings(self) -> tuple[str, ...]:
        out = []
        if self.moments is not None:
            ratio = self.moments.ratio
            heavy = np.flatnonzero(ratio >= WEIGHT_WARN_FRACTION)
            if heavy.size:
                worst = int(heavy[np.argmax(ratio[heavy])])
                out.append(
                    f"the finger's weight puts up to {self.moments.weight_nmm[worst]:.3g} N·mm on "
                    f"joint {worst + 1}, {100 * ratio[worst]:.0f} % of the tendon's "
                    f"{self.moments.tendon_nmm[worst]:.3g} N·mm at full force (joints "
                    f"{', '.join(str(j + 1) for j in heavy)} at {100 * WEIGHT_WARN_FRACTION:.0f} % "
                    "or more): held this way, gravity rather than the tendon shapes the motion")
        if self.sag is not None:
            worst = float(np.nanmax(np.abs(self.sag.tip_sag_mm)))
            if worst > SAG_WARN_MM:
                out.append(f"the fingertip sags {worst:.3g} mm out of the bending plane under its "
                           f"weight (warning above {SAG_WARN_MM:g} mm): the flexures' lateral and "
                           "torsional stiffness carry it")
        for grasp in self.grasps:
            if not grasp.complete:
                top = grasp.tendon_force_n[-1] if grasp.tendon_force_n.size else float("nan")
                out.append(f"holding an object at target sample {grasp.sample}, the finger leaves "
                           f"its model's range above {top:.3g} N: its grasp force is given up to "
                           "there")
        return tuple(out)


def weight_moments(chain, angle_rad: np.ndarray, full_force_n: float) -> WeightMoments:
    """The weight's largest moment per joint over the straight pose and ``angle_rad`` (S, n)."""
    q = np.vstack([np.zeros((1, chain.n_joints)), np.nan_to_num(np.asarray(angle_rad, dtype=float))])
    force, _ = generalised_force(chain, chain.gravity, q, hessian=False)
    return WeightMoments(weight_nmm=np.max(np.abs(force), axis=0),
                         tendon_nmm=full_force_n * np.asarray(chain.offset_mm, dtype=float))


def actuator(chain, sides, angle_rad: np.ndarray, full_force_n: float, spool_radius_mm: float,
             closing_time_s: float) -> Actuator:
    """The spool's torque, rotation and power (module docstring) for the motion ``angle_rad``."""
    shortening = chain.tendon_shortening_mm(np.nan_to_num(angle_rad), sides).sum(axis=1)
    travel = float(shortening[-1] - shortening[0])
    return Actuator(spool_radius_mm=float(spool_radius_mm), full_force_n=float(full_force_n),
                    torque_nmm=float(full_force_n * spool_radius_mm), travel_mm=travel,
                    rotation_rad=travel / float(spool_radius_mm), closing_time_s=float(closing_time_s),
                    peak_power_w=float(full_force_n * travel / closing_time_s * 1e-3))


def grasp_levels(sample_force_n: float, full_force_n: float) -> np.ndarray:
    if full_force_n <= sample_force_n:
        return np.array([sample_force_n])
    return np.linspace(sample_force_n, full_force_n, GRASP_LEVELS)


def finger_loads(chain, stiffness_nmm_per_rad, sides, angle_rad, force_n, full_force_n: float,
                 grasp_samples, spool_radius_mm: float, closing_time_s: float,
                 lateral_nmm_per_rad=None, torsional_nmm_per_rad=None) -> FingerLoads:
    """The printed finger's loads: ``angle_rad`` (S, n) its motion at ``force_n`` (S,)."""
    q = np.asarray(angle_rad, dtype=float)
    samples = q.shape[0]
    grasps = []
    for sample in sorted({s % samples for s in grasp_samples}):
        grasps.append(hold(chain, stiffness_nmm_per_rad, sides, q[sample],
                           grasp_levels(float(force_n[sample]), full_force_n), sample))
    moments = sag = None
    gravity = chain.gravity
    if gravity is not None:
        if gravity.in_plane != 0:
            moments = weight_moments(chain, q, full_force_n)
        if gravity.across_m_per_s2 != 0 and lateral_nmm_per_rad is not None:
            sag = out_of_plane(chain, gravity, np.nan_to_num(q), lateral_nmm_per_rad,
                               torsional_nmm_per_rad)
    return FingerLoads(actuator=actuator(chain, sides, q, full_force_n, spool_radius_mm, closing_time_s),
                       grasps=tuple(grasps), moments=moments, sag=sag)

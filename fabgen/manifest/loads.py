"""The manifest's record of a finger's loads (issue 15): every part's mass, the weight's moments and
sag, the grasp force against tendon force and the actuator it needs.

Written for every finger (a weightless one too: its parts' masses, grasp and
actuator); ``gravity_m_per_s2`` is ``None`` when ``loads.gravity`` is ``none``.
"""

from __future__ import annotations

from dataclasses import dataclass

Floats = tuple[float, ...]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class PartMassRecord:
    """One printed part: its mass and centre of mass (its own frame) and the filament it takes."""

    part: str  # the part's file stem, e.g. "link-00-base", "flexure-03"
    mass_g: float  # the mass the statics use: the measured one where given, else the estimate
    estimated_g: float  # from its mesh and print settings (fabgen.masses)
    measured: bool  # loads.masses_g gave it
    filament_cm3: float  # the estimate's deposited volume
    com_mm: Vec3  # estimated centre of mass in the part's local frame


@dataclass(frozen=True)
class JointLoadRecord:
    """One joint: the weight's largest moment against the tendon's at full force, and the deflection
    out of the bending plane (the largest over the motion)."""

    joint: int  # 1..n
    weight_moment_nmm: float | None  # None without in-plane gravity
    tendon_moment_nmm: float  # f_full h_i
    lateral_rad: float | None  # None without gravity across the plane
    torsion_rad: float | None


@dataclass(frozen=True)
class GraspRecord:
    """The fingertip held at one target sample, as the tendon force rises to full force."""

    sample: int  # 0-based
    hold_mm: Vec2  # where the object stops the fingertip (base frame)
    tendon_force_n: Floats
    contact_force_n: tuple[Vec2, ...]  # the fingertip's push on the object (base frame)
    magnitude_n: Floats
    direction_deg: Floats  # from +x toward +y
    complete: bool  # every level inside the model's range


@dataclass(frozen=True)
class ActuatorRecord:
    """What a servo or motor must deliver to pull the tendon."""

    spool_radius_mm: float
    full_force_n: float
    torque_nmm: float  # f_full r
    travel_mm: float  # the tendon's travel from the first target sample to the last
    rotation_deg: float  # travel / r
    closing_time_s: float
    peak_power_w: float  # f_full travel / T


@dataclass(frozen=True)
class BodiesRecord:
    """The rigid bodies and arcs the statics weigh (:class:`fabgen.mechanics.gravity.FingerMasses`)."""

    link_mass_g: Floats  # (n + 1,) link j with the flexure tabs its pockets hold
    link_com_mm: tuple[Vec3, ...]  # in link j's frame; the base's in the finger frame
    arc_mass_g: Floats  # (n,) each flexure's free length, spread along its arc


@dataclass(frozen=True)
class LoadsRecord:
    """The finger's loads (module docstring)."""

    gravity_m_per_s2: Vec3 | None  # in the finger's base frame; None: weightless
    total_mass_g: float
    moving_mass_g: float  # all but the base link and the flexure tab it holds
    parts: tuple[PartMassRecord, ...]
    bodies: BodiesRecord
    joints: tuple[JointLoadRecord, ...]
    tip_sag_mm: Floats | None  # per target sample, along +z; None without gravity across
    grasps: tuple[GraspRecord, ...]
    actuator: ActuatorRecord
    weightless_fingertip_mm: tuple[tuple[float | None, float | None], ...] | None = None
    # under in-plane gravity: the design that ignores the weight, printed and held this way

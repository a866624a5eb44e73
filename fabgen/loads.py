"""A finger's loads for its manifest and assembly notes: masses, weight, sag, grasp and actuator.

Turns a solution's weighed parts (:mod:`fabgen.masses`) and printed finger's
loads (:mod:`fabgen.mechanics.loads`) into a
:class:`fabgen.manifest.loads.LoadsRecord`, and says what the actuator must
deliver in lines the assembly notes carry.
"""

from __future__ import annotations

import numpy as np

from .manifest import frozen
from .manifest.loads import (ActuatorRecord, BodiesRecord, GraspRecord, JointLoadRecord, LoadsRecord,
                             PartMassRecord)


def _parts(weights) -> tuple[PartMassRecord, ...]:
    return tuple(PartMassRecord(part=name, mass_g=float(w.mass_g), estimated_g=float(w.estimated_g),
                                measured=bool(w.measured), filament_cm3=float(w.filament_cm3),
                                com_mm=frozen(np.asarray(w.com_mm, dtype=float)))
                 for name, w in weights.parts.items())


def _largest(values, joint: int) -> float | None:
    if values is None:
        return None
    column = np.abs(np.asarray(values, dtype=float)[:, joint])
    return float(np.nanmax(column)) if np.any(np.isfinite(column)) else None


def _joints(chain, loads, full_force_n: float) -> tuple[JointLoadRecord, ...]:
    tendon = full_force_n * np.asarray(chain.offset_mm, dtype=float)
    moments, sag = loads.moments, loads.sag
    return tuple(JointLoadRecord(
        joint=i + 1,
        weight_moment_nmm=None if moments is None else float(moments.weight_nmm[i]),
        tendon_moment_nmm=float(tendon[i]),
        lateral_rad=None if sag is None else _largest(sag.lateral_rad, i),
        torsion_rad=None if sag is None else _largest(sag.torsion_rad, i))
        for i in range(chain.n_joints))


def _grasp(grasp) -> GraspRecord:
    return GraspRecord(sample=int(grasp.sample), hold_mm=frozen(np.asarray(grasp.hold_mm, dtype=float)),
                       tendon_force_n=frozen(grasp.tendon_force_n),
                       contact_force_n=frozen(grasp.contact_force_n),
                       magnitude_n=frozen(grasp.magnitude_n), direction_deg=frozen(grasp.direction_deg),
                       complete=bool(grasp.complete))


def _actuator(a) -> ActuatorRecord:
    return ActuatorRecord(spool_radius_mm=a.spool_radius_mm, full_force_n=a.full_force_n,
                          torque_nmm=a.torque_nmm, travel_mm=a.travel_mm,
                          rotation_deg=float(a.rotation_deg), closing_time_s=a.closing_time_s,
                          peak_power_w=a.peak_power_w)


def loads_record(solution) -> LoadsRecord | None:
    """The manifest's loads of a solved finger (None when its parts were not weighed)."""
    weights, loads = solution.weights, solution.loads
    if weights is None or loads is None:
        return None
    spec = solution.finger.loads.gravity
    weightless = None
    if solution.weightless is not None:
        weightless = frozen(solution.weightless.fingertip_mm, missing_as_none=True)
    return LoadsRecord(
        gravity_m_per_s2=None if spec is None else tuple(float(g) for g in spec.acceleration_m_per_s2),
        total_mass_g=float(weights.masses.total_g), moving_mass_g=float(weights.masses.moving_g),
        parts=_parts(weights),
        bodies=BodiesRecord(link_mass_g=frozen(weights.masses.link_mass_g),
                            link_com_mm=frozen(weights.masses.link_com_mm),
                            arc_mass_g=frozen(weights.masses.arc_mass_g)),
        joints=_joints(solution.chain, loads, loads.actuator.full_force_n),
        tip_sag_mm=None if loads.sag is None else frozen(loads.sag.tip_sag_mm),
        grasps=tuple(_grasp(g) for g in loads.grasps), actuator=_actuator(loads.actuator),
        weightless_fingertip_mm=weightless)


def actuator_lines(record: LoadsRecord | None) -> tuple[str, ...]:
    """The assembly notes' lines on the actuator (none when the finger has no loads record)."""
    if record is None:
        return ()
    a = record.actuator
    return (f"Actuator: a spool of radius {a.spool_radius_mm:g} mm needs {a.torque_nmm / 1000:.3g} N·m "
            f"({a.torque_nmm / 98.0665:.3g} kg·cm) at the full tendon force of {a.full_force_n:.3g} N, "
            f"and turns {a.rotation_deg:.0f}° for the tendon's {a.travel_mm:.3g} mm of travel; closing "
            f"in {a.closing_time_s:g} s takes {a.peak_power_w:.3g} W at constant speed (twice that at "
            "the peak of a start-stop profile).",
            f"The finger's moving parts weigh {record.moving_mass_g:.3g} g (all parts "
            f"{record.total_mass_g:.3g} g).")

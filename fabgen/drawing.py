"""The report of a finger, drawn from its manifest alone (so ``fabgen report`` needs no rebuild)."""

from __future__ import annotations

import numpy as np

from .enums import DesignMethod
from .manifest import FingerManifest, LinkShape

METHOD_CAPTIONS = {DesignMethod.FIT: "constant-stiffness fit",
                   DesignMethod.PAPER: "paper's method (IK + eq. 9 mean)",
                   DesignMethod.JOINT_TRAJECTORY: "joint trajectory, eq. 9"}


def _chain_poses_mm(q: np.ndarray, flexure_mm: np.ndarray, link_mm: np.ndarray):
    """Points and headings along the chain at joint angles ``q`` (n,): the one kinematics call."""
    from .mechanics.chain import Chain

    points, heading = Chain.of(flexure_mm, 0.0, link_mm).poses_mm(q)
    return points[0], heading[0]


def _arc_mm(angle_rad: np.ndarray, length_mm: np.ndarray) -> np.ndarray:
    """Points (k, 2) of a flexure arc in its own frame: the chord of each ``(angle, length)`` pair."""
    from .mechanics.chain import arc_chord_mm

    return np.stack(arc_chord_mm(angle_rad, length_mm), axis=1)


def _rotated(points: np.ndarray, theta: float, origin) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return points @ np.array([[c, s], [-s, c]]) + np.asarray(origin)


def _rectangle(x: float, y: float, theta: float, length: float, height: float) -> np.ndarray:
    corners = np.array([[0, -height / 2], [length, -height / 2], [length, height / 2],
                        [0, height / 2], [0, -height / 2]])
    return _rotated(corners, theta, (x, y))


def _finger_outline(q: np.ndarray, flexure_mm: np.ndarray, links: tuple[LinkShape, ...],
                    base: LinkShape) -> tuple[np.ndarray, ...]:
    """Outline polylines of the finger at joint angles ``q``: link rectangles and flexure arcs."""
    points, heading = _chain_poses_mm(q, flexure_mm, np.array([k.length_mm for k in links]))
    outlines = [_rectangle(-base.length_mm, 0.0, 0.0, base.length_mm, base.height_mm)]
    fractions = np.linspace(0.0, 1.0, 9)
    for i, link in enumerate(links):
        arc = _arc_mm(q[i] * fractions, flexure_mm[i] * fractions)
        outlines.append(_rotated(arc, heading[2 * i], points[2 * i]))
        end, theta = points[2 * i + 1], heading[2 * i + 1]
        outlines.append(_rectangle(end[0], end[1], theta, link.length_mm, link.height_mm))
    return tuple(outlines)


def report_data(manifest: FingerManifest):
    """What the report draws, from a finger's manifest alone (so ``fabgen report`` needs no rebuild)."""
    from .export.report import ReportData

    prediction, joints = manifest.prediction, manifest.joints
    base, *links = (p.shape for p in manifest.link_parts)
    flexure = np.array([p.shape.length_mm for p in manifest.flexure_parts])
    force = np.array(prediction.force_n)
    angles = np.array(prediction.joint_angles_rad)
    picks = np.unique(np.round(np.linspace(0, len(force) - 1, 4)).astype(int))
    poses = tuple((f"{force[k]:.3g} N" if k else "rest",
                   _finger_outline(angles[k], flexure, tuple(links), base)) for k in picks)
    method = manifest.design_method.method
    has_samples = method is not DesignMethod.FIT
    return ReportData(
        title=f"{manifest.design.name} / {manifest.finger}",
        method=METHOD_CAPTIONS[method],
        force_n=force, target_xy_mm=np.array(prediction.target_fingertip_mm),
        predicted_xy_mm=np.array(prediction.fingertip_mm),
        designed_xy_mm=np.array(prediction.designed_fingertip_mm),
        error_mm=np.array(prediction.error_mm), designed_error_mm=np.array(prediction.designed_error_mm),
        poses=poses,
        stiffness_nmm_per_rad=np.array([j.stiffness_nmm_per_rad for j in joints]),
        stiffness_quantised_nmm_per_rad=np.array([j.stiffness_quantised_nmm_per_rad for j in joints]),
        infill_pct=np.array([j.infill_pct for j in joints]),
        routing=manifest.sides,
        per_sample_force_n=force[1:] if has_samples else None,
        per_sample_nmm_per_rad=(np.array(prediction.per_sample_stiffness_nmm_per_rad, dtype=float)
                                if has_samples else None),
        spread_cv=np.array([j.stiffness_spread.cv for j in joints]),
        samples_left_out=np.array([j.stiffness_spread.samples_left_out for j in joints]),
        extending_xy_mm=np.array([(np.nan, np.nan) if p is None else p
                                  for p in prediction.extending_fingertip_mm], dtype=float),
        extending_error_mm=np.array([np.nan if e is None else e for e in prediction.extending_error_mm],
                                    dtype=float),
        errors_text=errors_text(manifest),
        ellipses=() if manifest.tolerance is None else tuple(
            (np.array(e.centre_mm), np.array(e.semi_axes_mm), e.angle_rad)
            for e in manifest.tolerance.ellipses),
        grasps=() if manifest.loads is None else tuple(
            (g.sample, np.array(g.tendon_force_n), np.array(g.magnitude_n), np.array(g.direction_deg))
            for g in manifest.loads.grasps),
    )


def errors_text(manifest: FingerManifest) -> str:
    """One line of the fingertip errors: continuous, plain rounding, printed (and extending)."""
    m = manifest.metrics
    parts = [("continuous", m.before_quantisation), ("plain rounding", m.plain_rounding),
             ("printed", m.after_quantisation)]
    if manifest.tendon.friction_mu > 0 and m.extending is not None:
        parts.append(("extending", m.extending))
    return "RMS / max fingertip error: " + ", ".join(
        f"{name} {e.rms_error_mm:.3g} / {e.max_error_mm:.3g} mm" for name, e in parts)


def report_files(manifest: FingerManifest) -> dict[str, bytes]:
    """The report folder of one finger, by file name."""
    from .export.report import export_report

    return export_report(report_data(manifest), np.array(manifest.prediction.joint_angles_rad))

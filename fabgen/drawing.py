"""The report of a finger, drawn from its manifest alone (so ``fabgen report`` needs no rebuild)."""

from __future__ import annotations

import numpy as np

from .mechanics.chain import Chain, arc_chord_mm


def _finger_outline(q: np.ndarray, flexure_mm: np.ndarray, links: list[dict], base: dict):
    """Outline polylines of the finger at joint angles ``q``: link rectangles and flexure arcs."""
    points, heading = Chain.of(flexure_mm, 0.0, [k["length_mm"] for k in links]).poses_mm(q)

    def rectangle(x, y, theta, length, height):
        corners = np.array([[0, -height / 2], [length, -height / 2], [length, height / 2],
                            [0, height / 2], [0, -height / 2]])
        c, s = np.cos(theta), np.sin(theta)
        return corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])

    outlines = [rectangle(-base["length_mm"], 0.0, 0.0, base["length_mm"], base["height_mm"])]
    for i, link in enumerate(links):
        start, theta = points[0, 2 * i], heading[0, 2 * i]
        fractions = np.linspace(0.0, 1.0, 9)
        arc = np.stack(arc_chord_mm(q[i] * fractions, flexure_mm[i] * fractions), axis=1)
        c, s = np.cos(theta), np.sin(theta)
        outlines.append(arc @ np.array([[c, s], [-s, c]]) + start)
        end, theta = points[0, 2 * i + 1], heading[0, 2 * i + 1]
        outlines.append(rectangle(end[0], end[1], theta, link["length_mm"], link["height_mm"]))
    return tuple(outlines)


def report_data(manifest: dict):
    """What the report draws, from a finger's manifest alone (so ``fabgen report`` needs no rebuild)."""
    from .export.report import ReportData

    prediction = manifest["prediction"]
    joints = manifest["joints"]
    shapes = {row["module"]: row["shape"] for row in manifest["parts"] if row["role"] != "flexure"}
    links = [shapes[i] for i in range(1, len(joints) + 1)]
    flexure = np.array([j["flexure_geometry_mm"]["length"] for j in joints])
    force = np.array(prediction["force_n"], dtype=float)
    angles = np.array(prediction["joint_angles_rad"], dtype=float)
    picks = np.unique(np.round(np.linspace(0, len(force) - 1, 4)).astype(int))
    poses = tuple((f"{force[k]:.3g} N" if k else "rest", _finger_outline(angles[k], flexure, links, shapes[0]))
                  for k in picks)
    per_sample = prediction.get("per_sample_stiffness_nmm_per_rad")
    method = manifest.get("design_method", {}).get("method", "joint-trajectory")
    has_samples = per_sample is not None and method != "fit"
    floats = lambda key: np.array(prediction[key], dtype=float)  # noqa: E731
    return ReportData(
        title=f"{manifest['design']['name']} / {manifest['finger']}",
        method={"fit": "constant-stiffness fit", "paper": "paper's method (IK + eq. 9 mean)",
                "joint-trajectory": "joint trajectory, eq. 9"}.get(method, method),
        force_n=force, target_xy_mm=floats("target_fingertip_mm"),
        predicted_xy_mm=floats("fingertip_mm"), designed_xy_mm=floats("designed_fingertip_mm"),
        error_mm=floats("error_mm"), designed_error_mm=floats("designed_error_mm"), poses=poses,
        stiffness_nmm_per_rad=np.array([j["stiffness_nmm_per_rad"] for j in joints], dtype=float),
        stiffness_quantised_nmm_per_rad=np.array(
            [j["stiffness_quantised_nmm_per_rad"] for j in joints], dtype=float),
        infill_pct=np.array([j["infill_pct"] for j in joints], dtype=float),
        routing=tuple(j["routing"] for j in joints),
        per_sample_force_n=force[1:] if has_samples else None,
        per_sample_nmm_per_rad=np.array(per_sample, dtype=float) if has_samples else None,
        spread_cv=np.array([j["stiffness_spread"]["cv"] for j in joints], dtype=float),
        samples_left_out=np.array([j["stiffness_spread"]["samples_left_out"] for j in joints]),
    )


def report_files(manifest: dict) -> dict[str, bytes]:
    """The report folder of one finger, by file name."""
    from .export.report import export_report

    return export_report(report_data(manifest),
                         np.array(manifest["prediction"]["joint_angles_rad"], dtype=float))

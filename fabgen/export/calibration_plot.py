"""The calibration report: k against infill with error bars beside Table I, and the fit's angles.

Left: the user's k per infill level (mean, error bar one standard deviation,
each coupon as a dot) beside Table I rescaled by eq. (13) to the coupons'
flexure. Right: every reading's measured angle against the model's, per
coupon, on the diagonal when the model holds. Deterministic bytes through
:func:`fabgen.export.report.figure_bytes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.export.report import DPI, figure_bytes


@dataclass(frozen=True, eq=False)
class CalibrationPlot:
    """What the report draws (N·mm/rad, %, degrees)."""

    title: str
    infill_pct: np.ndarray  # levels
    stiffness_nmm_per_rad: np.ndarray
    k_sd_nmm_per_rad: np.ndarray
    coupon_infill_pct: np.ndarray
    coupon_stiffness_nmm_per_rad: np.ndarray
    reference_label: str
    reference_infill_pct: np.ndarray  # a dense curve
    reference_nmm_per_rad: np.ndarray
    model_angle_deg: tuple[np.ndarray, ...]  # per coupon
    measured_angle_deg: tuple[np.ndarray, ...]
    coupon_labels: tuple[str, ...]
    notes: tuple[str, ...] = ()


def calibration_figure(data: CalibrationPlot):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(11.0, 5.0), dpi=DPI, layout="constrained")
    left, right = figure.subplots(1, 2)
    left.plot(data.reference_infill_pct, data.reference_nmm_per_rad, "--", color="#777",
              label=data.reference_label, gid="reference")
    left.errorbar(data.infill_pct, data.stiffness_nmm_per_rad, yerr=data.k_sd_nmm_per_rad, fmt="o-",
                  color="#c0392b", capsize=4, label="measured (mean ± sd)", gid="measured")
    left.plot(data.coupon_infill_pct, data.coupon_stiffness_nmm_per_rad, ".", color="black",
              markersize=4, label="coupons", gid="coupons")
    left.set_xlabel("infill (%)")
    left.set_ylabel("joint stiffness k (N·mm/rad)")
    left.set_title(data.title, fontsize=10)
    left.grid(True, linewidth=0.3)
    left.legend(fontsize=8)
    top = max([1.0] + [float(np.max(a)) for a in data.measured_angle_deg + data.model_angle_deg])
    right.plot([0, top], [0, top], "-", color="#bbb", linewidth=1)
    for label, model, measured in zip(data.coupon_labels, data.model_angle_deg, data.measured_angle_deg):
        right.plot(model, measured, ".", markersize=4, label=label, gid=f"coupon:{label}")
    right.set_xlabel("model angle, fitted (degrees)")
    right.set_ylabel("measured angle (degrees)")
    right.set_title("every reading against the large-angle model", fontsize=10)
    right.grid(True, linewidth=0.3)
    right.legend(fontsize=6, ncol=2)
    if data.notes:
        figure.text(0.01, 0.005, "\n".join(data.notes), fontsize=7, color="#a04000", va="bottom")
    return figure


def export_calibration_plot(data: CalibrationPlot) -> dict[str, bytes]:
    """The figure as ``{"png": ..., "svg": ...}``."""
    figure = calibration_figure(data)
    return {fmt: figure_bytes(figure, fmt) for fmt in ("png", "svg")}

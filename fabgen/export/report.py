"""The visual report of one finger: PNG and SVG figures, and the per-sample CSV.

Figures are built with matplotlib's object API (no pyplot, no global state) from
a :class:`ReportData` of plain arrays, so the same data renders the same bytes:
PNG without a software tag, SVG without a date and with a fixed id salt.
matplotlib is imported only here, when a report is made.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from fabgen.enums import Side

FIGSIZE_IN = (8.0, 6.0)
DPI = 100
ROUTING_COLOURS = {Side.STRAIGHT: "#3572b0", Side.SWITCHED: "#d9822b"}


@dataclass(frozen=True, eq=False)
class ReportData:
    """Everything the report draws, in the finger frame (mm, N, N·mm/rad)."""

    title: str
    method: str  # how the stiffness was designed, for the captions
    force_n: np.ndarray  # samples
    target_xy_mm: np.ndarray  # samples × 2
    predicted_xy_mm: np.ndarray  # samples × 2, the printed (quantised) finger
    designed_xy_mm: np.ndarray  # samples × 2, before quantisation
    error_mm: np.ndarray  # samples, printed finger vs target
    designed_error_mm: np.ndarray  # samples, before quantisation
    poses: tuple[tuple[str, tuple[np.ndarray, ...]], ...]  # (label, outline polylines) per drawn pose
    stiffness_nmm_per_rad: np.ndarray  # joints
    stiffness_quantised_nmm_per_rad: np.ndarray
    infill_pct: np.ndarray
    routing: tuple[Side, ...]  # joints
    per_sample_force_n: np.ndarray | None = None  # samples - 1
    per_sample_nmm_per_rad: np.ndarray | None = None  # (samples - 1) × joints
    spread_cv: np.ndarray | None = None  # joints: Remark 2's coefficient of variation
    samples_left_out: np.ndarray | None = None  # joints: samples where the joint did not move
    extending_xy_mm: np.ndarray | None = None  # samples × 2, the printed finger letting the
    # tendon out (friction); NaN rows where that branch leaves the model's range
    extending_error_mm: np.ndarray | None = None  # samples, NaN likewise
    errors_text: str = ""  # continuous / plain rounding / printed errors, for the captions
    ellipses: tuple[tuple[np.ndarray, np.ndarray, float], ...] = ()  # per target sample: centre,
    # semi-axes (major, minor), angle of the major axis: the tolerance analysis's 95 % ellipse
    grasps: tuple[tuple[int, np.ndarray, np.ndarray, np.ndarray], ...] = ()  # per grasp sample: its
    # index, tendon force (N), the contact force's magnitude (N) and direction (degrees from +x)


def _figure():
    from matplotlib.figure import Figure

    figure = Figure(figsize=FIGSIZE_IN, dpi=DPI, layout="constrained")
    return figure, figure.add_subplot()


def fingertip_path_figure(data: ReportData):
    """Target and predicted fingertip paths, with the finger drawn at rest and under load."""
    figure, ax = _figure()
    shades = np.linspace(0.75, 0.25, max(len(data.poses), 1))
    for (label, outlines), shade in zip(data.poses, shades):
        for k, outline in enumerate(outlines):
            ax.plot(outline[:, 0], outline[:, 1], color=str(shade), linewidth=1.0,
                    label=label if k == 0 else None, gid=f"pose:{label}")
    ax.plot(data.target_xy_mm[:, 0], data.target_xy_mm[:, 1], "o", color="black", markersize=3,
            label="target", gid="target")
    ax.plot(data.predicted_xy_mm[:, 0], data.predicted_xy_mm[:, 1], "-", color="#c0392b",
            linewidth=2, label="predicted (printed infill)", gid="predicted")
    ax.plot(data.designed_xy_mm[:, 0], data.designed_xy_mm[:, 1], "--", color="#27ae60",
            linewidth=1, label="predicted (designed stiffness)", gid="designed")
    _hysteresis(ax, data)
    _ellipses(ax, data.ellipses)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{data.title}: fingertip path ({data.method})")
    if data.errors_text:
        ax.text(0.01, 0.01, data.errors_text, transform=ax.transAxes, fontsize=7, va="bottom",
                gid="errors")
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, linewidth=0.3)
    return figure


def _hysteresis(ax, data: ReportData) -> None:
    """The extending branch and the band between it and the flexing (printed) path."""
    if data.extending_xy_mm is None:
        return
    inside = np.all(np.isfinite(data.extending_xy_mm), axis=1)
    if not np.any(inside):
        return
    back = data.extending_xy_mm[inside]
    if not np.allclose(back, data.predicted_xy_mm[inside], atol=1e-9):
        band = np.vstack([data.predicted_xy_mm[inside], back[::-1]])
        ax.fill(band[:, 0], band[:, 1], color="#c0392b", alpha=0.15, linewidth=0,
                label="hysteresis band (friction)", gid="hysteresis")
    ax.plot(back[:, 0], back[:, 1], ":", color="#8e44ad", linewidth=1.5,
            label="predicted, letting the tendon out", gid="extending")


def _ellipses(ax, ellipses) -> None:
    """The tolerance analysis's 95 % fingertip ellipse at each target sample."""
    from matplotlib.patches import Ellipse

    for k, (centre, axes, angle) in enumerate(ellipses):
        ax.add_patch(Ellipse(tuple(centre), 2 * axes[0], 2 * axes[1], angle=float(np.degrees(angle)),
                             fill=False, edgecolor="#2c3e50", linewidth=0.6,
                             label="95 % tolerance ellipse" if k == 0 else None, gid=f"ellipse:{k}"))


def stiffness_figure(data: ReportData):
    """Per-joint stiffness as bars, the printed infill on each, routing by colour."""
    figure, ax = _figure()
    joints = np.arange(1, len(data.stiffness_nmm_per_rad) + 1)
    colours = [ROUTING_COLOURS[r] for r in data.routing]
    bars = ax.bar(joints, data.stiffness_nmm_per_rad, color=colours, gid="stiffness")
    ax.plot(joints, data.stiffness_quantised_nmm_per_rad, "_", color="black", markersize=20,
            markeredgewidth=2, label="printed (quantised infill)", gid="quantised")
    for bar, infill, routing in zip(bars, data.infill_pct, data.routing):
        ax.annotate(f"{infill:g} %\n{routing.label}", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                    xytext=(0, 3), textcoords="offset points", ha="center", va="bottom", fontsize=8)
    for routing, colour in ROUTING_COLOURS.items():
        ax.bar([0], [0], color=colour, label=routing.label)
    ax.set_xlim(0.4, len(joints) + 0.6)
    ax.set_xticks(joints)
    ax.set_xlabel("joint (proximal to distal)")
    ax.set_ylabel("stiffness (N·mm/rad)")
    ax.set_title(f"{data.title}: joint stiffness and infill")
    ax.margins(y=0.2)
    ax.legend(fontsize=8)
    return figure


def per_sample_figure(data: ReportData):
    """Per-sample stiffness of every joint against the actuation (the paper's Figs. 5 and 6)."""
    figure, ax = _figure()
    for i in range(data.per_sample_nmm_per_rad.shape[1]):
        label = f"joint {i + 1}"
        if data.spread_cv is not None:
            label += f": CV {data.spread_cv[i]:.2g}, {int(data.samples_left_out[i])} left out"
        ax.plot(data.per_sample_force_n, data.per_sample_nmm_per_rad[:, i], "-o", markersize=2,
                label=label, gid=f"joint:{i + 1}")
    ax.set_xlabel("tendon force (N)")
    ax.set_ylabel("stiffness per sample, eq. (9) consistent form (N·mm/rad)")
    ax.set_title(f"{data.title}: per-sample stiffness ({data.method})")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(True, linewidth=0.3)
    return figure


def tracking_error_figure(data: ReportData):
    """Distance between the predicted and the target fingertip along the path."""
    figure, ax = _figure()
    steps = np.linalg.norm(np.diff(data.target_xy_mm, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    ax.plot(along, data.error_mm, "-o", markersize=3, color="#c0392b",
            label="printed (quantised infill)", gid="error")
    ax.plot(along, data.designed_error_mm, "--", color="#27ae60", label="designed stiffness",
            gid="designed_error")
    if data.extending_error_mm is not None and np.any(np.isfinite(data.extending_error_mm)):
        ax.plot(along, data.extending_error_mm, ":", color="#8e44ad",
                label="printed, letting the tendon out", gid="extending_error")
    if data.errors_text:
        ax.set_title(f"{data.title}: tracking error\n{data.errors_text}", fontsize=9)
    ax.set_xlabel("distance along the target path (mm)")
    ax.set_ylabel("fingertip error (mm)")
    if not data.errors_text:
        ax.set_title(f"{data.title}: tracking error")
    ax.legend(fontsize=8)
    ax.grid(True, linewidth=0.3)
    return figure


def grasp_figure(data: ReportData):
    """The fingertip's push on an object held at each grasp sample, against tendon force."""
    figure, ax = _figure()
    for sample, force, magnitude, direction in data.grasps:
        label = f"held at sample {sample}"
        if len(force):
            label += f": {magnitude[-1]:.3g} N at {direction[-1]:.0f}° at {force[-1]:.3g} N"
        ax.plot(force, magnitude, "-o", markersize=3, label=label, gid=f"grasp:{sample}")
    ax.set_xlabel("tendon force (N)")
    ax.set_ylabel("contact force on the object (N)")
    ax.set_title(f"{data.title}: grasp force (direction from +x toward +y)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, linewidth=0.3)
    return figure


def report_figures(data: ReportData) -> dict:
    """The report's figures by file stem."""
    figures = {"fingertip-path": fingertip_path_figure(data), "stiffness": stiffness_figure(data),
               "tracking-error": tracking_error_figure(data)}
    if data.per_sample_nmm_per_rad is not None:
        figures["per-sample-stiffness"] = per_sample_figure(data)
    if data.grasps:
        figures["grasp-force"] = grasp_figure(data)
    return figures


def figure_bytes(figure, fmt: str) -> bytes:
    """A figure as deterministic PNG or SVG bytes."""
    import matplotlib

    buffer = io.BytesIO()
    metadata = {"Software": None} if fmt == "png" else {"Date": None, "Creator": None}
    with matplotlib.rc_context({"svg.hashsalt": "fabgen", "svg.fonttype": "path"}):
        figure.savefig(buffer, format=fmt, dpi=DPI, metadata=metadata)
    return buffer.getvalue()


def trajectory_csv(data: ReportData, angle_rad: np.ndarray) -> bytes:
    """Per sample: force, target and predicted fingertip, and the joint angles."""
    n = angle_rad.shape[1]
    header = ["f_n", "x_mm", "y_mm", "x_pred_mm", "y_pred_mm"] + [f"q{i + 1}_rad" for i in range(n)]
    lines = [",".join(header)]
    for k in range(len(data.force_n)):
        values = [data.force_n[k], *data.target_xy_mm[k], *data.predicted_xy_mm[k], *angle_rad[k]]
        lines.append(",".join(f"{v:.9g}" for v in values))
    return ("\n".join(lines) + "\n").encode("utf-8")


def export_report(data: ReportData, angle_rad: np.ndarray) -> dict[str, bytes]:
    """Every report file by name: each figure as PNG and SVG, and ``trajectory.csv``."""
    files = {}
    for stem, figure in report_figures(data).items():
        for fmt in ("png", "svg"):
            files[f"{stem}.{fmt}"] = figure_bytes(figure, fmt)
    files["trajectory.csv"] = trajectory_csv(data, angle_rad)
    return files

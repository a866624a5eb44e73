"""Checks of one joint: the flexure's fit in both pockets, and the links' motion up to the largest angle."""

from __future__ import annotations

import math

import numpy as np

from ..enums import Side
from .model import CONTACT_VOLUME_MM3, FIT_TOLERANCE_MM, FingerPart

#: how far past the hulls' first touch the real meshes must overlap (rad): on the template the
#: links share 0.064 mm³ at +0.01 rad, 60 times CONTACT_VOLUME_MM3
TOUCH_CONFIRM_RAD = 0.01


def _pocket_size(part: FingerPart, proximal: bool) -> tuple[float, float, float]:
    """Measured (thickness, width, depth) of a link's flexure pocket."""
    from ..geometry.measure import free_distances_mm

    x_face = 0.0 if proximal else part.shape.length_mm
    inward = 1.0 if proximal else -1.0
    into = min(0.5, part.shape.pocket_depth_mm / 2)  # inside even the shallowest pocket
    centre = (x_face + inward * into, 0.0, 0.0)
    rays = ((0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (inward, 0, 0))
    up, down, left, right, ahead = free_distances_mm(part.vertices, part.faces, centre, rays)
    return up + down, left + right, into + ahead


def fit_check(flexure: FingerPart, links: tuple[FingerPart, FingerPart]) -> tuple:
    lo, hi = flexure.vertices.min(axis=0), flexure.vertices.max(axis=0)
    thickness, width = hi[1] - lo[1], hi[2] - lo[2]
    tab = ((hi[0] - lo[0]) - flexure.shape.length_mm) / 2
    worst, measured = 0.0, []
    for link, proximal in ((links[0], False), (links[1], True)):
        pt, pw, pd = _pocket_size(link, proximal)
        clearance = link.shape.pocket_clearance_mm  # each link's pockets follow its own module
        gaps = ((pt - thickness) / 2, (pw - width) / 2, pd - tab)
        measured.append(f"{link.stem}: " + "/".join(f"{g:.3f}" for g in gaps))
        worst = max(worst, max(abs(g - clearance) for g in gaps))
    clearances = sorted({f"{link.shape.pocket_clearance_mm:g}" for link in links})
    return ("fit.pocket", worst <= FIT_TOLERANCE_MM,
            "clearance thickness/width/depth " + "; ".join(measured) + " mm",
            f"{' and '.join(clearances)} ± {FIT_TOLERANCE_MM:g} mm", {"worst_deviation_mm": worst})


def relative_pose(link_length_mm: float, flexure_length_mm: float, angle_rad) -> np.ndarray:
    """Pose(s) of the distal link in the proximal link's frame, the flexure an arc (eq. 10's model).

    One 4 × 4 transform for a scalar angle, a stack of them for an array.
    """
    from ..mechanics.chain import arc_chord_mm

    q = np.asarray(angle_rad, dtype=float)
    dx, dy = arc_chord_mm(q, flexure_length_mm)
    c, s = np.cos(q), np.sin(q)
    pose = np.zeros(q.shape + (4, 4))
    pose[..., 0, 0], pose[..., 0, 1], pose[..., 1, 0], pose[..., 1, 1] = c, -s, s, c
    pose[..., 0, 3], pose[..., 1, 3] = link_length_mm + dx, dy
    pose[..., 2, 2] = pose[..., 3, 3] = 1.0
    return pose


def _contact_mm3(proximal: FingerPart, distal: FingerPart, flexure_length_mm: float,
                 angle_rad: float) -> float:
    from ..geometry.measure import moved, overlap_volume_mm3

    pose = relative_pose(proximal.shape.length_mm, flexure_length_mm, angle_rad)
    return overlap_volume_mm3(proximal.solid, moved(distal.solid, pose))


def _bisect_touch(proximal: FingerPart, distal: FingerPart, flexure_length_mm: float, side: int,
                  lo: float, hi: float = math.pi, iterations: int = 18) -> float:
    """First angle in (lo, hi] where the meshes share more than CONTACT_VOLUME_MM3, by booleans."""
    def touching(theta: float) -> bool:
        return _contact_mm3(proximal, distal, flexure_length_mm, side * theta) > CONTACT_VOLUME_MM3

    grid = np.linspace(lo, hi, 9)[1:]
    first = next((i for i, theta in enumerate(grid) if touching(theta)), None)
    if first is None:
        return float("inf")
    a, b = (grid[first - 1] if first else lo), grid[first]
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        a, b = (a, mid) if touching(mid) else (mid, b)
    return float(b)


def touch_angle_rad(proximal: FingerPart, distal: FingerPart, flexure_length_mm: float,
                    side: int) -> float:
    """Smallest |q| (bending toward ``side``) at which the two links touch; inf when below π they do not.

    The outlines' hulls give the angle without a boolean
    (:func:`fabgen.geometry.contact.first_touch_angle_rad`); one boolean of the
    real meshes just past it confirms it. Where the meshes do not touch there
    (a notch the hull spans), the booleans bisect the rest of the range.
    """
    from ..geometry.contact import first_touch_angle_rad

    length = proximal.shape.length_mm
    touch = first_touch_angle_rad(proximal.hull_xy, distal.hull_xy,
                                  lambda q: relative_pose(length, flexure_length_mm, q), side)
    if not math.isfinite(touch):
        return touch
    confirm = min(touch + TOUCH_CONFIRM_RAD, math.pi)
    if _contact_mm3(proximal, distal, flexure_length_mm, side * confirm) > CONTACT_VOLUME_MM3:
        return touch
    return _bisect_touch(proximal, distal, flexure_length_mm, side, touch)


def motion_check(proximal: FingerPart, distal: FingerPart, flexure: FingerPart, side: Side,
                 angles: np.ndarray) -> tuple:
    largest = float(angles[np.argmax(np.abs(angles))])
    l = flexure.shape.length_mm
    contact = _contact_mm3(proximal, distal, l, largest)
    touch = touch_angle_rad(proximal, distal, l, side)
    return ("motion.collision", contact <= CONTACT_VOLUME_MM3,
            f"at {abs(largest):.3f} rad the links share {contact:.3g} mm³; they touch at "
            + (f"{touch:.3f} rad (margin {touch - abs(largest):.3f} rad)" if math.isfinite(touch)
               else "no angle below π"),
            f"<= {CONTACT_VOLUME_MM3:g} mm³ at the largest predicted angle",
            {"largest_angle_rad": abs(largest), "contact_mm3": contact,
             "touch_angle_rad": touch, "margin_rad": touch - abs(largest)})

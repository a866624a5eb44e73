"""Synthetic photos of a coupon's two marker pads: rendered with OpenCV at a known angle, then seen
through a tilted camera (a homography), blurred and noisy."""

from __future__ import annotations

import math

import numpy as np

from fabgen.export.aruco import CELLS, QUIET_CELLS, marker_cells
from optional import missing

PHOTO_EXTRA = "the photo route needs the optional extra fabgen[photo] (opencv-python-headless)"


def require_cv2():
    """OpenCV, or a skip with the reason; under ``CI=true`` (which installs the extra) a failure."""
    try:
        import cv2
    except ImportError:
        missing(PHOTO_EXTRA, module_level=True)
    return cv2


PX_PER_MM = 10.0
LEVER_MM = 30.0  # from the flexure's end to the lever marker's centre


def _marker_image(marker_id: int, px_per_cell: int = 40) -> np.ndarray:
    cells = np.pad(marker_cells(marker_id), QUIET_CELLS, constant_values=1)
    return (np.kron(cells, np.ones((px_per_cell, px_per_cell), np.uint8)) * 255).astype(np.uint8)


def _paste(cv2, plane: np.ndarray, marker_id: int, centre_mm, theta_deg: float, marker_mm: float) -> None:
    image = _marker_image(marker_id)
    n = image.shape[0]
    scale = marker_mm * (CELLS + 2 * QUIET_CELLS) / CELLS * PX_PER_MM / n
    t = math.radians(theta_deg)
    affine = np.array([[math.cos(t), -math.sin(t), 0.0], [math.sin(t), math.cos(t), 0.0]]) * scale
    affine[:, 2] = np.asarray(centre_mm) * PX_PER_MM - affine[:, :2] @ [n / 2, n / 2]
    size = plane.shape[::-1]
    warped = cv2.warpAffine(image, affine, size, flags=cv2.INTER_AREA)
    mask = cv2.warpAffine(np.full_like(image, 255), affine, size, flags=cv2.INTER_AREA) / 255.0
    plane[:] = np.round(plane * (1 - mask) + warped * mask).astype(np.uint8)


def render(angle_deg: float, tilt_deg=(12.0, -8.0), blur_px: float = 1.2, noise: float = 6.0, seed: int = 0,
           size=(1600, 1200), markers=(0, 1), marker_mm: float = 12.0, focal_px: float = 1800.0) -> np.ndarray:
    """A grey photo: the clamp's marker upright, the lever's turned clockwise by ``angle_deg``.

    The camera is turned about the image's x and y axes by ``tilt_deg`` (a
    pure rotation, homography ``K R K^-1``, recentred on the coupon).
    """
    import cv2

    rng = np.random.default_rng(seed)
    width, height = size
    plane = np.full((height, width), 190, np.uint8)
    pivot = np.array([width / 2 / PX_PER_MM - 12, height / 2 / PX_PER_MM - 8])
    _paste(cv2, plane, markers[0], pivot - [14.0, 0.0], 0.0, marker_mm)
    t = math.radians(angle_deg)
    _paste(cv2, plane, markers[1], pivot + LEVER_MM * np.array([math.cos(t), math.sin(t)]), angle_deg, marker_mm)
    ax, ay = np.radians(tilt_deg)
    k = np.array([[focal_px, 0, width / 2], [0, focal_px, height / 2], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
    homography = k @ ry @ rx @ np.linalg.inv(k)
    centre = homography @ [width / 2, height / 2, 1.0]
    homography = np.array([[1, 0, width / 2 - centre[0] / centre[2]],
                           [0, 1, height / 2 - centre[1] / centre[2]], [0, 0, 1]]) @ homography
    photo = cv2.warpPerspective(plane, homography, size, flags=cv2.INTER_LINEAR, borderValue=110)
    photo = cv2.GaussianBlur(photo, (0, 0), blur_px)
    return np.clip(photo + rng.normal(0, noise, photo.shape), 0, 255).astype(np.uint8)

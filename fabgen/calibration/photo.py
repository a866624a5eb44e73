"""``fabgen calibrate photo``: the lever's angle from a photo of the coupon's two ArUco markers.

Needs the optional extra ``fabgen[photo]`` (``opencv-python-headless``),
imported here only. Each coupon carries markers ``2 i`` (clamp) and ``2 i + 1``
(lever) of ``DICT_4X4_50`` on two pads in one plane. Per photo:

1. OpenCV's ArUco detector finds the markers, corners refined to sub-pixel.
2. The clamp marker's four corners give the homography from the pads' plane
   to the image (the clamp's square is the unit square), so perspective
   (a photo not quite square-on) is undone in that plane.
3. The lever marker's corners, mapped back into the plane, are fitted by a
   rotation, scale and shift (Umeyama's closed form); the rotation is the
   lever's angle relative to the clamp, positive when the lever turns
   clockwise in the photo, which is downward with the lever pointing right as
   the sheet asks. A tilt of the whole coupon cancels: both markers tilt.
4. The plane is then fitted to all eight corners (the lever's corners at the
   pose just found), and steps 3-4 repeat: the far marker's corners pin the
   perspective down better than the near one's alone.

An annotated copy of each photo (markers outlined, their x axes, the angle)
lets the user check what was measured.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design.reading import path_text
from ..errors import FieldError

MAX_IMAGE_BYTES = 64 * 1024 * 1024
MAX_IMAGE_PIXELS = 100_000_000
"""OpenCV refuses to decode larger images (``OPENCV_IO_MAX_IMAGE_PIXELS``), so a small file that
decompresses to gigabytes is refused before it is decoded."""
REFINEMENTS = 5
_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # OpenCV's corner order: TL TR BR BL


def _cv2():
    os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(MAX_IMAGE_PIXELS))
    try:
        import cv2
    except ImportError:
        raise FieldError("photo", "needs OpenCV: pip install 'fabgen[photo]' (opencv-python-headless)") from None
    return cv2


@dataclass(frozen=True)
class MarkerAngle:
    """One coupon seen in one photo."""

    clamp_marker: int
    lever_marker: int
    angle_deg: float
    clamp_corners_px: np.ndarray  # (4, 2)
    lever_corners_px: np.ndarray


def _similarity(source: np.ndarray, target: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Rotation (rad), scale and shift that best map ``source`` points onto ``target`` (Umeyama)."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    a, b = source - mu_s, target - mu_t
    cross = b.T @ a / len(a)
    u, sigma, vt = np.linalg.svd(cross)
    d = np.sign(np.linalg.det(u @ vt))
    rotation = u @ np.diag([1.0, d]) @ vt
    scale = float((sigma * [1.0, d]).sum() / (a * a).sum() * len(a))
    return math.atan2(rotation[1, 0], rotation[0, 0]), scale, mu_t - scale * rotation @ mu_s


def _to_plane(homography: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    h = np.linalg.inv(homography) @ np.column_stack([points_px, np.ones(len(points_px))]).T
    return (h[:2] / h[2]).T


def relative_angle_rad(clamp_px: np.ndarray, lever_px: np.ndarray) -> float:
    """The lever marker's rotation relative to the clamp marker, in their common plane (steps 2-4)."""
    cv2 = _cv2()
    homography, _ = cv2.findHomography(_SQUARE, clamp_px.astype(np.float64), 0)
    for _ in range(REFINEMENTS):
        theta, scale, shift = _similarity(_SQUARE, _to_plane(homography, lever_px))
        c, s = math.cos(theta), math.sin(theta)
        lever_plane = _SQUARE @ (scale * np.array([[c, -s], [s, c]])).T + shift
        homography, _ = cv2.findHomography(np.vstack([_SQUARE, lever_plane]),
                                           np.vstack([clamp_px, lever_px]).astype(np.float64), 0)
    theta, _, _ = _similarity(_SQUARE, _to_plane(homography, lever_px))
    return theta


def detect(image: np.ndarray) -> dict[int, np.ndarray]:
    """Every DICT_4X4_50 marker in a (grey or colour) image: id -> (4, 2) corners in pixels."""
    cv2 = _cv2()
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    parameters = cv2.aruco.DetectorParameters()
    parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), parameters)
    corners, ids, _ = detector.detectMarkers(grey)
    if ids is None:
        return {}
    return {int(i): np.asarray(c, dtype=np.float64).reshape(4, 2) for i, c in zip(ids.ravel(), corners)}


def marker_angles(image: np.ndarray) -> tuple[MarkerAngle, ...]:
    """Every coupon (a pair of markers 2 i, 2 i + 1) in the image, by clamp marker."""
    found = detect(image)
    out = []
    for clamp in sorted(k for k in found if k % 2 == 0 and k + 1 in found):
        angle = math.degrees(relative_angle_rad(found[clamp], found[clamp + 1]))
        out.append(MarkerAngle(clamp, clamp + 1, angle, found[clamp], found[clamp + 1]))
    return tuple(out)


def read_image(path: Path) -> np.ndarray:
    """A photo as a BGR array; one line naming the file when it cannot be read."""
    cv2 = _cv2()
    shown = path_text(Path(path))
    try:
        size = Path(path).stat().st_size
        if size > MAX_IMAGE_BYTES:
            raise FieldError(shown, f"has {size} bytes, more than the {MAX_IMAGE_BYTES} a photo may have")
        data = Path(path).read_bytes() if Path(path).is_file() else None
    except OSError as error:
        raise FieldError(shown, f"cannot read it ({error.strerror or error})") from None
    if data is None:
        raise FieldError(shown, "not a regular file")
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise FieldError(shown, "not an image OpenCV can read (or larger than "
                                f"{MAX_IMAGE_PIXELS // 1_000_000} megapixels)")
    return image


def annotated_png(image: np.ndarray, angles: tuple[MarkerAngle, ...], labels: tuple[str, ...]) -> bytes:
    """The photo with each marker outlined, both x axes drawn and the angle written by the lever."""
    cv2 = _cv2()
    canvas = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    thick = max(1, round(min(canvas.shape[:2]) / 400))
    for reading, label in zip(angles, labels):
        for corners, colour in ((reading.clamp_corners_px, (255, 128, 0)), (reading.lever_corners_px, (0, 0, 255))):
            cv2.polylines(canvas, [np.round(corners).astype(np.int32)], True, colour, thick, cv2.LINE_AA)
            centre = corners.mean(axis=0)
            axis = corners[1] - corners[0] + corners[2] - corners[3]
            end = centre + 0.75 * axis
            cv2.line(canvas, tuple(np.round(centre).astype(int)), tuple(np.round(end).astype(int)), colour,
                     thick, cv2.LINE_AA)
        where = tuple(np.round(reading.lever_corners_px.max(axis=0) + 5).astype(int))
        cv2.putText(canvas, f"{label} {reading.angle_deg:.2f} deg", where, cv2.FONT_HERSHEY_SIMPLEX,
                    0.4 * thick, (0, 0, 255), thick, cv2.LINE_AA)
    ok, png = cv2.imencode(".png", canvas)
    if not ok:
        raise FieldError("photo", "OpenCV could not encode the annotated image")
    return png.tobytes()


PHOTO_COLUMNS = ("image", "coupon_id", "clamp_marker", "lever_marker", "angle_deg")


def photo_files(images: list[Path], manifest=None) -> tuple[bytes, dict[str, bytes], tuple[tuple, ...]]:
    """The angle CSV, the annotated photos by file name, and the rows.

    ``manifest`` (a coupon manifest) names the coupon of each marker pair;
    without it ``coupon_id`` is empty. A photo where no pair is found is an
    error (nothing is written): retake it.
    """
    from ..export.calibration_table import export_csv

    by_marker = {c.markers[0]: c.id for c in manifest.stiffness} if manifest is not None else {}
    rows, annotated = [], {}
    for path in images:
        name = Path(path).name
        if "," in name or not name.isprintable():
            raise FieldError(path_text(Path(path)), "a photo's file name must hold no comma or control character")
        image = read_image(path)
        found = marker_angles(image)
        if not found:
            raise FieldError(path_text(Path(path)), "no coupon found: no pair of markers 2i, 2i+1 of "
                                                    "DICT_4X4_50 is visible (retake it square-on, both pads in view)")
        labels = tuple(by_marker.get(f.clamp_marker, f"#{f.clamp_marker}") for f in found)
        stem = Path(path).stem
        picture = next(f"{stem}{suffix}-angle.png" for suffix in [""] + [f"-{k}" for k in range(2, len(images) + 2)]
                       if f"{stem}{suffix}-angle.png" not in annotated)
        annotated[picture] = annotated_png(image, found, labels)
        rows += [(name, by_marker.get(f.clamp_marker), f.clamp_marker, f.lever_marker, round(f.angle_deg, 3))
                 for f in found]
    return export_csv(PHOTO_COLUMNS, rows, ("fabgen calibrate photo: the lever's angle relative to the clamp, "
                                            "degrees, positive downward",)), annotated, tuple(rows)

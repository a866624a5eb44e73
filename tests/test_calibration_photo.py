"""``fabgen calibrate photo``: the lever's angle from two ArUco markers, with perspective, blur and noise."""

import math
import os

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import SIXTH
from fabgen.calibration.photo import detect, marker_angles
from fabgen.cli import app
from photo_synthetic import render, require_cv2

cv2 = require_cv2()

runner = CliRunner()
ANGLES = (0.0, 4.0, 17.3, 35.0, 57.3, 72.0)
TILTS = ((0.0, 0.0), (12.0, -8.0), (-15.0, 10.0), (20.0, 15.0))


@pytest.mark.parametrize("tilt", TILTS)
@pytest.mark.parametrize("angle", ANGLES)
def test_the_angle_is_read_within_half_a_degree(angle, tilt):
    photo = render(angle, tilt_deg=tilt, seed=int(angle * 10) + int(tilt[0]) + 100)
    (found,) = marker_angles(photo)
    assert (found.clamp_marker, found.lever_marker) == (0, 1)
    assert found.angle_deg == pytest.approx(angle, abs=0.5)


def test_without_undoing_the_perspective_the_angle_would_be_off():
    """The image-plane angle between the markers' edges: what a protractor on the screen reads."""
    photo = render(35.0, tilt_deg=(25.0, 20.0), blur_px=0.8, noise=2.0)
    corners = detect(photo)
    edge = {k: c[1] - c[0] + c[2] - c[3] for k, c in corners.items()}
    naive = math.degrees(math.atan2(edge[1][1], edge[1][0]) - math.atan2(edge[0][1], edge[0][0]))
    (found,) = marker_angles(photo)
    assert abs(naive - 35.0) > 1.0 > abs(found.angle_deg - 35.0) * 4


def test_the_command_writes_the_angles_and_annotated_photos(tmp_path):
    folder = tmp_path / "coupons"
    assert runner.invoke(app, ["calibrate", "coupons", str(SIXTH), "--out", str(folder), "-q"]).exit_code == 0
    cv2.imwrite(str(tmp_path / "a.png"), render(20.0, markers=(0, 1)))
    cv2.imwrite(str(tmp_path / "b.jpg"), render(45.0, markers=(2, 3), seed=4))
    done = runner.invoke(app, ["calibrate", "photo", str(tmp_path / "a.png"), str(tmp_path / "b.jpg"),
                               "--coupons", str(folder), "--out", str(tmp_path / "angles.csv")])
    assert done.exit_code == 0, done.output
    lines = (tmp_path / "angles.csv").read_text().splitlines()
    assert lines[1] == "image,coupon_id,clamp_marker,lever_marker,angle_deg"
    rows = [line.split(",") for line in lines[2:]]
    assert [(r[0], r[1], r[2], r[3]) for r in rows] == [("a.png", "k20-1", "0", "1"), ("b.jpg", "k20-2", "2", "3")]
    assert float(rows[0][4]) == pytest.approx(20.0, abs=0.5) and float(rows[1][4]) == pytest.approx(45.0, abs=0.5)
    annotated = sorted(os.listdir(tmp_path / "angles-annotated"))
    assert annotated == ["a-angle.png", "b-angle.png"]
    picture = cv2.imread(str(tmp_path / "angles-annotated" / "a-angle.png"))
    assert picture.shape[:2] == (1200, 1600) and picture.ndim == 3
    assert done.stdout.splitlines()[0].startswith("a.png: k20-1: 20.")


@pytest.mark.parametrize("content,message", [
    (None, "no coupon found: no pair of markers"),
    (b"not an image", "not an image OpenCV can read"),
])
def test_a_photo_without_markers_or_not_an_image_is_one_line_and_exit_2(tmp_path, content, message):
    path = tmp_path / "p.png"
    if content is None:
        cv2.imwrite(str(path), np.full((300, 400), 200, np.uint8))
    else:
        path.write_bytes(content)
    done = runner.invoke(app, ["calibrate", "photo", str(path), "--out", str(tmp_path / "angles.csv")])
    assert done.exit_code == 2 and done.stderr.startswith(f"error: {path}: {message}"), done.stderr
    assert done.stderr.count("\n") == 1 and not (tmp_path / "angles.csv").exists()

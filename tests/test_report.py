"""Issue 4 end to end: fingertip targets from the CLI, both methods, the report and its data."""

import csv
import io
import json
import struct
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.export.report import DPI, FIGSIZE_IN, report_figures
from fabgen.drawing import report_data
from fabgen.manifest import read_manifest
from fabgen.pipeline import build, report

from conftest import TEMPLATES

CURL = TEMPLATES / "fingertip-curl.yaml"
FIRST = TEMPLATES / "fingertip-first-synergy.yaml"
runner = CliRunner()


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def both(tmp_path_factory, design_copy_module):
    """The fingertip template built from the CLI with the fit and with the paper's method."""
    out = tmp_path_factory.mktemp("out")
    paper = design_copy_module(FIRST, {"design_method: fit": "design_method: paper",
                                       "name: fingertip-first-synergy": "name: paper"})
    results = {}
    for method, path, name in (("fit", FIRST, "fingertip-first-synergy"), ("paper", paper, "paper")):
        result = runner.invoke(app, ["build", str(path), "--out", str(out), "--quiet"])
        assert result.exit_code == 0, result.output
        folder = out / name / "sixth"
        results[method] = (folder, json.loads((folder / "manifest.json").read_text()))
    return results


def test_a_path_constant_stiffness_cannot_follow_gets_a_warning(tmp_path):
    result = runner.invoke(app, ["build", str(CURL), "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    assert "warning: curl: constant stiffness cannot follow this fingertip path" in result.output
    manifest = json.loads((tmp_path / "fingertip-curl" / "curl" / "manifest.json").read_text())
    rms = manifest["metrics"]["before_quantisation"]["rms_error_mm"]
    assert f"{rms:.3g} mm RMS" in manifest["warnings"][0]
    assert (tmp_path / "fingertip-curl" / "curl" / "report" / "fingertip-path.svg").is_file()


def test_papers_method_refuses_a_ratio_span_beyond_the_material(design_copy_module, tmp_path):
    paper = design_copy_module(CURL, {"design_method: fit": "design_method: paper"})
    result = runner.invoke(app, ["build", str(paper), "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 2
    assert "fingers[0]: stiffness ratios span 14.1x (joint 4 to joint 1)" in result.output


@pytest.fixture(scope="module")
def design_copy_module(tmp_path_factory):
    import shutil
    folder = tmp_path_factory.mktemp("designs")

    def make(template, replace):
        for csv_file in TEMPLATES.glob("*.csv"):
            shutil.copy(csv_file, folder / csv_file.name)
        text = template.read_text()
        for old, new in replace.items():
            assert old in text
            text = text.replace(old, new)
        path = folder / "design.yaml"
        path.write_text(text)
        return path

    return make


def test_fit_beats_the_papers_method_on_the_template(both):
    fit = both["fit"][1]["metrics"]["before_quantisation"]["rms_error_mm"]
    paper = both["paper"][1]["metrics"]["before_quantisation"]["rms_error_mm"]
    print(f"fingertip-first-synergy template: fit RMS {fit:.3g} mm, paper's method RMS {paper:.3g} mm")
    assert fit <= paper and fit < 0.01
    assert both["fit"][1]["design_method"]["method"] == "fit"
    assert both["paper"][1]["design_method"]["method"] == "paper"
    assert max(both["paper"][1]["design_method"]["ik"]["residual_mm"]) < 1e-6
    assert both["paper"][1]["design_method"]["fit"] is None and both["fit"][1]["design_method"]["ik"] is None


def test_report_files_exist_with_the_expected_size(both):
    for method, (folder, _) in both.items():
        names = sorted(p.name for p in (folder / "report").iterdir())
        expected = ["fingertip-path", "stiffness", "tracking-error", "grasp-force"] + \
            (["per-sample-stiffness"] if method == "paper" else [])
        for stem in expected:
            png = (folder / "report" / f"{stem}.png").read_bytes()
            assert png_size(png) == (FIGSIZE_IN[0] * DPI, FIGSIZE_IN[1] * DPI)
            svg = ET.fromstring((folder / "report" / f"{stem}.svg").read_bytes())
            assert svg.tag.endswith("svg")
        assert "trajectory.csv" in names and len(names) == 2 * len(expected) + 1


def line(figure, gid):
    (found,) = [l for l in figure.axes[0].lines if l.get_gid() == gid]
    return np.asarray(found.get_xydata())


def test_plotted_data_is_the_manifests(both):
    for method, (folder, manifest) in both.items():
        figures = report_figures(report_data(read_manifest((folder / "manifest.json").read_bytes())))
        prediction = manifest["prediction"]
        path = figures["fingertip-path"]
        assert np.allclose(line(path, "target"), prediction["target_fingertip_mm"])
        assert np.allclose(line(path, "predicted"), prediction["fingertip_mm"])
        assert np.allclose(line(path, "designed"), prediction["designed_fingertip_mm"])
        # the drawn finger at full force ends at the predicted fingertip
        poses = [l for l in path.axes[0].lines if (l.get_gid() or "").startswith("pose:")]
        last_link = np.asarray(poses[-1].get_xydata())
        tip = np.asarray(prediction["fingertip_mm"][-1])
        assert np.min(np.linalg.norm(last_link - tip, axis=1)) <= 8.0 + 1e-6  # a corner, H/2 away
        bars = figures["stiffness"].axes[0].patches
        heights = [b.get_height() for b in bars][: len(manifest["joints"])]
        assert np.allclose(heights, [j["stiffness_nmm_per_rad"] for j in manifest["joints"]])
        labels = [t.get_text() for t in figures["stiffness"].axes[0].texts]
        assert [l.split(" %")[0] for l in labels] == [f"{j['infill_pct']:g}" for j in manifest["joints"]]
        error = figures["tracking-error"]
        assert np.allclose(line(error, "error")[:, 1], prediction["error_mm"])
        (grasp,) = manifest["loads"]["grasps"]
        drawn = line(figures["grasp-force"], f"grasp:{grasp['sample']}")
        assert np.allclose(drawn, np.stack([grasp["tendon_force_n"], grasp["magnitude_n"]], axis=1))
        if method == "paper":
            per_sample = np.array(prediction["per_sample_stiffness_nmm_per_rad"], dtype=float)
            assert np.allclose(line(figures["per-sample-stiffness"], "joint:1")[:, 1], per_sample[:, 0],
                               equal_nan=True)
            legend = [t.get_text() for t in figures["per-sample-stiffness"].axes[0].get_legend().get_texts()]
            spread = manifest["joints"][0]["stiffness_spread"]
            assert legend[0] == (f"joint 1: CV {spread['cv']:.2g}, "
                                 f"{spread['samples_left_out']} left out")


def test_trajectory_csv_and_metrics(both):
    for folder, manifest in both.values():
        rows = list(csv.DictReader(io.StringIO((folder / "report" / "trajectory.csv").read_text())))
        prediction = manifest["prediction"]
        assert len(rows) == len(prediction["force_n"])
        assert list(rows[0])[:5] == ["f_n", "x_mm", "y_mm", "x_pred_mm", "y_pred_mm"]
        assert np.allclose([float(r["x_pred_mm"]) for r in rows], np.array(prediction["fingertip_mm"])[:, 0])
        assert np.allclose([float(r["q7_rad"]) for r in rows], np.array(prediction["joint_angles_rad"])[:, 6])
        for when in ("before_quantisation", "after_quantisation"):
            assert set(manifest["metrics"][when]) == {"rms_error_mm", "max_error_mm", "end_error_mm"}
        errors = np.array(prediction["error_mm"])
        after = manifest["metrics"]["after_quantisation"]
        assert after["rms_error_mm"] == pytest.approx(np.sqrt(np.mean(errors**2)), rel=1e-9)
        assert after["end_error_mm"] == pytest.approx(errors[-1], rel=1e-9)


def test_fabgen_report_redraws_the_same_bytes_from_the_manifest(both):
    folder, _ = both["paper"]
    before = {p.name: p.read_bytes() for p in (folder / "report").iterdir()}
    (folder / "report" / "stiffness.png").unlink()
    result = runner.invoke(app, ["report", str(folder.parent)])
    assert result.exit_code == 0, result.output
    after = {p.name: p.read_bytes() for p in (folder / "report").iterdir()}
    assert after == before


def test_report_on_request_for_a_joint_trajectory_finger(tmp_path):
    result = build(TEMPLATES / "soft-sixthfinger.yaml", tmp_path)
    assert not (result.out_dir / "sixth" / "report").exists()  # default: fingertip targets only
    written = report(result.out_dir)
    assert {p.name for p in written} >= {"fingertip-path.png", "per-sample-stiffness.svg"}


def test_report_of_a_folder_without_manifest_exits_2(tmp_path):
    assert runner.invoke(app, ["report", str(tmp_path)]).exit_code == 2


def test_papers_method_warns_when_it_misses_the_path(both):
    _, manifest = both["paper"]
    rms = manifest["metrics"]["before_quantisation"]["rms_error_mm"]
    assert rms > 1.89  # 1 % of the 189 mm finger
    assert any(w.startswith(f"the paper's method misses the target by {rms:.3g} mm RMS")
               for w in manifest["warnings"])
    # the fit tracks exactly; it only says that another routing tracks within 0.01 mm too
    assert [w for w in both["fit"][1]["warnings"] if "does not determine the routing" not in w] == []

"""The build's tolerance gate, the fixed-force fit's absolute bounds, and the report's new layers."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.design import load_design, parse_design
from fabgen.errors import DesignError, ToleranceExceeded
from fabgen.materials.mapping import stiffness_at
from fabgen.mechanics.fit import fit_stiffness
from fabgen.mechanics.scale import ScaleMode
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.pipeline import build
from fabgen.solution import finger_chain, solve_finger

from conftest import SIXTH, TEMPLATES

runner = CliRunner()


def test_the_tolerance_field_is_read():
    text = SIXTH.read_text().replace("joint_trajectory: first-synergy.csv",
                                     "joint_trajectory: first-synergy.csv\n      tolerance_mm: 0.05")
    assert parse_design(text, SIXTH).fingers[0].tolerance_mm == 0.05
    assert load_design(SIXTH).fingers[0].tolerance_mm is None
    with pytest.raises(DesignError, match=r"fingers\[0\]\.target\.tolerance_mm: must be from 0\.01 to 500 mm"):
        parse_design(text.replace("tolerance_mm: 0.05", "tolerance_mm: -1"), SIXTH)
    with pytest.raises(DesignError, match="must give exactly one of"):
        parse_design(text.replace("      joint_trajectory: first-synergy.csv\n", ""), SIXTH)


def test_a_printed_finger_outside_its_tolerance_fails_the_build_and_writes_nothing(design_copy, tmp_path):
    path = design_copy(SIXTH, {"joint_trajectory: first-synergy.csv":
                               "joint_trajectory: first-synergy.csv\n      tolerance_mm: 0.01"})
    out = tmp_path / "out"
    result = runner.invoke(app, ["build", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output  # the printed finger misses by 0.0045 mm
    loose = design_copy(SIXTH, {"joint_trajectory: first-synergy.csv":
                                "joint_trajectory: first-synergy.csv\n      tolerance_mm: 0.01",
                                "infill_step_pct: 1": "infill_step_pct: 10"}, name="coarse.yaml")
    with pytest.raises(ToleranceExceeded) as error:
        build(loose, tmp_path / "other")
    assert not (tmp_path / "other").exists()
    message = str(error.value)
    assert message.startswith("fingers[0].target.tolerance_mm: the printed finger misses its target by ")
    assert message.endswith("mm RMS, more than the tolerance of 0.01 mm; nothing written")
    failed = runner.invoke(app, ["build", str(loose), "--out", str(tmp_path / "cli"), "--quiet"])
    assert failed.exit_code == 1 and "more than the tolerance of 0.01 mm" in failed.output
    assert not (tmp_path / "cli").exists()


def test_fixed_force_fits_inside_the_material_at_the_users_force():
    """Issue 11: a path a design makes at 0.9 N inside the material is fitted inside it at 0.9 N,
    not by another routing that needs another force the scale step then refuses."""
    design = load_design(SIXTH)
    finger = design.fingers[0]
    chain = finger_chain(finger)
    force = np.linspace(0.0, 0.9, 31)
    infill = np.array([20.0, 35.0, 50.0, 30.0, 60.0, 70.0, 90.0])
    table = design.material.table
    k = stiffness_at(table, infill, design.material.mapping)
    sides = np.array([1, 1, -1, 1, 1, 1, 1])
    tip = chain.tip_pose_mm(solve_joint_angles_rad(chain, k, sides, force))[0]
    fit = fit_stiffness(chain, tip, force / 0.9, k_range_nmm_per_rad=(4.693, 46.052), max_force_n=0.9)
    scaled = fit.window.scaling(ScaleMode.FIXED_FORCE, 0.9)  # the scale step accepts it
    assert np.all(scaled.stiffness_nmm_per_rad >= 4.693 * (1 - 1e-9))
    assert np.all(scaled.stiffness_nmm_per_rad <= 46.052 * (1 + 1e-9))
    assert fit.rms_error_mm < 0.01  # a hundredth of a millimetre: an exact path, within print noise
    free = fit_stiffness(chain, tip, force / 0.9, k_range_nmm_per_rad=(4.693, 46.052))
    print(f"\nfixed-force fit {fit.rms_error_mm:.2e} mm {fit.routing}; free {free.rms_error_mm:.2e} mm, "
          f"force {free.force_factor:.3g} x")


def test_the_report_draws_the_hysteresis_band_and_the_ellipses(design_copy, tmp_path):
    path = design_copy(TEMPLATES / "fingertip-first-synergy.yaml",
                       {"tendon:  {offset_mm: 6,": "tendon:  {friction: {mu: 0.05}, offset_mm: 6,"})
    result = build(path, tmp_path / "out", report=True)
    folder = result.out_dir / "sixth"
    svg = (folder / "report" / "fingertip-path.svg").read_text()
    for gid in ("hysteresis", "extending", "ellipse:20", "errors"):
        assert f'id="{gid}' in svg, gid
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["tolerance"]["samples"] == 200 and len(manifest["tolerance"]["ellipses"]) == 41
    assert manifest["metrics"]["extending"]["rms_error_mm"] > manifest["metrics"]["after_quantisation"]["rms_error_mm"]
    from fabgen.drawing import errors_text
    from fabgen.manifest import read_manifest

    text = errors_text(read_manifest((folder / "manifest.json").read_bytes()))
    assert text.startswith("RMS / max fingertip error: continuous ") and ", extending " in text

"""Stage 1 of a build: one chain per finger, the fit's own results, errors under the finger's field."""

import os
import subprocess
import sys

import numpy as np
import pytest

from fabgen.design import load_design
from fabgen.enums import DesignMethod, InfillMapping, TendonModel
from fabgen.errors import SolveError
from fabgen.mechanics.path import FingertipTarget, tracking_error
from fabgen.solution import finger_chain, solve_finger

from conftest import ROOT, SIXTH, TEMPLATES

FIRST = TEMPLATES / "fingertip-first-synergy.yaml"


def solved(path):
    design = load_design(path)
    return solve_finger(design, design.fingers[0])


def test_the_fingers_chain_is_built_once_from_its_modules():
    design = load_design(SIXTH)
    finger = design.fingers[0]
    chain = finger_chain(finger)
    assert chain.n_joints == 7 and chain.model is TendonModel.EXACT
    assert np.array_equal(chain.flexure_length_mm, [m.flexure.length_mm for m in finger.modules])
    assert np.array_equal(chain.offset_mm, [m.tendon.offset_mm for m in finger.modules])
    assert np.array_equal(chain.link_length_mm, [m.link.length_mm for m in finger.modules])
    assert chain.length_mm == finger.rest_fingertip_mm[0]
    solution = solve_finger(design, finger)
    assert solution.method is DesignMethod.JOINT_TRAJECTORY
    assert solution.infill.mapping is InfillMapping.PCHIP
    assert np.allclose(solution.target_fingertip_mm,
                       solution.chain.tip_pose_mm(finger.target.angle_rad)[0])


def test_a_fit_design_is_what_the_fit_returned(design_copy):
    s = solved(FIRST)
    fit = s.fit
    assert s.method is DesignMethod.FIT
    assert s.stiffness is fit.design  # eq. (9) along the fitted motion, not re-solved
    assert s.designed.angle_rad is fit.tracking.angle_rad
    assert s.designed.rms_error_mm == fit.rms_error_mm
    assert s.scaling.factor == fit.force_factor  # fit-material: the fit's own window
    assert np.array_equal(s.stiffness_nmm_per_rad, fit.stiffness_nmm_per_rad)
    # the quantised finger is checked against the same target at the scaled forces
    again = tracking_error(s.chain, s.infill.stiffness_quantised_nmm_per_rad, s.stiffness.sides,
                           FingertipTarget.of(s.target_fingertip_mm, s.force_n))
    assert np.array_equal(again.error_mm, s.quantised.error_mm)

    fixed = solved(design_copy(FIRST, {"actuation: {scale: fit-material}":
                                       "actuation: {scale: fixed-force, max_force_n: 0.9}"}))
    assert fixed.scaling.factor == pytest.approx(0.9 / fixed.finger.target.force_n[-1])
    low, high = fixed.fit.window.factor_range
    assert low <= fixed.scaling.factor <= high
    assert np.allclose(fixed.stiffness_nmm_per_rad, fixed.scaling.factor * fixed.fit.fitted_nmm_per_rad)


def test_a_mechanics_error_names_the_finger_and_the_joint(design_copy, tmp_path):
    rows = ["f_n,q1,q2"] + [f"{f},0.0,{0.1 * f}" for f in np.linspace(0, 1, 5)]
    (tmp_path / "still.csv").write_text("\n".join(rows) + "\n")
    path = design_copy(SIXTH, {"first-synergy.csv": "still.csv", "modules: 7": "modules: 2"})
    with pytest.raises(SolveError) as info:
        solved(path)
    assert info.value.field == "fingers[0]" and info.value.joint == 1
    assert str(info.value) == ("fingers[0]: joint 1: does not move in the target trajectory: "
                               "its stiffness is undetermined")


def test_only_a_fit_imports_scipy():
    script = ("import sys\nfrom fabgen.pipeline import solve\nsolve(sys.argv[1])\n"
              "print('scipy' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for path, expected in ((SIXTH, "False"), (FIRST, "True")):
        out = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True,
                             text=True, env=env, check=True)
        assert out.stdout.strip() == expected, path.name

"""Designing with tendon friction (issue 11): eq. (9) and the fit on the flexing branch, the design
fields, each link's channel turning in the manifest, and mu = 0 giving today's finger exactly."""

import math
from functools import cache

import numpy as np
import pytest

from fabgen.design import load_design, parse_design
from fabgen.errors import DesignError
from fabgen.fabrication import finger_files
from fabgen.geometry.shapes import (LinkShape, channel_turning_rad, crossing_turning_rad,
                                    route_turning_rad, tendon_route_mm)
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.fit import fit_stiffness
from fabgen.mechanics.fitmodel import FitModel
from fabgen.mechanics.path import FingertipTarget
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.mechanics.stiffness import design_stiffness
from fabgen.solution import finger_chain, solve_finger

from conftest import SECOND, SIXTH

K = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
FRICTION = "tendon:  {friction: {mu: 0.15}, offset_mm: 6,"


def with_friction(path, mu: float = 0.15):
    text = path.read_text().replace("tendon:  {offset_mm: 6,", f"tendon:  {{friction: {{mu: {mu}}}, offset_mm: 6,")
    return parse_design(text, path)


@cache
def solved(name: str, mu: float | None):
    path = {"sixth": SIXTH, "second": SECOND}[name]
    design = load_design(path) if mu is None else with_friction(path, mu)
    return design, solve_finger(design, design.fingers[0])


def chain_with_friction():
    return Chain.of(13.0, 6.0, 14.0, n_joints=7, friction_mu=0.15,
                    crossing_turn_rad=np.array([0.0] + [2.25] * 6))


def test_eq9_with_friction_recovers_the_stiffness_that_made_the_motion():
    chain = chain_with_friction()
    sides = np.array([1, 1, -1, 1, 1, -1, 1])
    force = np.linspace(0.0, 1.0, 21)
    q = solve_joint_angles_rad(chain, K, sides, force)
    design = design_stiffness(chain, q, force)
    assert design.sides == tuple(sides)
    assert np.allclose(design.stiffness_nmm_per_rad, K, rtol=1e-12)
    assert np.allclose(design.spread[0].cv, 0.0, atol=1e-12)  # a constant stiffness, every sample
    frictionless = design_stiffness(chain.replaced(friction_mu=0.0), q, force)
    assert np.all(frictionless.stiffness_nmm_per_rad[1:] > K[1:] * 1.01)  # friction ignored: too stiff


def test_the_designed_finger_with_friction_tracks_as_the_frictionless_one_without(design_copy, tmp_path):
    """A joint trajectory a finger with friction makes is designed back exactly, as the frictionless
    template's is; its extending branch is reported."""
    chain = finger_chain(load_design(SIXTH).fingers[0]).replaced(friction_mu=0.15)
    force = np.linspace(0.0, 1.0, 21)
    q = solve_joint_angles_rad(chain, K, np.ones(7), force)
    rows = ["f_n," + ",".join(f"q{i}" for i in range(1, 8))] + [
        f"{f:.6f}," + ",".join(f"{v:.15f}" for v in row) for f, row in zip(force, q)]
    (tmp_path / "rough.csv").write_text("\n".join(rows) + "\n")
    path = design_copy(SIXTH, {"first-synergy.csv": "rough.csv", "tendon:  {offset_mm: 6,": FRICTION})
    design = load_design(path)
    rough = solve_finger(design, design.fingers[0])
    _, plain = solved("sixth", None)
    print(f"\ncontinuous RMS: frictionless template {plain.designed.rms_error_mm:.3g} mm, friction "
          f"finger's own path with mu = 0.15 {rough.designed.rms_error_mm:.3g} mm; printed "
          f"{plain.quantised.rms_error_mm:.3g} / {rough.quantised.rms_error_mm:.3g} mm; extending "
          f"{rough.extending.rms_error_mm:.3g} mm")
    assert rough.designed.rms_error_mm < 1e-8 and plain.designed.rms_error_mm < 1e-8
    assert np.allclose(rough.stiffness.stiffness_nmm_per_rad / K, 1.0, rtol=1e-9)
    assert rough.quantised.rms_error_mm * 5 <= 0.92
    # letting the tendon out, the same finger bends more: that error is reported, and real
    assert rough.extending.rms_error_mm > 10 * rough.quantised.rms_error_mm
    assert np.allclose(plain.extending.error_mm, plain.quantised.error_mm, atol=1e-9)


def test_no_constant_stiffness_with_friction_makes_a_frictionless_path():
    """The template's first synergy with mu = 0.15: the span tensions fall with the proximal joints'
    bend, so the per-sample stiffness of eq. (9) varies (Remark 2) and its mean misses; the lattice
    search, against the fingertip, does better."""
    _, rough = solved("sixth", 0.15)
    assert max(spread.cv for spread in rough.stiffness.spread) > 0.1
    assert rough.designed.rms_error_mm > 1.0
    assert rough.quantised.rms_error_mm < 0.7 * rough.designed.rms_error_mm


def test_mu_zero_is_todays_finger_exactly():
    design, plain = solved("second", None)
    zero = with_friction(SECOND, 0.0)
    again = solve_finger(zero, zero.fingers[0])
    assert np.array_equal(again.stiffness_nmm_per_rad, plain.stiffness_nmm_per_rad)
    assert np.array_equal(again.infill.infill_pct, plain.infill.infill_pct)
    assert np.array_equal(again.quantised.fingertip_mm, plain.quantised.fingertip_mm)


def test_the_fit_accounts_for_friction_on_the_flexing_branch():
    chain = chain_with_friction()
    sides = np.array([-1, 1, 1, 1, 1, 1, 1])
    force = np.linspace(0.0, 1.0, 21)
    k = np.array([12.0, 7.0, 8.0, 10.0, 14.0, 22.0, 40.0])
    tip = chain.tip_pose_mm(solve_joint_angles_rad(chain, k, sides, force))[0]
    fit = fit_stiffness(chain, tip, force)
    assert fit.rms_error_mm < 1e-3 and fit.sides == tuple(sides)
    frictionless = fit_stiffness(chain.replaced(friction_mu=0.0), tip, force)
    assert frictionless.rms_error_mm > 0.1  # a model without friction cannot make that path


@pytest.mark.parametrize("match", ["points", "path"])
def test_the_fits_jacobian_with_friction_matches_finite_differences(match):
    chain = chain_with_friction()
    sides = np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0, 1.0])
    force = np.linspace(0.0, 1.0, 9)
    tip = chain.tip_pose_mm(solve_joint_angles_rad(chain, K, sides, force))[0]
    model = FitModel.of(chain, FingertipTarget.of(tip + 0.3, force, match), 4.693, 46.052)
    for x, evaluate in ((np.append(1.0 / (1.3 * K), 1.3), lambda v: model.gauge(sides, v)),
                        (sides / K, model.compliance)):
        r, jac = evaluate(x)
        step = 1e-8 * np.maximum(np.abs(x), 1e-3)
        numeric = np.stack([(evaluate(x + h * e)[0] - evaluate(x - h * e)[0]) / (2 * h)
                            for h, e in zip(step, np.eye(x.size))], axis=1)
        assert np.allclose(jac, numeric, rtol=1e-5, atol=1e-4 * np.max(np.abs(numeric)))


def test_each_links_channel_turning_is_in_the_manifest():
    design, s = solved("second", 0.15)
    manifest = finger_files(design, s).manifest
    assert manifest.tendon.friction_mu == 0.15
    turns = {p.stem: p.channel_turning_rad for p in manifest.link_parts}
    crossing = [name for name in turns if name.endswith("crossing")]
    assert crossing == ["link-01-crossing"]  # the proximal joint is switched (Remark 3)
    a = 4.0 + 0.15  # pocket depth: tab + clearance
    assert turns["link-01-crossing"] == pytest.approx(2 * math.atan(2 * 6.0 / (14.0 - 2 * a)), rel=1e-9)
    assert all(turns[name] == 0.0 for name in turns if name not in crossing)
    assert all(p.channel_turning_rad is None for p in manifest.flexure_parts)
    chain = finger_chain(design.fingers[0])
    assert chain.turning_before_rad(s.stiffness.sides)[1:] == pytest.approx(turns["link-01-crossing"], rel=1e-9)


def test_channel_turning_from_the_route():
    shape = dict(length_mm=14, height_mm=16, width_mm=25, flexure_thickness_mm=2.5,
                 flexure_width_mm=21, tab_mm=4, pocket_clearance_mm=0.15, tendon_offset_mm=6,
                 channel_diameter_mm=1.3, chamfer_mm=0.4, has_proximal_pocket=True,
                 has_distal_pocket=True)
    straight = LinkShape(entry_side=1, exit_side=1, **shape)
    crossing = LinkShape(entry_side=1, exit_side=-1, **shape)
    assert channel_turning_rad(straight) == 0.0
    route = tendon_route_mm(crossing)[:, :2]
    kink = math.atan2(abs(route[2, 1] - route[1, 1]), route[2, 0] - route[1, 0])
    assert channel_turning_rad(crossing) == pytest.approx(2 * kink, rel=1e-12)
    assert crossing_turning_rad(14, 6, 4.15) == pytest.approx(channel_turning_rad(crossing), rel=1e-12)
    assert route_turning_rad([(0, 0, 0), (1, 0, 0), (1, 1, 0)]) == pytest.approx(math.pi / 2)


def test_friction_is_a_module_field_the_same_along_a_finger():
    text = SIXTH.read_text()
    finger = text.replace("    routing: auto", "    module: {tendon: {friction: {mu: 0.1}}}\n    routing: auto")
    assert parse_design(finger, SIXTH).fingers[0].friction_mu == 0.1
    assert parse_design(text, SIXTH).fingers[0].friction_mu == 0.0
    uneven = text.replace("modules: 7", "modules: [{}, {tendon: {friction: {mu: 0.2}}}, {}, {}, {}, {}, {}]")
    with pytest.raises(DesignError, match=r"fingers\[0\]\.modules\[1\]\.tendon\.friction\.mu: must be the "
                                          r"same in every module of a finger \(one tendon\)"):
        parse_design(uneven, SIXTH)
    for bad, message in (("{mu: -0.1}", "module.tendon.friction.mu: must be from 0 to 1, got -0.1"),
                         ("{nu: 0.1}", "module.tendon.friction.nu: unknown field; expected one of mu"),
                         ("0.1", "module.tendon.friction: must be a mapping, got 0.1")):
        with pytest.raises(DesignError, match=message.replace(".", r"\.").replace("(", r"\(")):
            parse_design(text.replace("tendon:  {offset_mm: 6,", f"tendon:  {{friction: {bad}, offset_mm: 6,"), SIXTH)

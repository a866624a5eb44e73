"""The constant-stiffness fit to a fingertip trajectory, against the paper's method.

Targets in tests/data/ (scripts/make_fingertip_targets.py): (a) the path the paper's
first-synergy stiffness produces, (b) that of a design with its proximal joint
switched, (c) a logarithmic spiral from the rest tip that constant stiffness can only
approximate. Reference finger: 7 modules, l = 13 mm, h = 6 mm, links 14 mm.
"""

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.fit import (
    IDENTIFY_RMS_MM,
    IDENTIFY_STEP,
    TABLE_I_RANGE_NMM_PER_RAD,
    fit_stiffness,
)
from fabgen.mechanics.paper import paper_method
from fabgen.mechanics.path import FingertipTarget, tracking_error
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.mechanics.stiffness import design_stiffness

DATA = Path(__file__).resolve().parent / "data"
L_MM, H_MM, LINK_MM, N = 13.0, 6.0, 14.0, 7
CHAIN = Chain.of(L_MM, H_MM, LINK_MM, n_joints=N)
A, B, C = "fingertip_first_synergy.csv", "fingertip_proximal_switched.csv", "fingertip_log_spiral.csv"
GENERATING = {
    A: (np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1]), np.ones(N, dtype=int)),
    B: (np.array([12.0, 7.0, 8.0, 10.0, 14.0, 22.0, 40.0]), np.array([-1, 1, 1, 1, 1, 1, 1])),
}


def load(name: str):
    lines = [line for line in (DATA / name).read_text().splitlines() if not line.startswith("#")]
    assert lines[0] == "f_n,x_mm,y_mm"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return rows[:, 0], rows[:, 1:]


@cache
def fitted(name: str, match: str = "points"):
    force, xy = load(name)
    return fit_stiffness(CHAIN, xy, force, match=match)


@cache
def paper(name: str, match: str = "points"):
    """The paper's design and its RMS fingertip error (inf when its finger snaps)."""
    force, xy = load(name)
    ik, design = paper_method(CHAIN, xy, force)
    try:
        error = tracking_error(CHAIN, design.stiffness_nmm_per_rad, design.sides,
                               FingertipTarget.of(xy, force, match)).rms_error_mm
    except SolveError:
        error = np.inf
    return ik, design, error


def forward_tip(stiffness, sides, force):
    return CHAIN.tip_pose_mm(solve_joint_angles_rad(CHAIN, stiffness, sides, force))[0]


# --------------------------------------------------------------------------- the data


@pytest.mark.parametrize("name", [A, B, C])
def test_targets_have_the_documented_form(name):
    force, xy = load(name)
    assert 20 <= force.size <= 50
    assert force[0] == 0.0 and force[-1] == 1.0 and np.all(np.diff(force) > 0)
    assert np.allclose(xy[0], [N * (L_MM + LINK_MM), 0.0], atol=1e-9)  # the rest tip (189, 0)


@pytest.mark.parametrize("name", [A, B])
def test_targets_a_and_b_are_their_designs_forward_statics(name):
    force, xy = load(name)
    assert np.max(np.abs(forward_tip(*GENERATING[name], force) - xy)) < 1e-9


def test_target_c_is_a_log_spiral_leaving_the_rest_tip_along_y():
    force, xy = load(C)
    # a log spiral's pole: where r = |p - pole| falls geometrically with the turned angle
    t0, b, r0 = -np.arctan(0.2), 0.2, 140.0
    pole = np.array([189.0, 0.0]) - r0 * np.array([np.cos(t0), np.sin(t0)])
    rel = xy - pole
    turned = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0])) - t0
    assert np.allclose(np.hypot(*rel.T), r0 * np.exp(-b * turned), rtol=1e-9)
    assert np.allclose(turned, np.pi * force, atol=1e-9)
    tangent = xy[1] - xy[0]
    assert abs(tangent[0]) < 0.05 * tangent[1]  # leaves the rest tip (nearly) along +y


# --------------------------------------------------------------------------- recovery


def compensated_effect_mm(stiffness, sides, force, step=1e-6):
    """Independent check of identifiability: finite differences of the statics module's forward
    model, then per joint the RMS tip change of a 1 % stiffness change that the other joints
    cannot compensate (its column orthogonal to the others')."""
    columns = []
    for j in range(N):
        up, down = stiffness.copy(), stiffness.copy()
        up[j] *= np.exp(step)
        down[j] *= np.exp(-step)
        columns.append(((forward_tip(up, sides, force) - forward_tip(down, sides, force))
                        / (2 * step)).ravel())
    jac = np.array(columns).T / np.sqrt(force.size)
    out = []
    for j in range(N):
        others = np.delete(jac, j, axis=1)
        coef, *_ = np.linalg.lstsq(others, jac[:, j], rcond=None)
        out.append(IDENTIFY_STEP * np.linalg.norm(jac[:, j] - others @ coef))
    return np.array(out)


@pytest.mark.parametrize("name", [A, B])
def test_fit_recovers_the_path_and_the_generating_ratios(name):
    k_true, sides_true = GENERATING[name]
    fit = fitted(name)
    force, _ = load(name)
    ref = int(np.argmax(fit.identifiability_mm))  # ratios to the best-determined joint
    recovered = fit.fitted_nmm_per_rad / fit.fitted_nmm_per_rad[ref]
    generating = k_true / k_true[ref]
    error_pct = 100 * (recovered / generating - 1)
    print(f"\n{name}: fit RMS {fit.rms_error_mm:.2e} mm, max {fit.max_error_mm:.2e} mm, "
          f"routing {fit.sides}; ratios to joint {ref + 1}")
    print(" joint  generating  recovered  error %  sensitivity  compensated-1%-effect mm  flagged")
    for j in range(N):
        print(f"  {j + 1}    {generating[j]:9.5f}  {recovered[j]:9.5f}  {error_pct[j]:+8.4f}"
              f"   {fit.sensitivity[j]:9.4f}    {IDENTIFY_STEP * fit.identifiability_mm[j]:10.2e}"
              f"        {'poorly determined' if j in fit.poorly_determined else ''}")
    assert fit.rms_error_mm < 0.01
    assert fit.sides == tuple(sides_true)
    determined = [j for j in range(N) if j not in fit.poorly_determined]
    assert 0 in determined and N - 1 in fit.poorly_determined  # the test is not vacuous
    assert np.all(np.abs(error_pct[determined]) < 1.0)
    # points fix the force, so the stiffness at the target's force is recovered too (Remark 1)
    assert np.all(np.abs(fit.fitted_nmm_per_rad[determined] / k_true[determined] - 1) < 0.01)
    assert np.allclose(fit.tracking.predicted_xy_mm, forward_tip(fit.fitted_nmm_per_rad,
                                                                np.array(fit.sides), force))


@pytest.mark.parametrize("name", [A, B])
def test_poorly_determined_joints_are_the_insensitive_ones(name):
    fit = fitted(name)
    force, _ = load(name)
    effect = compensated_effect_mm(fit.fitted_nmm_per_rad, np.array(fit.sides), force)
    print(f"\n{name}: compensated effect of 1 % per joint (mm):", np.array2string(effect, precision=2),
          "flagged:", [j + 1 for j in fit.poorly_determined])
    clear = np.abs(np.log(effect / IDENTIFY_RMS_MM)) > np.log(1.5)  # not at the threshold
    insensitive = set(np.flatnonzero(clear & (effect < IDENTIFY_RMS_MM)))
    sensitive = set(np.flatnonzero(clear & (effect >= IDENTIFY_RMS_MM)))
    assert insensitive <= set(fit.poorly_determined)
    assert not sensitive & set(fit.poorly_determined)
    # the fingertip's sensitivity to each joint, others fixed, falls from base to tip here
    assert np.argmax(fit.sensitivity) in (0, 1) and np.argmin(fit.sensitivity) == N - 1
    assert fit.sensitivity.max() == 1.0


@pytest.mark.parametrize("name, factor", [(A, 1.0), (B, 1.0), (C, 2.0)])
def test_fit_is_no_worse_than_the_papers_method(name, factor):
    fit = fitted(name)
    _, design, paper_rms = paper(name)
    print(f"\n{name}: RMS fingertip error, fit {fit.rms_error_mm:.3g} mm "
          f"(max {fit.max_error_mm:.3g}, end {fit.end_error_mm:.3g}) vs paper's method "
          f"{paper_rms:.3g} mm; routing fit {fit.sides}, paper {design.sides}")
    assert fit.rms_error_mm * factor <= paper_rms


def test_spiral_gets_the_best_compromise_and_a_warning():
    fit = fitted(C)
    print("\nspiral warning:", fit.warning)
    assert fit.warning is not None
    assert f"{fit.rms_error_mm:.3g} mm RMS" in fit.warning
    assert f"{fit.max_error_mm:.3g} mm at worst" in fit.warning
    assert fitted(A).warning is None and fitted(B).warning is None


@pytest.mark.parametrize("name", [A, B, C])
def test_stiffness_is_scaled_into_the_material_range(name):
    fit = fitted(name)
    k_lo, k_hi = TABLE_I_RANGE_NMM_PER_RAD
    assert np.max(fit.stiffness_nmm_per_rad) == pytest.approx(k_hi, rel=1e-12)
    assert np.min(fit.stiffness_nmm_per_rad) >= k_lo * (1 - 1e-9)
    assert np.allclose(fit.stiffness_nmm_per_rad, fit.force_factor * fit.fitted_nmm_per_rad)
    assert fit.span_limited == (np.max(fit.ratios) / np.min(fit.ratios) >= k_hi / k_lo * (1 - 1e-9))


@pytest.mark.parametrize("name", [A, C])
def test_quantise_and_check(name):
    fit = fitted(name)
    force, xy = load(name)
    # at the material scale with the force factor, the unquantised design tracks as fitted
    scaled = FingertipTarget.of(xy, force * fit.force_factor)
    same = tracking_error(CHAIN, fit.stiffness_nmm_per_rad, fit.sides, scaled)
    assert same.rms_error_mm == pytest.approx(fit.rms_error_mm, rel=1e-6, abs=1e-9)
    quantised = np.round(fit.stiffness_nmm_per_rad * 2) / 2  # a 0.5 N·mm/rad step
    after = tracking_error(CHAIN, quantised, fit.sides, scaled)
    by_hand = np.linalg.norm(forward_tip(quantised, np.array(fit.sides), force * fit.force_factor) - xy,
                             axis=1)
    print(f"\n{name}: RMS before quantising {fit.rms_error_mm:.3g} mm, after {after.rms_error_mm:.3g} mm")
    assert np.allclose(after.error_mm, by_hand, rtol=1e-12, atol=1e-12)
    if name == A:
        assert after.rms_error_mm > 1e3 * fit.rms_error_mm


@pytest.mark.parametrize("name", [A, B, C])
def test_fit_returns_eq9_along_its_own_motion_and_its_scale_window(name):
    fit = fitted(name)
    force, _ = load(name)
    q = solve_joint_angles_rad(CHAIN, fit.fitted_nmm_per_rad, np.array(fit.sides), force)
    assert np.allclose(fit.tracking.angle_rad, q, rtol=1e-12, atol=1e-14)
    redesigned = design_stiffness(CHAIN, q, force, fit.routing)  # eq. (9) on the fitted motion
    assert fit.design.sides == redesigned.sides == fit.sides
    assert np.array_equal(fit.design.stiffness_nmm_per_rad, fit.fitted_nmm_per_rad)
    assert np.allclose(redesigned.stiffness_nmm_per_rad, fit.fitted_nmm_per_rad, rtol=1e-9)
    assert np.allclose(fit.design.eq9_nmm_per_rad, redesigned.eq9_nmm_per_rad, rtol=1e-9)
    low, high = fit.window.factor_range
    k_lo, k_hi = TABLE_I_RANGE_NMM_PER_RAD
    assert high == pytest.approx(k_hi / np.max(fit.fitted_nmm_per_rad), rel=1e-12)
    assert low == pytest.approx(k_lo / np.min(fit.fitted_nmm_per_rad), rel=1e-12)
    assert fit.window.reference_max_force_n == force[-1]


def test_fit_takes_a_range_per_joint():
    force, xy = load(A)
    k_lo, k_hi = TABLE_I_RANGE_NMM_PER_RAD
    highs = np.full(N, k_hi)
    highs[0] = 20.0  # joint 1's flexure tops out lower: the shared span is 20 / 4.693
    fit = fit_stiffness(CHAIN, xy, force, k_range_nmm_per_rad=(k_lo, highs))
    assert np.max(fit.ratios) / np.min(fit.ratios) <= 20.0 / k_lo * (1 + 1e-9)
    scaled = fit.stiffness_nmm_per_rad
    assert np.all(scaled <= highs * (1 + 1e-12)) and np.all(scaled >= k_lo * (1 - 1e-12))
    assert np.any(np.isclose(scaled, highs, rtol=1e-12))  # the tightest joint at its top


# --------------------------------------------------------------------------- routing, modes


def test_routing_search_finds_a_switch_the_papers_method_misses():
    k = np.array([8.0, 9.0, 10.0, 12.0, 15.0, 22.0, 40.0])
    sides = np.array([1, 1, 1, -1, 1, 1, 1])
    force = np.linspace(0.0, 1.0, 31)
    xy = forward_tip(k, sides, force)
    _, design = paper_method(CHAIN, xy, force)
    fit = fit_stiffness(CHAIN, xy, force)
    print(f"\nmid-joint switch: paper's routing {design.sides}, fit {fit.sides}, "
          f"RMS {fit.rms_error_mm:.2e} mm, flipped {[j + 1 for j in fit.flipped]}")
    assert design.sides == (1,) * N  # the IK bends joint 4 forwards, so eq. (9) says straight
    assert fit.sides == tuple(sides) and fit.flipped == (3,)
    assert fit.rms_error_mm < 0.01


def test_forced_routing_is_kept():
    force, xy = load(B)
    fit = fit_stiffness(CHAIN, xy, force, routing=["straight"] * N)
    print(f"\n(b) forced straight: RMS {fit.rms_error_mm:.3g} mm")
    assert fit.sides == (1,) * N
    assert fit.rms_error_mm > 0.05  # the proximal joint really needs switched routing


def test_path_mode_matches_the_shape():
    exact = fitted(A, "path")
    assert exact.rms_error_mm < 0.01 and exact.end_error_mm < 0.01
    spiral, points_fit = fitted(C, "path"), fitted(C)
    _, _, paper_rms = paper(C, "path")
    force, xy = load(C)
    points_fit_as_path = tracking_error(CHAIN, points_fit.fitted_nmm_per_rad, points_fit.sides,
                                        FingertipTarget.of(xy, force, "path")).rms_error_mm
    print(f"\n(c) distance to the path: path fit {spiral.rms_error_mm:.3g} mm, points fit "
          f"{points_fit_as_path:.3g} mm, paper's method {paper_rms:.3g} mm")
    assert spiral.rms_error_mm <= points_fit_as_path
    assert spiral.rms_error_mm * 2 <= paper_rms


def test_orientation_target_is_followed():
    k, sides = GENERATING[A]
    force, xy = load(A)
    q = solve_joint_angles_rad(CHAIN, k, sides, force)
    fit = fit_stiffness(CHAIN, xy, force, phi_rad=q.sum(axis=1))
    assert fit.rms_error_mm < 0.01
    assert np.max(np.abs(fit.tracking.heading_error_rad)) < 1e-4


def test_fit_is_deterministic():
    force, xy = load(C)
    one = fit_stiffness(CHAIN, xy, force, starts=3, seed=5)
    two = fit_stiffness(CHAIN, xy, force, starts=3, seed=5)
    assert np.array_equal(one.stiffness_nmm_per_rad, two.stiffness_nmm_per_rad)
    assert one.sides == two.sides


def test_bad_input_is_refused():
    force, xy = load(A)
    with pytest.raises(SolveError, match="forces for"):
        fit_stiffness(CHAIN, xy, force[:-1])
    with pytest.raises(SolveError, match=">= 0"):
        fit_stiffness(CHAIN, xy, -force)
    with pytest.raises(SolveError, match="match must be points or path"):
        fit_stiffness(CHAIN, xy, force, match="shape")
    with pytest.raises(SolveError, match="routing must be 7 values of auto, straight, switched"):
        fit_stiffness(CHAIN, xy, force, routing=["sideways"] * N)
    with pytest.raises(SolveError, match="routing must be 7 values"):
        fit_stiffness(CHAIN, xy, force, routing=["auto"] * 3)
    with pytest.raises(SolveError, match="0 < min < max"):
        fit_stiffness(CHAIN, xy, force, k_range_nmm_per_rad=(50.0, 40.0))
    with pytest.raises(SolveError, match="at least 2 samples"):
        fit_stiffness(CHAIN, xy[:1], force[:1])

"""Eq. (9), the consistent stiffness, Remark 2 spread, Remark 3 routing, Remark 1 scale."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabgen.enums import Side
from fabgen.errors import SolveError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.scale import material_window
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.mechanics.stiffness import design_stiffness, stiffness_along
from fabgen.mechanics.tendon import jacobian_mm

L_MM, H_MM = 13.0, 6.0


def chain(n, model="exact"):
    return Chain.of(L_MM, H_MM, 14.0, model, n_joints=n)


def trajectory(k, sides, model, force=np.linspace(0, 1.0, 11)):
    return force, solve_joint_angles_rad(chain(len(k), model), k, sides, force)


def scale_stiffness(k, reference_force_n, k_min, k_max, mode, max_force_n=None):
    return material_window(k, reference_force_n, k_min, k_max).scaling(mode, max_force_n)


@settings(max_examples=40, deadline=None)
@given(
    k=st.lists(st.floats(5.0, 50.0), min_size=1, max_size=9),
    switched=st.lists(st.booleans(), min_size=9, max_size=9),
    model=st.sampled_from(["exact", "linear"]),
)
def test_round_trip_recovers_a_constant_stiffness(k, switched, model):
    k = np.array(k)
    sides = np.where(np.array(switched[: k.size]), -1, 1)
    force, q = trajectory(k, sides, model)
    design = design_stiffness(chain(k.size, model), q, force)
    assert design.sides == tuple(sides)
    assert np.allclose(design.stiffness_nmm_per_rad, k, rtol=1e-9, atol=0)
    if model == "linear":  # eq. (9) as printed is then exact
        assert np.allclose(design.eq9_nmm_per_rad, k, rtol=1e-9, atol=0)
    assert all(s.cv < 1e-8 and s.samples_left_out == 0 for s in design.spread)


def test_eq9_drops_the_tendon_stiffening_term_and_comes_out_low():
    k = np.array([6.6, 7.7, 9.2, 11.5, 15.3, 23.1, 46.1])
    force, q = trajectory(k, np.ones(7), "exact")
    design = design_stiffness(chain(k.size), q, force)
    difference = design.eq9_nmm_per_rad / k - 1
    print("eq. (9) vs consistent, %:", np.round(100 * difference, 2))
    assert np.all(difference < 0) and np.all(difference > -0.03)
    # what eq. (9) drops is exactly f_(k-1) (J(q_k) - J(q_(k-1))) / dq_k
    jac = jacobian_mm(q, L_MM, H_MM)
    dropped = force[:-1, None] * np.diff(jac, axis=0) / np.diff(q, axis=0)
    assert np.allclose(design.per_sample_nmm_per_rad - design.per_sample_eq9_nmm_per_rad,
                       dropped, rtol=1e-9, atol=1e-12)
    assert np.allclose(design.per_sample_nmm_per_rad[0], design.per_sample_eq9_nmm_per_rad[0])


def test_a_still_sample_is_left_out_and_counted():
    k = np.array([8.0, 12.0])
    force, q = trajectory(k, np.ones(2), "exact")
    q = q.copy()
    q[3, 1] = q[2, 1]  # joint 2 does not move between samples 2 and 3
    design = design_stiffness(chain(k.size), q, force)
    assert design.spread[1].samples_left_out == 1
    assert design.spread[0].samples_left_out == 0
    assert np.isnan(design.per_sample_nmm_per_rad[2, 1])
    assert design.spread[1].cv > 0  # the step around the still sample is off


def test_a_joint_that_never_moves_is_an_error():
    force, q = trajectory(np.array([8.0, 12.0]), np.ones(2), "exact")
    q = q.copy()
    q[:, 0] = 0.0
    with pytest.raises(SolveError, match="joint 1: does not move"):
        design_stiffness(chain(2), q, force)


def test_remark3_negative_stiffness_switches_routing_and_forced_routing_is_checked():
    k, sides = np.array([12.0, 7.0, 9.0]), np.array([-1, 1, 1])
    force, q = trajectory(k, sides, "exact")
    auto = design_stiffness(chain(3), q, force, ["auto"] * 3)
    assert auto.routing == ("switched", "straight", "straight")
    forced = design_stiffness(chain(3), q, force, ["switched", "auto", "auto"])
    assert np.allclose(forced.stiffness_nmm_per_rad, k, rtol=1e-9)
    assert auto.sides == (Side.SWITCHED, Side.STRAIGHT, Side.STRAIGHT)
    with pytest.raises(SolveError, match="joint 1: straight routing gives a negative") as info:
        design_stiffness(chain(3), q, force, ["straight", "auto", "auto"])
    assert info.value.joint == 1


def test_stiffness_along_a_known_motion_keeps_the_given_value_and_reports_eq9():
    k, sides = np.array([12.0, 7.0, 9.0]), (Side.SWITCHED, Side.STRAIGHT, Side.STRAIGHT)
    force, q = trajectory(k, np.array(sides), "exact")
    given = stiffness_along(chain(3), q, force, sides, k)
    solved = design_stiffness(chain(3), q, force)
    assert np.array_equal(given.stiffness_nmm_per_rad, k)
    assert given.sides == solved.sides == sides
    # the consistent per-sample values of a constant-stiffness motion are that stiffness
    assert np.allclose(given.per_sample_nmm_per_rad, k, rtol=1e-9)
    assert np.array_equal(given.eq9_nmm_per_rad, solved.eq9_nmm_per_rad)


def test_remark1_fit_material_puts_the_stiffest_joint_at_the_top():
    k = np.array([1.0, 2.0, 5.0])
    s = scale_stiffness(k, 0.5, 4.693, 46.052, "fit-material")
    assert s.stiffness_nmm_per_rad.max() == pytest.approx(46.052)
    assert np.allclose(s.stiffness_nmm_per_rad / k, s.factor)
    assert s.max_force_n == pytest.approx(0.5 * 46.052 / 5.0)


def test_remark1_fixed_force_scales_with_the_force():
    k = np.array([10.0, 20.0])
    s = scale_stiffness(k, 1.0, 4.693, 46.052, "fixed-force", max_force_n=2.0)
    assert np.allclose(s.stiffness_nmm_per_rad, [20.0, 40.0])
    assert s.max_force_n == 2.0


def test_remark1_ratio_span_beyond_the_material_is_refused_naming_the_joints():
    with pytest.raises(SolveError, match=r"joint 2 to joint 3.*covers only 9.81x"):
        scale_stiffness(np.array([5.0, 1.0, 20.0]), 1.0, 4.693, 46.052, "fit-material")


def test_remark1_fixed_force_outside_the_range_suggests_a_force_that_fits():
    k = np.array([10.0, 20.0])
    with pytest.raises(SolveError) as info:
        scale_stiffness(k, 1.0, 4.693, 46.052, "fixed-force", max_force_n=5.0)
    message = info.value.reason
    assert "joints 1, 2 above" in message
    low, high = (float(v) for v in message.split("between ")[1].split(" N")[0].split(" and "))
    for force in (low, high, 0.5 * (low + high)):
        fitted = scale_stiffness(k, 1.0, 4.693, 46.052, "fixed-force", max_force_n=force)
        assert fitted.stiffness_nmm_per_rad.max() <= 46.052 * (1 + 1e-4)
        assert fitted.stiffness_nmm_per_rad.min() >= 4.693 * (1 - 1e-4)

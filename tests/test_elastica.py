"""The coupon model (the elastica with a rigid lever) against independent facts, and the coupon fit."""

import math

import numpy as np
import pytest
from scipy.special import ellipk, ellipkinc

from elastica_reference import tip_angle_rad
from fabgen.mechanics.coupon_fit import CouponLoading, fit_coupon
from fabgen.mechanics.elastica import (LeverLoads, angle_for_stiffness, length_needed_mm,
                                       small_angle_angle_rad, stiffness_for_angle, weight_n)

L = 13.0
#: a coupon as `calibrate coupons` makes it for the template: lever 4.3 g at 13.6 mm (0.4 mm off
#: the axis), the tab in its pocket, half the free length at its end
COUPON = CouponLoading(L, (4.29, 0.254, 0.17), (13.6, 2.0, 0.0), (-0.4, 0.0, 0.0))


def tip_loaded_force_n(ei: float, phi: float) -> float:
    """The classical elastica: the tip force that turns a cantilever's tip by ``phi`` (elliptic integrals).

    ``sqrt(P / EI) l = K(p) - F(p, psi)``, ``p^2 = (1 + sin phi) / 2``, ``sin psi = 1 / (sqrt(2) p)``.
    """
    p = math.sqrt((1 + math.sin(phi)) / 2)
    psi = math.asin(1 / (math.sqrt(2) * p))
    return ((ellipk(p * p) - ellipkinc(psi, p * p)) / L) ** 2 * ei


@pytest.mark.parametrize("phi", [0.01, 0.3, 0.8, 1.0, 1.3, 1.55])
def test_the_tip_loaded_cantilever_matches_its_elliptic_integral_solution(phi):
    ei = 9.0 * L
    force = tip_loaded_force_n(ei, phi)
    loads = LeverLoads.of([[force]], [[0.0]])
    assert length_needed_mm(ei, phi, force, 0.0) == pytest.approx(L, rel=1e-12)
    assert angle_for_stiffness(9.0, loads, L)[0] == pytest.approx(phi, abs=1e-12)
    assert stiffness_for_angle(np.array([phi]), loads, L)[0] == pytest.approx(9.0, rel=1e-11)


def test_a_pure_moment_bends_the_flexure_into_the_arc_q_equals_m_over_k():
    # a couple: two equal and opposite forces far out on the lever, no net force
    loads = LeverLoads.of([[0.1, -0.1]], [[60.0, 10.0]])
    k = 7.0
    phi = angle_for_stiffness(k, loads, L)[0]
    assert k * phi == pytest.approx(loads.moment_nmm(np.array([phi]))[0], rel=1e-12)


@pytest.mark.parametrize("masses_g,arms_mm,across_mm,k", [
    ((4.29, 20.0), (13.6, 40.0), (-0.4, 0.0), 9.0),  # the example: about 0.8 rad
    ((4.29, 80.0), (13.6, 2.075), (-0.4, 3.85), 5.2),  # the head hole, a soft coupon
    ((4.29, 300.0), (13.6, 20.0), (-0.4, 0.0), 46.0),  # a stiff one
    ((4.29, 60.0), (13.6, 30.0), (-0.4, 0.0), 9.0),  # past 1 rad
])
def test_the_model_matches_an_independent_energy_minimum_of_the_coupon(masses_g, arms_mm, across_mm, k):
    force = weight_n(masses_g)
    reference = tip_angle_rad(k * L, L, force, arms_mm, across_mm)
    ours = angle_for_stiffness(k, LeverLoads.of([force], [arms_mm], [across_mm]), L)[0]
    assert ours == pytest.approx(reference, abs=1e-8)


def test_first_order_is_beam_theory_with_the_moment_at_mid_length_not_m_g_d():
    """Small loads: q = F (d + l/2) / k, which is 14 % more than F d / k at d = 40, l = 13."""
    loads = LeverLoads.of([[1e-5]], [[40.0]])
    k = 9.0
    phi = angle_for_stiffness(k, loads, L)[0]
    assert phi == pytest.approx(small_angle_angle_rad(k, loads, L)[0], rel=1e-5)
    assert 1 - (1e-5 * 40.0 / k) / phi == pytest.approx(0.14, abs=0.003)


def test_a_hanging_weight_never_turns_the_lever_past_vertical_and_a_negative_end_moment_is_outside():
    loads = LeverLoads.of([[5.0]], [[40.0]])  # 500 g on a 1 N·mm/rad flexure
    phi = angle_for_stiffness(1.0, loads, L)[0]
    assert math.pi / 2 - 1e-3 < phi < math.pi / 2
    below = LeverLoads.of([[0.5]], [[2.0]], [[-4.0]])  # a hole under the axis: M_L < 0 from 27 degrees
    assert np.isnan(length_needed_mm(20.0, 1.0, 0.5, below.moment_nmm(np.array([1.0]))[0]))
    with pytest.raises(ValueError, match="pi/2"):
        stiffness_for_angle(np.array([1.6]), loads, L)


def _readings(k: float, arm: float, masses, offset=0.0):
    force = weight_n(np.column_stack([np.broadcast_to(COUPON.own_mass_g, (len(masses), 3)), masses]))
    along = list(COUPON.own_along_mm) + [arm]
    across = list(COUPON.own_across_mm) + [0.0]
    return np.array([tip_angle_rad(k * L, L, f, along, across) for f in force]) + offset


@pytest.mark.parametrize("k,arm,top_g", [(5.0, 10.0, 42.0), (9.0, 40.0, 31.0), (23.0, 20.0, 132.0),
                                         (46.0, 20.0, 285.0)])
def test_the_fit_recovers_k_within_1_percent_from_an_independent_elastica_up_to_1_rad(k, arm, top_g):
    masses = np.linspace(0, top_g, 7)
    angles = _readings(k, arm, masses, offset=0.02)
    assert 0.95 < angles.max() - 0.02 <= 1.0  # the readings reach 1 rad
    fit = fit_coupon(COUPON, masses, np.full(7, arm), angles)
    assert fit.stiffness_nmm_per_rad == pytest.approx(k, rel=0.01)
    assert fit.stiffness_nmm_per_rad == pytest.approx(k, rel=1e-6)  # in fact to the reference's accuracy
    assert fit.offset_rad == pytest.approx(0.02, abs=1e-7)
    assert fit.r2 == pytest.approx(1.0, abs=1e-10)
    # what the simple models would say from the same readings: far off
    loads = COUPON.loads(masses[1:], arm)
    beam = np.sum(loads.force_n * (loads.along_mm + L / 2), axis=1) / (angles[1:] - 0.02)
    assert np.max(np.abs(beam / k - 1)) > 0.05


def test_an_error_in_the_levers_stated_mass_goes_mostly_into_the_offset():
    """The lever acts in every reading, so the offset takes most of an error in its mass, not all:
    the softest coupon still moves by a third of it (why the levers print solid and can be weighed)."""
    masses = np.linspace(0, 40, 7)
    angles = _readings(5.0, 10.0, masses)
    heavier = CouponLoading(L, (4.29 * 1.1,) + COUPON.own_mass_g[1:], COUPON.own_along_mm, COUPON.own_across_mm)
    fit = fit_coupon(heavier, masses, np.full(7, 10.0), angles)
    assert 0.01 < 1 - fit.stiffness_nmm_per_rad / 5.0 < 0.04  # 10 % in the lever's mass: 3 % in k
    assert fit.offset_rad < -0.01  # where the rest of it went


def test_a_single_reading_pair_fits_exactly_and_reports_no_standard_error():
    angles = _readings(9.0, 20.0, [0.0, 20.0])
    fit = fit_coupon(COUPON, [0.0, 20.0], [20.0, 20.0], angles)
    assert fit.stiffness_nmm_per_rad == pytest.approx(9.0, rel=1e-6)
    assert math.isnan(fit.stiffness_se_nmm_per_rad)

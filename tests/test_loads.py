"""Issue 15 §2-4: the default leaves today's results alone, the design under gravity, the warnings,
the grasp force (virtual work, an independent two-joint solve), the actuator, MuJoCo with gravity on,
and the load fields' one-line errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SIXTH

from fabgen.design import load_design
from fabgen.errors import DesignError
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.grasp import hold
from fabgen.mechanics.gravity import FingerMasses, Gravity, potential_nmm
from fabgen.mechanics.loads import SAG_WARN_MM, WEIGHT_WARN_FRACTION
from fabgen.mechanics.tendon import delta_length_mm, jacobian_mm
from fabgen.pipeline import solve_weighed
from fabgen.solution import solve_finger


def _held(design_copy, gravity: str, name="design.yaml"):
    path = design_copy(SIXTH, {"fingers:\n": f"loads: {{gravity: {gravity}}}\nfingers:\n"}, name=name)
    design = load_design(path)
    return design, solve_weighed(design, design.fingers[0])


def test_the_default_gravity_none_gives_todays_results_exactly(design_copy):
    design = load_design(SIXTH)
    today = solve_finger(design, design.fingers[0])  # unweighed: the statics of issue 11
    weighed = solve_weighed(design, design.fingers[0])
    explicit_design, explicit = _held(design_copy, "none")
    for solution in (weighed, explicit):
        assert solution.chain.gravity is None and solution.weightless is None
        assert np.array_equal(solution.quantised.angle_rad, today.quantised.angle_rad)
        assert np.array_equal(solution.quantised.fingertip_mm, today.quantised.fingertip_mm)
        assert np.array_equal(solution.printed.stiffness_nmm_per_rad, today.printed.stiffness_nmm_per_rad)
        assert np.array_equal(solution.infill.infill_pct, today.infill.infill_pct)
        assert np.array_equal(solution.eq9_nmm_per_rad, today.eq9_nmm_per_rad)
    assert weighed.weights is not None and weighed.loads.moments is None and weighed.loads.sag is None


def test_designed_under_its_weight_the_finger_tracks_better_than_the_weightless_design_held_so(design_copy):
    """eq. (9) with the weight's share, dQ/dq: held with its bending plane vertical (1 m/s² here, where
    the material's range still has a design), the printed finger tracks its target far better."""
    _, solution = _held(design_copy, "{direction: -y, magnitude_m_per_s2: 1.0}")
    assert solution.gravity_note is None and solution.chain.gravity is not None
    weightless_rms = float(np.sqrt(np.mean(solution.weightless.error_mm ** 2)))
    assert solution.quantised.rms_error_mm < 0.5 * weightless_rms
    assert np.any(solution.stiffness.offset() != 0)


def test_the_weight_and_the_sag_warn_and_a_light_finger_does_not(design_copy):
    _, vertical = _held(design_copy, "{direction: -y}", "a.yaml")
    ratio = vertical.loads.moments.ratio
    assert ratio[0] > WEIGHT_WARN_FRACTION
    assert any("weight puts up to" in w and "joint 1" in w for w in vertical.warnings)
    _, flat = _held(design_copy, "{direction: +z}", "b.yaml")
    assert flat.loads.moments is None and np.max(np.abs(flat.loads.sag.tip_sag_mm)) > SAG_WARN_MM
    assert any("out of the bending plane" in w for w in flat.warnings)
    _, light = _held(design_copy, "{direction: +z, magnitude_m_per_s2: 0.01}", "c.yaml")
    assert np.max(np.abs(light.loads.sag.tip_sag_mm)) < SAG_WARN_MM
    assert not any("bending plane" in w or "weight puts" in w for w in light.warnings)


# ---------------------------------------------------------------- grasp

CHAIN = Chain.of([13.0, 11.0, 12.0], 6.0, [14.0, 12.0, 15.0])
K = np.array([8.0, 11.0, 15.0])


def _energy(chain, q, force):
    springs = 0.5 * np.sum(K * q * q)
    tendon = force * np.sum(delta_length_mm(q, chain.flexure_length_mm, chain.offset_mm, chain.model))
    weight = 0.0 if chain.gravity is None else float(potential_nmm(chain, chain.gravity, q))
    return springs - tendon + weight


@pytest.mark.parametrize("weight", [None, (2.0, -9.81, 0.0)])
def test_the_contact_force_is_the_derivative_of_the_held_fingers_energy(weight):
    """Virtual work: without friction the held finger's energy E*(p*) has dE*/dp* = lambda, the
    object's push; checked by central differences of E* as the object moves."""
    chain = CHAIN if weight is None else CHAIN.replaced(gravity=Gravity(weight, FingerMasses(
        [2.0, 3.0, 3.0, 2.5], [[7, 0, 0], [7, 0.3, 0], [6, 0, 0], [7.5, -0.2, 0]], [0.6, 0.5, 0.6])))
    sides = np.ones(3)
    pose = np.array([0.35, 0.4, 0.3])
    force = 2.5
    grasp = hold(chain, K, sides, pose, [force])
    assert grasp.complete
    push = -grasp.contact_force_n[0]  # lambda
    eps = 1e-5
    for direction in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
        energies = []
        for sign in (1, -1):
            # the object moved by sign * eps * direction: hold a pose whose tip is there
            tip, jac, _ = chain.tip_jacobian_mm(pose[None])
            shifted = pose + np.linalg.pinv(jac[0]) @ (sign * eps * direction)
            moved = hold(chain, K, sides, shifted, [force])
            target = chain.tip_pose_mm(shifted[None])[0][0]
            energies.append((_energy(chain, moved.angle_rad[0], force), target))
        (e_plus, t_plus), (e_minus, t_minus) = energies
        predicted = push @ (t_plus - t_minus)
        assert e_plus - e_minus == pytest.approx(predicted, rel=1e-5, abs=1e-12)


def test_two_joints_held_at_the_tip_solved_by_hand():
    """Two joints, two constraints: the pose cannot move, and J^T lambda = k q - f J_i(q_i) gives
    the contact force (J from the closed-form tip of two arcs and a link)."""
    chain = Chain.of([13.0, 10.0], 6.0, [14.0, 20.0])
    k = np.array([9.0, 14.0])
    q = np.array([0.5, 0.7])

    def tip(q1, q2):
        l1, l2, a1, a2 = 13.0, 10.0, 14.0, 20.0
        def arc(l, t):  # chord of an arc turning by t, in its start frame
            return np.array([l * np.sin(t) / t, l * (1 - np.cos(t)) / t])
        rot = lambda t: np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])  # noqa: E731
        p = arc(l1, q1) + rot(q1) @ [a1, 0] + rot(q1) @ arc(l2, q2) + rot(q1 + q2) @ [a2, 0]
        return p

    h = 1e-6
    jac = np.stack([(tip(q[0] + h, q[1]) - tip(q[0] - h, q[1])) / (2 * h),
                    (tip(q[0], q[1] + h) - tip(q[0], q[1] - h)) / (2 * h)], axis=1)
    assert np.allclose(chain.tip_pose_mm(q[None])[0][0], tip(*q), atol=1e-12)
    forces = np.linspace(0.5, 3.0, 6)
    grasp = hold(chain, k, np.ones(2), q, forces)
    assert grasp.complete and np.allclose(grasp.angle_rad, q, atol=1e-12)
    for level, f in enumerate(forces):
        lam = np.linalg.solve(jac.T, k * q - f * jacobian_mm(q, chain.flexure_length_mm, chain.offset_mm))
        assert np.allclose(grasp.contact_force_n[level], -lam, rtol=1e-7, atol=1e-9)


def test_one_joint_held_at_the_tip_takes_the_smallest_contact_force_that_holds_it():
    """One joint, two constraints: the hold over-constrains the finger (a singular Newton matrix)
    and the contact force is not unique; fabgen gives the smallest, across the tip's motion:
    lambda = J (J^T J)^-1 (k q - f J_1(q)), J the tip's derivative by finite differences."""
    chain = Chain.of([13.0], 6.0, [14.0])
    k, q = np.array([9.0]), np.array([0.4])
    h = 1e-6
    jac = ((chain.tip_pose_mm(q[None] + h)[0][0] - chain.tip_pose_mm(q[None] - h)[0][0]) / (2 * h))[:, None]
    forces = np.linspace(0.5, 3.0, 6)
    grasp = hold(chain, k, np.ones(1), q, forces)
    assert grasp.complete and np.allclose(grasp.angle_rad, q, atol=1e-12)
    for level, f in enumerate(forces):
        torque = k * q - f * jacobian_mm(q, chain.flexure_length_mm, chain.offset_mm)
        lam = jac @ np.linalg.solve(jac.T @ jac, torque)
        assert np.allclose(grasp.contact_force_n[level], -lam, rtol=1e-7, atol=1e-9)


def test_the_grasp_at_full_force_is_in_the_manifest_and_rises_with_the_tendon(design_copy):
    from fabgen.loads import loads_record

    path = design_copy(SIXTH, {"fingers:\n": "loads: {grasp_samples: [10, -1]}\nfingers:\n"})
    design = load_design(path)
    solution = solve_weighed(design, design.fingers[0])
    record = loads_record(solution)
    middle, last = record.grasps
    assert middle.sample == 10 and last.sample == solution.force_n.size - 1
    assert middle.complete and middle.magnitude_n[0] == 0.0 and middle.magnitude_n[-1] > 0.05
    assert np.all(np.diff(middle.magnitude_n) > 0)
    assert middle.tendon_force_n[-1] == pytest.approx(design.fingers[0].actuation.max_force_n)


# ---------------------------------------------------------------- actuator

def test_the_actuator_pulls_the_tendons_travel_at_full_force(design_copy):
    from fabgen.loads import actuator_lines, loads_record

    path = design_copy(SIXTH, {"actuation: {max_force_n: 1.5, scale: fit-material}":
                               "actuation: {max_force_n: 1.5, scale: fit-material, spool_radius_mm: 8, "
                               "closing_time_s: 0.5}"})
    design = load_design(path)
    solution = solve_weighed(design, design.fingers[0])
    a = loads_record(solution).actuator
    q = solution.quantised.angle_rad
    travel = float(np.sum(solution.chain.tendon_shortening_mm(q[-1:], solution.stiffness.sides))
                   - np.sum(solution.chain.tendon_shortening_mm(q[:1], solution.stiffness.sides)))
    assert a.travel_mm == pytest.approx(travel, rel=1e-12) and a.travel_mm > 10
    assert a.torque_nmm == pytest.approx(1.5 * 8) and a.spool_radius_mm == 8
    assert a.rotation_deg == pytest.approx(np.degrees(travel / 8), rel=1e-12)
    assert a.peak_power_w == pytest.approx(1.5 * travel / 1000 / 0.5, rel=1e-12)
    assert any("spool of radius 8 mm" in line for line in actuator_lines(loads_record(solution)))


@pytest.mark.parametrize("text, message", [
    ("loads: {gravity: {direction: up}}\n",
     "loads.gravity.direction: must be x, y or z with a sign (+x, -y, ...) or [x, y, z], got text 'up'"),
    ("loads: {gravity: {direction: [0, 0, 0]}}\n",
     "loads.gravity.direction: must not be [0, 0, 0] (no direction); for no gravity give gravity: none"),
    ("loads: {gravity: {direction: -y, magnitude_m_per_s2: -1}}\n",
     "loads.gravity.magnitude_m_per_s2: must be from 0 to 1000 m/s², got -1"),
    ("loads: {masses_g: {link-09: 3}}\n", "fingers[0].loads.masses_g.link-09: the finger has links 00 to 07"),
    ("loads: {grasp_samples: [99]}\n",
     "fingers[0].loads.grasp_samples[0]: the target has 21 samples (0 to 20, or -21 to -1), got 99"),
])
def test_bad_load_fields_end_in_one_line(design_copy, text, message):
    path = design_copy(SIXTH, {"fingers:\n": text + "fingers:\n"})
    with pytest.raises(DesignError) as error:
        load_design(path)
    assert str(error.value) == message


def test_a_bad_spool_names_its_field(design_copy):
    path = design_copy(SIXTH, {"scale: fit-material}": "scale: fit-material, spool_radius_mm: 0}"})
    with pytest.raises(DesignError, match=r"^fingers\[0\]\.actuation\.spool_radius_mm: "):
        load_design(path)


def test_the_fit_under_gravity_tracks_better_than_the_weightless_fit_held_so(tmp_path):
    """A fingertip target, fitted with the finger's weight in the statics (the gauge of the physical
    finger): its printed finger, held with the bending plane vertical, misses the target by less than
    the fit that ignores the weight does held the same way."""
    path = tmp_path / "small.yaml"
    path.write_text("fabgen: 1\nname: small\nloads: {gravity: {direction: -y}}\nfingers:\n"
                    "  - name: f\n    modules: 3\n    actuation: {scale: fit-material}\n    target:\n"
                    "      fingertip_trajectory: [[0, 81, 0], [0.5, 70, 30], [1, 50, 50]]\n")
    design = load_design(path)
    solution = solve_weighed(design, design.fingers[0])
    assert solution.fit is not None and solution.gravity_note is None
    weightless_rms = float(np.sqrt(np.mean(solution.weightless.error_mm ** 2)))
    assert solution.quantised.rms_error_mm < 0.9 * weightless_rms

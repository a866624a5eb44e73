"""Quantisation-aware infill (issue 11): the lattice search against brute force and its targets."""

import itertools
from functools import cache

import numpy as np
import pytest

from fabgen.design import load_design, parse_design
from fabgen.materials.mapping import infill_lattice, stiffness_at
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.path import FingertipTarget, tracking_error
from fabgen.mechanics.quantise import enumerate_lattice
from fabgen.mechanics.statics import solve_joint_angles_rad
from fabgen.solution import solve_finger

from conftest import SIXTH, TEMPLATES

#: a printable design: every infill a whole percent inside Table I (joint 4 switched)
PRINTABLE_INFILL = np.array([37.0, 45.0, 52.0, 41.0, 60.0, 66.0, 83.0])
PRINTABLE_SIDES = np.array([1, 1, 1, -1, 1, 1, 1])


@cache
def solved(path=SIXTH):
    design = load_design(path)
    return design, solve_finger(design, design.fingers[0])


@pytest.mark.parametrize("n, kept", [(4, 5), (7, 5), (7, 40)])  # 7: siblings batched into the arrays
def test_enumeration_is_the_brute_force_optimum(n, kept):
    rng = np.random.default_rng(4)
    for trial in range(6 if n == 4 else 3):
        b = rng.standard_normal((9, n)) @ np.diag(np.geomspace(3.0, 0.01, n))  # ill-conditioned
        y = rng.standard_normal(9)
        values = [np.sort(rng.uniform(-2, 2, 6)) for _ in range(n)]
        best = enumerate_lattice(y, b, values, kept=kept)
        choices = np.array(list(itertools.product(range(6), repeat=n)))
        d = np.stack([np.asarray(values[j])[choices[:, j]] for j in range(n)], axis=1)
        costs = np.sort(np.sum((y + d @ b.T) ** 2, axis=1))
        assert np.allclose([c for c, _ in best], costs[:kept], rtol=1e-9, atol=1e-12)
        for cost, idx in best:  # each reported cost is its choice's
            d = np.array([v[i] for v, i in zip(values, idx)])
            assert cost == pytest.approx(float(np.sum((y + b @ d) ** 2)), rel=1e-9, abs=1e-12)


def test_enumeration_takes_fewer_residuals_than_joints():
    b = np.array([[1.0, 2.0, 3.0]])
    best = enumerate_lattice(np.array([1.5]), b, [np.array([-1.0, 0.0, 1.0])] * 3, kept=2)
    assert [c for c, _ in best] == pytest.approx([0.25, 0.25])  # 1.5 + d1 + 2 d2 + 3 d3: at best +-0.5


def test_template_after_quantisation_is_five_times_better_than_rounding():
    _, s = solved()
    print(f"\ntemplate: continuous {s.designed.rms_error_mm:.3g} mm, plain rounding "
          f"{s.rounded.rms_error_mm:.3g} mm, lattice {s.quantised.rms_error_mm:.3g} mm RMS; infill "
          f"{s.infill.infill_rounded_pct} -> {s.infill.infill_pct}")
    assert s.rounded.rms_error_mm == pytest.approx(0.92, abs=0.01)  # issue 11's figure
    assert s.quantised.rms_error_mm * 5 <= 0.92
    assert s.quantised.max_error_mm < s.rounded.max_error_mm


def test_the_printed_finger_is_what_its_infill_gives():
    design, s = solved()
    step = design.material.infill_step_pct
    assert np.allclose(s.infill.infill_pct / step, np.round(s.infill.infill_pct / step))
    assert np.all((10 <= s.infill.infill_pct) & (s.infill.infill_pct <= 100))
    k = np.array([stiffness_at(t, x, design.material.mapping) for t, x in zip(s.tables, s.infill.infill_pct)])
    assert np.allclose(k, s.printed.stiffness_nmm_per_rad, rtol=1e-12)
    again = tracking_error(s.chain, k, s.stiffness.sides, FingertipTarget.of(s.target_fingertip_mm, s.force_n))
    assert np.allclose(again.error_mm, s.quantised.error_mm, rtol=1e-9, atol=1e-12)
    assert np.allclose(s.force_n, s.printed.factor * s.finger.target.force_n)


def test_no_move_of_one_or_two_joints_improves_the_chosen_point():
    """Independent of the search: every neighbour by the statics, its force re-optimised on a grid."""
    design, s = solved()
    lattice = [infill_lattice(t, design.material.mapping, design.material.infill_step_pct) for t in s.tables]
    index = np.array([int(np.argmin(np.abs(x - p))) for (x, _), p in zip(lattice, s.infill.infill_pct)])
    target = FingertipTarget.of(s.target_fingertip_mm, s.finger.target.force_n)
    factors = s.printed.factor * np.exp(np.linspace(-0.03, 0.03, 61))

    def best_rms(idx):
        k = np.array([lattice[j][1][i] for j, i in enumerate(idx)])
        return min(tracking_error(s.chain, k, s.stiffness.sides, target.with_force(f * target.force_n)).rms_error_mm
                   for f in factors)

    chosen = best_rms(index)
    assert chosen == pytest.approx(s.quantised.rms_error_mm, rel=0.05)
    for j in range(7):
        for step in (-1, 1):
            moved = index.copy()
            moved[j] += step
            if 0 <= moved[j] < lattice[j][0].size:
                assert best_rms(moved) >= chosen * (1 - 1e-3)


def printable_design_text(scale: str) -> str:
    """A fingertip target made by the printable design, at 0..1 N, as a design file."""
    design, s = solved()
    k = np.array([stiffness_at(t, x, design.material.mapping) for t, x in zip(s.tables, PRINTABLE_INFILL)])
    force = np.linspace(0.0, 1.0, 31)
    tip = s.chain.tip_pose_mm(solve_joint_angles_rad(s.chain, k, PRINTABLE_SIDES, force))[0]
    rows = ", ".join(f"[{f:.6f}, {x:.9f}, {y:.9f}]" for f, (x, y) in zip(force, tip))
    text = (TEMPLATES / "fingertip-first-synergy.yaml").read_text()
    text = text.replace("first-synergy-fingertip.csv   # rows f_n, x_mm, y_mm (optionally phi_rad)", f"[{rows}]")
    return text.replace("actuation: {scale: fit-material}", f"actuation: {scale}")


@pytest.mark.parametrize("scale", ["{scale: fit-material}", "{scale: fixed-force, max_force_n: 1.0}"])
def test_a_path_a_printable_design_makes_is_printed_within_0_05_mm(scale):
    design = parse_design(printable_design_text(scale), TEMPLATES / "printable.yaml")
    s = solve_finger(design, design.fingers[0])
    print(f"\nprintable path ({scale}): continuous {s.designed.rms_error_mm:.3g}, rounding "
          f"{s.rounded.rms_error_mm:.3g}, lattice {s.quantised.rms_error_mm:.3g} mm RMS, infill "
          f"{s.infill.infill_pct}, generating {PRINTABLE_INFILL}")
    assert s.quantised.rms_error_mm <= 0.05
    if "fixed-force" in scale:
        assert s.printed.max_force_n == pytest.approx(1.0, rel=1e-12)  # the user's force is kept


def test_the_search_is_deterministic():
    design = load_design(SIXTH)
    one, two = (solve_finger(design, design.fingers[0]) for _ in range(2))
    assert np.array_equal(one.infill.infill_pct, two.infill.infill_pct)
    assert one.printed.factor == two.printed.factor
    assert np.array_equal(one.quantised.error_mm, two.quantised.error_mm)


def test_a_long_finger_with_few_samples_is_quantised():
    """More joints than residuals: the enumeration pads its rows (a 30-module finger, 2 samples)."""
    chain = Chain.of(13.0, 6.0, 14.0, n_joints=30)
    assert chain.n_joints == 30  # the search itself runs in every build; see test_mjcf's long finger
    b = np.random.default_rng(0).standard_normal((4, 30))
    best = enumerate_lattice(np.ones(4), b, [np.linspace(-1, 1, 5)] * 30, kept=3)
    assert len(best) == 3 and best[0][0] <= best[-1][0]


@pytest.mark.parametrize("template", ["soft-sixthfinger.yaml", "second-synergy.yaml",
                                      "fingertip-first-synergy.yaml"])
def test_the_node_budget_never_decides_a_template(monkeypatch, template):
    """NODE_BUDGET is a guard for long fingers, not a limit the templates meet: ten times the
    budget chooses the same lattice point (the enumerations already finish, exact, within it)."""
    from fabgen.mechanics import quantise

    design = load_design(TEMPLATES / template)
    chosen = solve_finger(design, design.fingers[0])
    monkeypatch.setattr(quantise.enumerate_lattice, "__defaults__", (10 * quantise.NODE_BUDGET,))
    wider = solve_finger(design, design.fingers[0])
    assert np.array_equal(chosen.infill.infill_pct, wider.infill.infill_pct)
    assert chosen.printed_scaling.factor == wider.printed_scaling.factor


def test_a_printed_finger_that_leaves_the_statics_range_is_refused_at_solve(tmp_path, monkeypatch):
    """The lattice search returns its best point even when every point it tried leaves the
    model's range (the property run found such designs with a coarse infill_step_pct, built in
    full and then refused by their ruler check). Such a printed finger is refused at solve,
    naming the finger, the joint and the step, before any mesh is made."""
    import dataclasses

    import fabgen.fabrication as fabrication
    import fabgen.solution as solution
    from fabgen.errors import SolveError
    from fabgen.pipeline import build

    real = solution.quantise

    def softened(*args, **kwargs):  # the chosen point a fifth as stiff: the joints pass contact
        found = real(*args, **kwargs)
        chosen = dataclasses.replace(found.chosen, stiffness_nmm_per_rad=found.chosen.stiffness_nmm_per_rad / 5)
        return dataclasses.replace(found, chosen=chosen)

    meshes = []
    monkeypatch.setattr(solution, "quantise", softened)
    monkeypatch.setattr(fabrication, "build_part", lambda plan: meshes.append(plan))
    with pytest.raises(SolveError) as caught:
        build(SIXTH, tmp_path / "out", report=False)
    assert caught.value.field == "fingers[0]" and caught.value.joint is not None
    assert "material.infill_step_pct" in caught.value.reason and "rad" in caught.value.reason
    assert not meshes and not (tmp_path / "out").exists()

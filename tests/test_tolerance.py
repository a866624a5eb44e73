"""Tolerance analysis (issue 11): the sampled fabrication errors, their ellipses and their ranking."""

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.design import ToleranceSpec, load_design, parse_design
from fabgen.errors import DesignError
from fabgen.geometry.shapes import pocket_play_rad
from fabgen.materials.mapping import stiffness_scatter_at
from fabgen.mechanics.chain import Chain
from fabgen.mechanics.tolerance import CHI2_2_95, SOURCES, Tolerances, analyse, tip_with_play_mm
from fabgen.pipeline import tolerance
from fabgen.solution import solve_finger
from fabgen.tolerance import analyse_finger, pocket_play, printed_finger, tolerances_of

from conftest import SIXTH

CHAIN = Chain.of(13.0, 6.0, 14.0, n_joints=7)


@cache
def template():
    design = load_design(SIXTH)
    return design, solve_finger(design, design.fingers[0])


def test_tabs_without_play_are_the_chain():
    q = np.random.default_rng(0).uniform(-0.6, 0.9, (3, 5, 7))
    zero = np.zeros((3, 7))
    tip = tip_with_play_mm(CHAIN, q, zero, zero)
    assert np.allclose(tip, CHAIN.tip_pose_mm(q.reshape(-1, 7))[0].reshape(3, 5, 2), atol=1e-12)


def test_play_is_a_rigid_turn_about_the_tab():
    """The first tab turning by d turns the whole finger about the origin; the last about the tip
    link's proximal end."""
    q = np.random.default_rng(1).uniform(0, 0.8, (1, 4, 7))
    d = 0.05
    first = np.zeros((1, 7))
    first[0, 0] = d
    rest = tip_with_play_mm(CHAIN, q, np.zeros((1, 7)), np.zeros((1, 7)))[0]
    turned = tip_with_play_mm(CHAIN, q, first, np.zeros((1, 7)))[0]
    c, s = math.cos(d), math.sin(d)
    assert np.allclose(turned, rest @ np.array([[c, s], [-s, c]]), atol=1e-12)
    last = np.zeros((1, 7))
    last[0, 6] = d
    points, heading = CHAIN.poses_mm(q[0])
    pivot = points[:, -2]  # the tip link's proximal end: the last arc's end
    moved = tip_with_play_mm(CHAIN, q, np.zeros((1, 7)), last)[0]
    rel = rest - pivot
    assert np.allclose(moved, pivot + rel @ np.array([[c, s], [-s, c]]), atol=1e-12)


def test_pocket_play_solves_the_tab_in_its_pocket():
    theta = pocket_play_rad(2.5, 4.0, 0.15)
    assert 4.0 * math.sin(theta) + 2.5 * math.cos(theta) == pytest.approx(2.5 + 0.3, rel=1e-12)
    assert theta == pytest.approx(0.3 / 4.0, rel=0.05)  # about 2 c / tab (field facts: 0.075 rad)
    assert pocket_play_rad(2.5, 4.0, 0.0) == pytest.approx(0.0, abs=1e-15)
    _, s = template()
    assert np.allclose(pocket_play(s), theta)


def small_analysis(**changes):
    design, s = template()
    spec = dataclasses.replace(design.tolerances, **changes)
    return analyse(printed_finger(design, s), tolerances_of(spec, s), 400, 7)


def test_the_ellipse_holds_95_percent_of_the_samples():
    """An independent fact: a 2-D normal's 95 % ellipse. Infill and thickness errors alone are small
    and nearly linear, so the sampled tips are nearly normal."""
    result = small_analysis(joint_play_rad=0.0, mu_range=(0.0, 0.0))
    rel = result.tips_mm - result.centre_mm
    cov = np.einsum("nsi,nsj->sij", rel, rel) / (rel.shape[0] - 1)
    inside = np.einsum("nsi,sij,nsj->ns", rel, np.linalg.pinv(cov), rel) <= CHI2_2_95
    share = inside[:, 1:].mean()  # the rest sample does not move
    assert share == pytest.approx(0.95, abs=0.02)
    k = -1
    a, b = result.semi_axes_mm[k]
    values = np.linalg.eigvalsh(cov[k])
    assert a == pytest.approx(math.sqrt(CHI2_2_95 * values[1]), rel=1e-9)
    assert b == pytest.approx(math.sqrt(CHI2_2_95 * values[0]), rel=1e-9)
    major = np.array([math.cos(result.angle_rad[k]), math.sin(result.angle_rad[k])])
    assert major @ cov[k] @ major == pytest.approx(values[1], rel=1e-9)


def test_a_source_without_spread_moves_nothing_and_the_ranking_is_by_spread():
    result = small_analysis(infill_sd_pct=0.0)
    spread = {s.name: s.rms_spread_mm for s in result.sources}
    assert spread["infill"] == pytest.approx(0.0, abs=1e-12)  # round-off of the batched statics
    assert [s.rms_spread_mm for s in result.sources] == sorted(spread.values(), reverse=True)
    assert sum(s.share for s in result.sources) == pytest.approx(1.0)
    assert "table scatter" not in spread  # Table I gives no scatter per row
    doubled = small_analysis(thickness_sd_mm=0.1)
    ratio = ({s.name: s.rms_spread_mm for s in doubled.sources}["thickness"]
             / {s.name: s.rms_spread_mm for s in small_analysis().sources}["thickness"])
    assert ratio == pytest.approx(2.0, rel=0.1)  # nearly linear in a small error


def test_friction_against_a_frictionless_design_bends_it_less():
    result = small_analysis(infill_sd_pct=0.0, thickness_sd_mm=0.0, joint_play_rad=0.0,
                            mu_range=(0.1, 0.1))
    _, s = template()
    # every sample has mu = 0.1 and nothing else: the same finger, less bent than the nominal
    assert np.allclose(result.tips_mm, result.tips_mm[0], atol=1e-12)
    nominal_x = result.nominal_mm[-1, 0]
    assert result.tips_mm[0, -1, 0] > nominal_x  # a less curled finger reaches farther along x


def test_deterministic_for_a_seed():
    design, s = template()
    one, two = analyse_finger(design, s, 50, 3), analyse_finger(design, s, 50, 3)
    other = analyse_finger(design, s, 50, 4)
    assert np.array_equal(one.tips_mm, two.tips_mm) and one.sources == two.sources
    assert not np.array_equal(one.tips_mm, other.tips_mm)


def test_a_tables_own_scatter_is_sampled_when_it_has_one():
    design, s = template()
    table = s.tables[0]
    assert stiffness_scatter_at(table, 50.0) is None

    scattered = tuple(dataclasses.replace(t, k_sd=tuple(0.05 * k for k in t.stiffness_nmm_per_rad))
                      for t in s.tables)  # a calibrated table's k_sd column
    assert stiffness_scatter_at(scattered[0], 37.0) == pytest.approx(0.05)
    result = analyse(printed_finger(design, dataclasses.replace(s, tables=scattered)),
                     tolerances_of(design.tolerances, s), 300, 0)
    names = [source.name for source in result.sources]
    assert "table scatter" in names and set(names) == set(SOURCES)
    spread = {source.name: source.rms_spread_mm for source in result.sources}
    assert spread["table scatter"] > 0


def test_the_fabrication_errors_are_overridable_under_tolerances():
    text = SIXTH.read_text() + ("tolerances: {infill_sd_pct: 0.5, thickness_sd_mm: 0.02, "
                                "joint_play_rad: 0.01, mu_range: [0.05, 0.1], samples: 30, seed: 9}\n")
    design = parse_design(text, SIXTH)
    assert design.tolerances == ToleranceSpec(0.5, 0.02, 0.01, (0.05, 0.1), 30, 9)
    assert load_design(SIXTH).tolerances == ToleranceSpec()  # the defaults the README states
    for bad, message in (("mu_range: [0.2, 0.1]", "tolerances.mu_range: must be [low, high] with low <= high"),
                         ("infill_sd_pct: -1", "tolerances.infill_sd_pct: must be from 0 to 50"),
                         ("samples: 0", "tolerances.samples: must be from 1 to 100000 samples"),
                         ("seed: -1", "tolerances.seed: must be a whole number"),
                         ("joint_play_rad: loose", "tolerances.joint_play_rad: must be a number"),
                         ("width: 3", "tolerances.width: unknown field")):
        with pytest.raises(DesignError, match=message.replace("[", r"\[").replace("]", r"\]")):
            parse_design(SIXTH.read_text() + f"tolerances: {{{bad}}}\n", SIXTH)


def test_fabgen_tolerance_prints_the_ranking(tmp_path):
    result = CliRunner().invoke(app, ["tolerance", str(SIXTH), "--samples", "60", "--seed", "2"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].startswith("sixth: 60 sampled fingers (seed 2), fingertip RMS spread ")
    ranked = [line for line in lines if line.startswith("sixth: 1. ")]
    assert len(ranked) == 1 and "of the variance" in ranked[0]
    assert lines[-1].startswith("sixth: widest 95 % ellipse at ")
    assert not list(tmp_path.iterdir())  # it writes nothing
    bad = CliRunner().invoke(app, ["tolerance", str(SIXTH), "--samples", "0"])
    assert bad.exit_code == 2 and "--samples: must be from 1 to 100000, got 0" in bad.output
    fingers = tolerance(SIXTH, 20, 1)
    assert fingers[0].record.samples == 20 and len(fingers[0].record.ellipses) == 21

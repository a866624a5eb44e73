"""Table I, the stiffness <-> infill mappings, quantisation and eq. (13) scaling."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import PchipInterpolator

from fabgen.errors import DesignError
from fabgen.materials import (FlexureGeometry, builtin_table, infill_for, parse_table,
                              plan_infill, property_at, scale_to_geometry, stiffness_at,
                              stiffness_range)
from fabgen.materials.table import COLUMNS
from fabgen.pipeline import solve

from conftest import SECOND, SIXTH

TABLE = builtin_table("tpu-table1")
X = TABLE.column("infill_pct")
K = TABLE.column("stiffness_nmm_per_rad")


def test_table_is_the_papers():
    assert TABLE.infill_pct == (10, 30, 50, 70, 90, 100)
    assert TABLE.stiffness_nmm_per_rad == (4.6930, 6.0526, 9.0789, 28.6403, 41.4474, 46.052)
    assert TABLE.geometry == FlexureGeometry(13.0, 2.5, 21.0)


def test_table_consistency_as_documented():
    e = TABLE.column("young_modulus_mpa")
    assert np.allclose(K / e, 4.386, rtol=1e-3)  # k / E is constant: linear FEM
    beam = 21 * 2.5**3 / 12 / 13
    assert (K / e).mean() / beam == pytest.approx(2.09, abs=0.01)
    kl = TABLE.column("lateral_stiffness_nmm_per_rad")
    kt = TABLE.column("torsional_stiffness_nmm_per_rad")
    assert np.allclose(kl[:-1] / K[:-1], (21 / 2.5) ** 2, rtol=2e-3)  # beam theory (w/t)²
    assert kl[-1] / K[-1] / (kl[0] / K[0]) == pytest.approx(1.17, abs=0.01)  # the 100 % row
    assert kt[-1] / K[-1] / (kt[0] / K[0]) == pytest.approx(1.17, abs=0.01)


@pytest.mark.parametrize("mapping", ["pchip", "linear"])
def test_interpolation_passes_through_every_row(mapping):
    for column in COLUMNS[1:]:
        assert np.allclose(property_at(TABLE, column, X, mapping), TABLE.column(column), rtol=1e-12)
    assert np.allclose(infill_for(TABLE, K, mapping), X, rtol=1e-9)


def test_proportional_passes_through_the_top_row_and_zero():
    assert stiffness_at(TABLE, 100.0, "proportional") == pytest.approx(46.052)
    assert stiffness_at(TABLE, 50.0, "proportional") == pytest.approx(23.026)


def test_pchip_is_monotone_and_equals_scipy():
    x = np.linspace(10, 100, 9001)
    k = stiffness_at(TABLE, x, "pchip")
    assert np.all(np.diff(k) > 0)
    for column in COLUMNS[1:]:
        ours = property_at(TABLE, column, x, "pchip")
        assert np.allclose(ours, PchipInterpolator(X, TABLE.column(column))(x), rtol=1e-12)


@given(st.floats(4.693, 46.052), st.sampled_from(["pchip", "linear", "proportional"]))
def test_infill_then_stiffness_is_the_identity(k, mapping):
    if mapping == "proportional" and k < stiffness_range(TABLE, mapping)[0]:
        return
    infill = infill_for(TABLE, np.array([k]), mapping)
    assert stiffness_at(TABLE, infill, mapping)[0] == pytest.approx(k, rel=1e-9)


def test_proportional_reproduces_the_papers_first_synergy_infill():
    design, (solution,) = solve(SIXTH.with_name("soft-sixthfinger.yaml"))
    infill = infill_for(TABLE, solution.stiffness_nmm_per_rad, "proportional")
    paper = np.array([14.3, 16.7, 20, 25, 33.4, 50, 100])
    print("proportional infill:", np.round(infill, 2), "paper:", paper)
    assert np.max(np.abs(infill - paper)) < 0.3


def test_quantised_infill_and_the_stiffness_it_really_gives():
    k = np.array([6.593, 15.284, 46.052])
    for step in (1, 2.5, 5):
        plan = plan_infill(TABLE, k, "pchip", step)
        assert np.allclose(np.round(plan.infill_pct / step) * step, plan.infill_pct)
        assert np.all(np.abs(plan.infill_pct - plan.infill_exact_pct) <= step / 2 + 1e-9)
        assert np.allclose(plan.stiffness_quantised_nmm_per_rad,
                           stiffness_at(TABLE, plan.infill_pct, "pchip"))
    # a step that does not divide the range stays inside the table
    plan = plan_infill(TABLE, np.array([4.7, 46.0]), "pchip", 7)
    assert plan.infill_pct[0] >= 10 and plan.infill_pct[1] <= 100


def test_eq13_scales_with_width_thickness_cubed_over_length():
    scaled = scale_to_geometry(TABLE, FlexureGeometry(26.0, 5.0, 42.0))
    factor = 2 * 2**3 / 2  # w × 2, t × 2 (cubed), l × 2
    assert np.allclose(scaled.column("stiffness_nmm_per_rad"), factor * K)
    assert np.allclose(scaled.column("lateral_stiffness_nmm_per_rad"),
                       2 * 2**3 / 2 * TABLE.column("lateral_stiffness_nmm_per_rad"))
    assert scaled.young_modulus_mpa == TABLE.young_modulus_mpa
    # against the beam formula itself: k = E w t^3 / (12 l) scales the same way
    def beam(g): return g.width_mm * g.thickness_mm**3 / (12 * g.length_mm)
    assert factor == pytest.approx(beam(scaled.geometry) / beam(TABLE.geometry))


def test_custom_table_errors_name_the_problem():
    good = "# geometry: length_mm=13 thickness_mm=2.5 width_mm=21\n" + ",".join(COLUMNS) + \
        "\n10,1,4,300,20\n50,2,9,600,40\n"
    assert parse_table(good, "mine").stiffness_nmm_per_rad == (4.0, 9.0)
    with pytest.raises(DesignError, match="increase strictly"):
        parse_table(good.replace("50,2,9", "50,2,3"), "mine")
    with pytest.raises(DesignError, match="geometry"):
        parse_table(good.split("\n", 1)[1], "mine")
    with pytest.raises(DesignError, match="lacks columns stiffness_nmm_per_rad"):
        parse_table(good.replace(",stiffness_nmm_per_rad,", ",k,"), "mine")
    with pytest.raises(DesignError, match="unknown column 'E'"):
        parse_table(good.replace("young_modulus_mpa", "E"), "mine")


def test_second_template_uses_proportional_and_stays_in_range():
    _, (solution,) = solve(SECOND)
    assert solution.infill.mapping == "proportional"
    assert np.all((solution.infill.infill_pct >= 10) & (solution.infill.infill_pct <= 100))


def test_mappings_are_the_enum_and_accept_its_text():
    from fabgen.enums import InfillMapping
    from fabgen.materials import MAPPINGS

    assert MAPPINGS == ("pchip", "linear", "proportional") == InfillMapping.values()
    x = np.linspace(10, 100, 7)
    for mapping in InfillMapping:
        assert np.array_equal(stiffness_at(TABLE, x, mapping), stiffness_at(TABLE, x, mapping.value))
        plan = plan_infill(TABLE, np.array([9.0]), mapping.value, 1)
        assert plan.mapping is mapping
    with pytest.raises(ValueError):
        stiffness_at(TABLE, x, "cubic")


@pytest.mark.parametrize("chosen", [None, [40.0, 55.0, 30.0, 70.0, 45.0]])
def test_joints_on_equal_tables_are_planned_together_with_each_joints_own_figures(chosen):
    from fabgen.enums import InfillMapping
    from fabgen.solution import _plan_per_joint

    g = TABLE.geometry
    wide = FlexureGeometry(g.length_mm, g.thickness_mm, 1.5 * g.width_mm)
    tables = [scale_to_geometry(TABLE, g), scale_to_geometry(TABLE, wide), scale_to_geometry(TABLE, g),
              scale_to_geometry(TABLE, wide), scale_to_geometry(TABLE, g)]
    stiffness = np.array([20.0, 90.0, 35.0, 60.0, 50.0])
    together = _plan_per_joint(tables, stiffness, InfillMapping.PCHIP, 1.0, chosen)
    for j, table in enumerate(tables):  # one joint at a time, as it was planned before
        alone = plan_infill(table, stiffness[j:j + 1], InfillMapping.PCHIP, 1.0,
                            None if chosen is None else np.array(chosen[j:j + 1]))
        for name in ("infill_exact_pct", "infill_pct", "infill_rounded_pct",
                     "stiffness_quantised_nmm_per_rad", "young_modulus_mpa",
                     "lateral_stiffness_nmm_per_rad", "torsional_stiffness_nmm_per_rad"):
            assert getattr(together, name)[j] == getattr(alone, name)[0], (name, j)
    assert together.infill_pct[0] != together.infill_pct[1]  # the wide tables really differ

"""The material table format's calibration columns: optional E / lateral / torsional, k_sd, n, method."""

import hashlib

import numpy as np
import pytest

from fabgen.errors import DesignError
from fabgen.materials import builtin_table, parse_table, plan_infill, scale_to_geometry, unknown_outputs
from fabgen.materials import FlexureGeometry

HEADER = "# geometry: length_mm=13 thickness_mm=2.5 width_mm=21\n# print_settings: printer X; filament Y\n"
CALIBRATED = HEADER + ("infill_pct,stiffness_nmm_per_rad,k_sd,n,method\n"
                       "20,3.9,0.05,2,coupon-elastica\n50,9.8,0.1,2,coupon-elastica\n"
                       "100,40,0.4,1,coupon-elastica-1\n")


def test_a_calibrated_table_reads_without_modulus_lateral_or_torsional_columns():
    table = parse_table(CALIBRATED, "mine.csv")
    assert table.stiffness_nmm_per_rad == (3.9, 9.8, 40.0)
    assert table.k_sd == (0.05, 0.1, 0.4) and table.n == (2, 2, 1)
    assert table.method == ("coupon-elastica", "coupon-elastica", "coupon-elastica-1")
    assert table.unknown_columns == ("young_modulus_mpa", "lateral_stiffness_nmm_per_rad",
                                     "torsional_stiffness_nmm_per_rad")
    assert table.print_settings == "printer X; filament Y"
    assert table.sha256 == hashlib.sha256(CALIBRATED.encode()).hexdigest()


def test_the_unknown_columns_stay_unknown_through_a_plan_and_a_rescale():
    table = parse_table(CALIBRATED, "mine.csv")
    plan = plan_infill(table, np.array([5.0, 20.0]), "pchip", 1.0)
    assert np.all(np.isnan(plan.young_modulus_mpa)) and np.all(np.isnan(plan.lateral_stiffness_nmm_per_rad))
    assert np.all(np.isfinite(plan.stiffness_quantised_nmm_per_rad))
    scaled = scale_to_geometry(table, FlexureGeometry(26, 2.5, 21))
    assert scaled.lateral_stiffness_nmm_per_rad is None
    assert scaled.stiffness_nmm_per_rad == pytest.approx((1.95, 4.9, 20.0))
    assert scaled.k_sd == pytest.approx((0.025, 0.05, 0.2))  # sd scales like k
    message = unknown_outputs(table)
    assert "joints[].young_modulus_mpa" in message and "joints[].torsional_stiffness_nmm_per_rad" in message
    assert unknown_outputs(builtin_table("tpu-table1")) is None


@pytest.mark.parametrize("edit,message", [
    (("0.05,2", "-0.05,2"), "line 4: k_sd must be a finite number >= 0, got '-0.05'"),
    (("0.05,2", "0.05,1.5"), "line 4: n must be a whole number >= 1, got '1.5'"),
    (("0.05,2", "0.05,0"), "line 4: n must be a whole number >= 1, got '0'"),
    (("2,coupon-elastica\n50", "2,\n50"), "line 4: method must be a word of 1 to 40 printable characters"),
    (("stiffness_nmm_per_rad,", "k,"), "header: lacks columns stiffness_nmm_per_rad"),
    (("9.8,", "nan,"), "line 5: stiffness_nmm_per_rad must be a finite number > 0, got 'nan'"),
    (("9.8,", "3,"), "stiffness_nmm_per_rad must increase strictly with infill"),
])
def test_calibration_columns_are_checked(edit, message):
    with pytest.raises(DesignError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_table(CALIBRATED.replace(*edit, 1), "mine.csv")


def test_table_i_keeps_every_column_and_its_hash():
    table = builtin_table("tpu-table1")
    assert not table.unknown_columns and table.k_sd is None and table.method is None
    assert len(table.sha256) == 64

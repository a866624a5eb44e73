"""The whole-layer rule (fabgen.materials.process) against exact decimal arithmetic."""

from __future__ import annotations

from fractions import Fraction

import pytest

from fabgen.errors import FieldError
from fabgen.materials.process import (
    allowed_layer_heights_mm,
    nearest_whole_layer_thicknesses_mm,
    whole_layer_height_mm,
)


def exact_heights(nozzle: str, step: str) -> list[Fraction]:
    """Multiples of the step from 25 % to 75 % of the nozzle, in exact rational arithmetic."""
    n, s = Fraction(nozzle), Fraction(step)
    return [k * s for k in range(1, 1000) if n / 4 <= k * s <= 3 * n / 4]


def exact_choice(thickness: Fraction, heights: list[Fraction]) -> Fraction | None:
    dividing = [h for h in heights if (thickness / h).denominator == 1]
    return max(dividing) if dividing else None


@pytest.mark.parametrize("nozzle, step", [("0.4", "0.05"), ("0.6", "0.04"), ("0.25", "0.02"), ("0.8", "0.1")])
def test_allowed_heights_are_the_steps_between_a_quarter_and_three_quarters_of_the_nozzle(nozzle, step):
    assert allowed_layer_heights_mm(float(nozzle), float(step)) == pytest.approx(
        [float(h) for h in exact_heights(nozzle, step)], abs=1e-12)


def test_default_printer_gives_the_issues_heights():
    assert allowed_layer_heights_mm() == (0.1, 0.15, 0.2, 0.25, 0.3)
    chosen = whole_layer_height_mm(2.5)
    assert (chosen.layer_height_mm, chosen.layers) == (0.25, 10)


def test_every_thickness_in_hundredths_agrees_with_an_exact_search():
    heights = exact_heights("0.4", "0.05")
    for hundredths in range(5, 601):
        thickness = Fraction(hundredths, 100)
        expected = exact_choice(thickness, heights)
        if expected is None:
            with pytest.raises(FieldError):
                whole_layer_height_mm(float(thickness))
            continue
        got = whole_layer_height_mm(float(thickness))
        assert got.layer_height_mm == pytest.approx(float(expected), abs=1e-12), thickness
        assert got.layers == thickness / expected


def test_refusal_names_the_thickness_and_the_nearest_that_work():
    with pytest.raises(FieldError) as caught:
        whole_layer_height_mm(2.57)
    error = caught.value
    assert error.field == "thickness_mm"
    assert "2.57 mm" in error.reason and "2.55 mm (17 x 0.15 mm)" in error.reason
    assert "2.6 mm (13 x 0.2 mm)" in error.reason
    assert error.within("module.flexure").message.startswith("module.flexure.thickness_mm: 2.57 mm")


def test_nearest_thicknesses_are_the_closest_whole_layer_values_on_each_side():
    heights = exact_heights("0.4", "0.05")
    multiples = sorted({k * h for h in heights for k in range(1, 80)})
    for hundredths in (13, 257, 333, 401, 599):
        thickness = Fraction(hundredths, 1000) * 10
        below, above = nearest_whole_layer_thicknesses_mm(float(thickness))
        exact_below = max(m for m in multiples if m < thickness)
        exact_above = min(m for m in multiples if m > thickness)
        assert below.thickness_mm == pytest.approx(float(exact_below))
        assert above.thickness_mm == pytest.approx(float(exact_above))
        assert below.layers * below.layer_height_mm == pytest.approx(below.thickness_mm)
    below, above = nearest_whole_layer_thicknesses_mm(0.05)
    assert below is None and above.thickness_mm == pytest.approx(0.1)


@pytest.mark.parametrize("kwargs, field", [({"thickness_mm": 0}, "thickness_mm"),
                                           ({"thickness_mm": float("nan")}, "thickness_mm"),
                                           ({"thickness_mm": 2.5, "nozzle_mm": -0.4}, "nozzle_mm"),
                                           ({"thickness_mm": 2.5, "layer_step_mm": 0.35}, "layer_step_mm")])
def test_bad_printer_or_thickness_names_the_field(kwargs, field):
    with pytest.raises(FieldError) as caught:
        whole_layer_height_mm(**kwargs)
    assert caught.value.field == field

"""Issue 14's property for the assembly fields: a design builds with every check passing, or is refused
before any mesh with exit 2 and one line naming the field. Sampled over the ``assembly`` block of a
two-module finger whose middle link crosses."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


DESIGN = """fabgen: 1
name: two
module:
  flexure: {length_mm: 13, thickness_mm: 2.5, width_mm: 21, tab_mm: 4}
  link:    {length_mm: 14, height_mm: 16, width_mm: 25}
  tendon:  {offset_mm: 6, diameter_mm: 1.0, clearance_mm: 0.3}
assembly: %s
fingers:
  - name: f
    modules: 2
    actuation: {max_force_n: 2.0}
    target: {joint_trajectory: q.csv}
"""
TARGET = "f_n,q1,q2\n0,0,0\n0.5,-0.1,0.3\n1,-0.2,0.6\n"  # joint 1 bends back: switched, link 1 crosses


def _number(low, high):
    return st.floats(low, high, allow_nan=False).map(lambda v: round(v, 3))


blocks = st.fixed_dictionaries({
    "fit": st.fixed_dictionaries({"thickness_clearance_mm": _number(-0.1, 1.0),
                                  "width_clearance_mm": _number(0.0, 1.0),
                                  "depth_clearance_mm": _number(0.0, 2.0)}),
    "pin": st.fixed_dictionaries({"enabled": st.booleans(), "diameter_mm": _number(0.5, 5.0),
                                  "clearance_mm": _number(0.0, 1.0)}),
    "channel": st.fixed_dictionaries({"min_bend_radius_mm": _number(0.5, 12.0)}),
    "labels": st.fixed_dictionaries({"enabled": st.booleans(), "depth_mm": _number(0.2, 2.0)}),
    "mount": st.fixed_dictionaries({"screw": st.sampled_from(["M2", "M2.5", "M3", "M4"]),
                                    "count": st.sampled_from([1, 2]), "plate_mm": _number(0.0, 20.0),
                                    "exit_radius_mm": _number(0.5, 20.0)}),
    "tip": st.one_of(st.fixed_dictionaries({"termination": st.just("knot"),
                                            "knot_diameter_mm": _number(1.0, 8.0)}),
                     st.fixed_dictionaries({"termination": st.just("crimp"),
                                            "crimp_diameter_mm": _number(1.0, 6.0),
                                            "crimp_length_mm": _number(1.0, 10.0)})),
})


def _yaml(value) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_yaml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


EXAMPLES = 60 if os.environ.get("CI") == "true" else 25
OUTCOMES: list[str] = []


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("property")


@settings(max_examples=EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(block=blocks)
def test_every_assembly_either_builds_passing_or_is_refused_naming_its_field(folder, block):
    """tests/property_designs.outcome builds it: a refusal after any mesh, or a failed check, is a crash."""
    from property_designs import DesignCase, outcome

    with tempfile.TemporaryDirectory(dir=folder) as work:
        result = outcome(DesignCase(DESIGN % _yaml(block), {"q.csv": TARGET}), Path(work))
        assert result.kind in ("built", "refused"), f"{result.detail}\n{block}"
        if result.kind == "refused":
            field = result.detail.split(": ", 1)[0]
            assert "\n" not in result.detail and field.startswith(("assembly.", "fingers[0]", "module.")), \
                result.detail
            assert not (Path(work) / "out").exists()  # nothing written
        OUTCOMES.append("built" if result.kind == "built" else field)


def test_the_sample_builds_some_designs(folder):
    """The property must not pass by refusing everything (it runs here if it has not run yet)."""
    from collections import Counter

    if not OUTCOMES:
        test_every_assembly_either_builds_passing_or_is_refused_naming_its_field(folder)

    print("\n", Counter(OUTCOMES).most_common())
    assert "built" in OUTCOMES

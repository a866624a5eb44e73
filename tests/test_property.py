"""Property (issue 14 §3): every design over the documented ranges builds with all checks passing,
or is refused before any mesh with one line naming the field; only a real link collision may fail
after the build. A bounded number of examples here; bench/bench_property.py runs thousands.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings

from property_designs import DesignCase, designs, outcome

EXAMPLES = 60 if os.environ.get("CI") == "true" else 25


@settings(max_examples=EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(designs())
def test_a_design_builds_valid_or_is_refused_before_any_mesh(case):
    with tempfile.TemporaryDirectory() as folder:
        result = outcome(case, Path(folder))
        assert result.kind != "crash", f"{result.detail}\n{case.yaml}"
        if result.kind == "refused":
            assert "\n" not in result.detail and ": " in result.detail
            assert not (Path(folder) / "out").exists()  # nothing written


def test_the_outcome_tells_a_crash_from_a_refusal_and_a_collision(tmp_path, monkeypatch):
    """The harness itself: a refusal after a mesh and any failed check but a collision are crashes."""
    import fabgen.fabrication as fabrication
    import fabgen.validation as validation
    from fabgen.errors import DesignError

    from conftest import TEMPLATES

    case = DesignCase((TEMPLATES / "soft-sixthfinger.yaml").read_text(),
                      {"first-synergy.csv": (TEMPLATES / "first-synergy.csv").read_text()})

    def run(name: str):
        (tmp_path / name).mkdir()
        return outcome(case, tmp_path / name)

    assert run("as-is").kind == "built"
    real = fabrication.build_part

    def late(plan):
        real(plan)
        raise DesignError("fingers[0].module.link.length_mm", "too late")

    monkeypatch.setattr(fabrication, "build_part", late)
    late_refusal = run("late")
    assert late_refusal.kind == "crash" and "refused after 1 meshes" in late_refusal.detail
    monkeypatch.setattr(fabrication, "build_part", real)
    monkeypatch.setattr(validation, "motion_check", lambda *a: ("motion.collision", False, "x", "y", {}))
    assert run("collision").kind == "collision"
    monkeypatch.setattr(validation, "mesh_checks", lambda part: iter([("mesh.closed", False, "x", "y", {})]))
    failed = run("open")
    assert failed.kind == "crash" and "mesh.closed" in failed.detail

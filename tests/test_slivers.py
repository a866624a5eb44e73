"""Faces that vanish in float32: a part's mesh keeps every face's area in an exported STL.

The 1,000-design property run (issue 14 §3) found labelled flexures whose float64
mesh passed the build's check but whose STL, in print orientation, held faces of
zero area: needles 1.3e-7 mm thin that float32 rounding flattened. The part
builder now removes every face thinner than ``sliver_tolerance_mm`` (a share of the
part's reach that float32 rounding cannot cross), and labels drop their outline's
micron segments; these tests hold that design's parts, and every template's, to it
in the STL bytes.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import TEMPLATES

from fabgen.export.stl import export_stl, read_stl
from fabgen.fabrication import build_part, plan_parts
from fabgen.fabrication.printing import orientation_of
from fabgen.geometry import parts as geometry_parts
from fabgen.geometry.mesh import mesh_topology
from fabgen.masses import print_transform
from fabgen.pipeline import solve

DATA = Path(__file__).parent / "data"

#: the property run's design (seed 0, example 41), its second finger on its own
FOUND = """fabgen: 1
name: found
checks: {min_wall_mm: 0.8}
module: {flexure: {length_mm: 19.350240188537413, thickness_mm: 3.7, width_mm: 31.258080304560433,
                   tab_mm: 5.953920058011511},
         link: {length_mm: 20.83872020304029, height_mm: 23.815680232046045, width_mm: 37.21200036257194},
         tendon: {offset_mm: 8.930880087017266, diameter_mm: 1.4884800145028778,
                  clearance_mm: 0.44654400435086333, chamfer_mm: 0.5953920058011511}}
material: {flexure: tpu-table1, mapping: pchip, infill_step_pct: 1.0}
fingers:
  - name: f2
    modules: 3
    target:
      joint_trajectory: property_three_joints.csv
"""


def _stl_faults(path):
    """(part, degenerate faces) of every part of a design as its STL prints it."""
    design, solutions = solve(path)
    for solution in solutions:
        for plan in plan_parts(solution, design):
            part = build_part(plan)
            data = export_stl(part, print_transform(part.vertices_mm, orientation_of(plan)))
            vertices, faces = read_stl(data)
            yield plan.name, mesh_topology(vertices, faces).degenerate_faces


@pytest.fixture
def found(tmp_path):
    shutil.copy(DATA / "property_three_joints.csv", tmp_path / "property_three_joints.csv")
    (tmp_path / "design.yaml").write_text(FOUND)
    return tmp_path / "design.yaml"


def test_the_property_runs_flexures_keep_every_face_in_their_stl(found):
    faults = dict(_stl_faults(found))
    assert any(name.startswith("flexure") for name in faults)
    assert not any(faults.values()), faults


def test_without_the_sliver_removal_the_found_design_does_lose_faces(found, monkeypatch):
    """The check above can fail: with the old 10 nm criterion the same parts do lose faces."""
    from fabgen.geometry import text

    monkeypatch.setattr(geometry_parts, "_has_slivers", _old_has_slivers)
    monkeypatch.setattr(text, "LABEL_SIMPLIFY_MM", 0.0)
    text.label_section.cache_clear()
    try:
        faults = dict(_stl_faults(found))
    finally:
        text.label_section.cache_clear()
    assert sum(faults.values()) > 0


def _old_has_slivers(vertices, faces):
    from fabgen.geometry.mesh import DEGENERATE_AREA_FRAC, face_areas

    diagonal_sq = float(np.sum(np.ptp(vertices, axis=0) ** 2))
    return bool(np.any(face_areas(vertices, faces) <= DEGENERATE_AREA_FRAC * diagonal_sq))


@pytest.mark.parametrize("template", sorted(TEMPLATES.glob("*.yaml")), ids=lambda p: p.stem)
def test_no_template_part_has_a_face_thinner_than_the_tolerance(template):
    design, solutions = solve(template)
    for solution in solutions:
        for plan in plan_parts(solution, design):
            part = build_part(plan)
            assert not geometry_parts._has_slivers(part.vertices_mm, part.faces), plan.name

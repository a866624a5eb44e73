"""Refused before building what the build would refuse (issue 14 §3), each from the check's own rule.

A design either builds with every check passing or is refused with one line naming
the field, at load or at solve, before any mesh is made. Each rule here is tied to
the check it stands in for: the smallest value a refusal names works and a little
less does not, the clearance a tendon needs is what ``tendon.path`` measures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fabgen.fabrication as fabrication
from fabgen.design import load_design
from fabgen.design.consistency import link_shape_fields, min_clearance_mm
from fabgen.enums import ChannelKind
from fabgen.errors import DesignError, SolveError
from fabgen.geometry.shapes import (CIRCULAR_SEGMENTS, GEODESIC_INRADIUS, LinkShape,
                                    channel_bore_radius_mm)
from fabgen.pipeline import build, solve, validate

from conftest import SECOND, SIXTH


@pytest.fixture
def no_mesh(monkeypatch):
    """Fail the test if a mesh is made: every refusal here must come before."""
    def refuse(plan):
        raise AssertionError(f"a mesh was made ({plan.name}) before the refusal")

    monkeypatch.setattr(fabrication, "build_part", refuse)


def refusal(path) -> DesignError:
    with pytest.raises(DesignError) as info:
        solve(path)
    return info.value


# ---------------------------------------------------------------- the tendon's channel

def test_the_bore_constants_are_manifold3ds():
    """The straight channel's 32 flats and the geodesic sphere's facets, measured."""
    from manifold3d import Manifold

    from fabgen.geometry import parts

    assert parts.CIRCULAR_SEGMENTS == CIRCULAR_SEGMENTS
    mesh = Manifold.sphere(1.0, CIRCULAR_SEGMENTS).to_mesh()
    v, f = np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts)
    normal = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    inradius = float(np.min(np.abs(np.sum(normal * v[f[:, 0]], axis=1))))
    assert inradius == pytest.approx(GEODESIC_INRADIUS, abs=1e-5)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0)  # its vertices on the sphere
    assert channel_bore_radius_mm(2.0, ChannelKind.STRAIGHT) == pytest.approx(math.cos(math.pi / 32))


def _link(clearance_mm: float, tendon_mm: float, kind: ChannelKind) -> LinkShape:
    """A link as fabrication plans one: a straight one upright, a crossing one on its side (its smooth S)."""
    scale = max(1.0, tendon_mm)
    crossing = kind is ChannelKind.CROSSING
    return LinkShape(length_mm=20 * scale, height_mm=16 * scale, width_mm=25 * scale,
                     flexure_thickness_mm=2.5, flexure_width_mm=21, tab_mm=4, pocket_clearance_mm=0.15,
                     tendon_offset_mm=6 * scale, channel_diameter_mm=tendon_mm + clearance_mm,
                     chamfer_mm=0.4, entry_side=1, exit_side=-1 if crossing else 1,
                     has_proximal_pocket=True, has_distal_pocket=True, thickness_clearance_mm=0.0,
                     depth_clearance_mm=0.3, bend_radius_mm=5.0, printed_on_side=crossing, layer_mm=0.2)


def _tendon_path_passes(shape: LinkShape, tendon_mm: float) -> bool:
    """validate's own ``tendon.path`` check on the built link."""
    from fabgen.geometry import build_link
    from fabgen.geometry.shapes import tendon_route_mm
    from fabgen.manifest import PartRecord
    from fabgen.validation.model import FingerPart
    from fabgen.validation.parts import tendon_checks

    from fabgen.geometry.shapes import channel_turning_rad
    from fabgen.masses import print_transform

    part = build_link(shape, "link")
    orientation = "link-side" if shape.printed_on_side else "link-upright"
    transform = print_transform(part.vertices_mm, orientation)  # as fabrication prints it
    record = PartRecord(file="parts/link.stl", role="link", module=1, material="ABS", infill_pct=None,
                        volume_mm3=part.volume_mm3, bounds_mm=part.bounds_mm, triangles=len(part.faces),
                        shape=shape, print_transform=tuple(map(tuple, transform)),
                        tendon_route_mm=tuple(map(tuple, tendon_route_mm(shape))),
                        print_orientation=orientation, channel_turning_rad=float(channel_turning_rad(shape)))
    row = next(tendon_checks(FingerPart(record, part.vertices_mm, part.faces), tendon_mm,
                             shape.entry_side, shape.exit_side))
    assert row[0] == "tendon.path"
    return bool(row[1])


@pytest.mark.parametrize("kind", [ChannelKind.STRAIGHT, ChannelKind.CROSSING])
@pytest.mark.parametrize("tendon_mm", [0.3, 1.0, 3.0])
def test_the_minimum_clearance_is_where_the_tendon_path_check_starts_to_pass(kind, tendon_mm):
    """The bore as printed (the tendon and BORE_MARGIN_MM): just enough passes, a little less does not."""
    need = min_clearance_mm(tendon_mm, kind)
    assert _tendon_path_passes(_link(need * 1.001, tendon_mm, kind), tendon_mm)
    assert not _tendon_path_passes(_link(need - 0.02, tendon_mm, kind), tendon_mm)


def test_a_clearance_of_zero_is_refused_with_the_minimum(design_copy, no_mesh):
    error = refusal(design_copy(SIXTH, {"clearance_mm: 0.3": "clearance_mm: 0"}))
    assert str(error) == ("module.tendon.clearance_mm: a 1 mm tendon needs at least 0.1757 mm to "
                          "pass the 32-sided bore of a straight channel as printed with 0.15 mm to spare "
                          "(the tendon.path check), got 0")


def test_a_crossing_channel_needs_more_clearance_refused_at_solve(design_copy, no_mesh):
    """The second template's proximal joint is switched: link-01 crosses, known only at solve."""
    def design(clearance: str):
        # a knot small enough for the tip to seat it without a jog, which would cost its upright bore
        path = design_copy(SECOND, {"clearance_mm: 0.3": f"clearance_mm: {clearance}"})
        path.write_text(path.read_text() + "assembly: {tip: {knot_diameter_mm: 1.8}}\n")
        return path

    path = design("0.18")
    load_design(path)  # every channel is straight as far as the load can tell: it loads
    error = refusal(path)
    assert error.field == "fingers[0].module.tendon.clearance_mm"
    assert "at least 0.1831 mm to pass link-01-crossing's crossing channel" in str(error)
    solve(design("0.1831"))


# ---------------------------------------------------------------- link shapes

def _short_crossing(design_copy, length_mm):
    """second-synergy with its crossing link (module 1) ``length_mm`` long, bent at 1 mm (its S fits)."""
    path = design_copy(SECOND, {"modules: 7": f"modules: [{{link: {{length_mm: {length_mm}}}}}, {{}}, {{}}, {{}}, "
                                              "{}, {}, {}]"})
    path.write_text(path.read_text() + "assembly: {channel: {min_bend_radius_mm: 1}}\n")
    return path


def test_a_link_shape_problem_is_named_by_its_field_with_the_smallest_value(design_copy, no_mesh):
    error = refusal(_short_crossing(design_copy, 10))
    assert error.field == "fingers[0].modules[0].link.length_mm"
    text = str(error)
    assert "link-01-crossing: the crossing channel would cut a flexure pocket" in text
    smallest = float(text.split("the smallest link.length_mm that works is ")[1].split()[0])
    assert 12 < smallest < 13  # its walls to the pockets hold checks.min_wall_mm
    solve(_short_crossing(design_copy, smallest))
    with pytest.raises(DesignError, match="the crossing channel leaves 0.79"):
        solve(_short_crossing(design_copy, round(smallest - 0.01, 2)))


def test_the_value_a_refusal_names_builds_and_validates(design_copy, tmp_path):
    text = str(refusal(_short_crossing(design_copy, 10)))
    smallest = text.split("the smallest link.length_mm that works is ")[1].split()[0]
    result = build(_short_crossing(design_copy, smallest), tmp_path / "out", report=False)
    assert validate(result.out_dir).passed


def test_link_shape_fields_are_the_parts_fabrication_plans():
    """The load-time shapes and fabrication's plan_parts agree link by link (the same construction)."""
    from fabgen.solution import solve_finger

    for template in (SIXTH, SECOND):
        design = load_design(template)
        solution = solve_finger(design, design.fingers[0])
        planned = {p.name: p.shape for p in fabrication.plan_parts(solution, design)
                   if isinstance(p.shape, LinkShape) and p.role != "coupon"}
        mine = dict(link_shape_fields(design.fingers[0], solution.stiffness.sides, design.assembly))
        assert set(mine) == set(planned)
        for name, values in mine.items():  # the assembly stage adds its features (and the tip's jog radius)
            given = {k: v for k, v in values.items() if not (name.endswith("tip") and k == "bend_radius_mm")}
            assert {k: getattr(planned[name], k) for k in given} == given, name


# ---------------------------------------------------------------- along the finger

@pytest.mark.parametrize("field, value, reason", [
    ("diameter_mm", 0.8, "one tendon runs through every link"),
    ("offset_mm", 6.5, "eq. (10) holds only when both channel mouths are at the same offset h"),
])
def test_what_one_tendon_fixes_must_be_the_same_along_the_finger(design_copy, field, value, reason):
    path = design_copy(SIXTH, {"modules: 7": f"modules: [{{}}, {{}}, {{tendon: {{{field}: {value}}}}}, "
                                            "{}, {}, {}, {}]"})
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert info.value.field == f"fingers[0].modules[2].tendon.{field}"
    assert reason in str(info.value) and "anchor" not in str(info.value)


def test_channel_clearances_may_differ_per_module_and_each_link_follows_its_own(design_copy, tmp_path):
    """The tendon's clearance is a module's; the pockets' fit is the design's (assembly.fit)."""
    modules = "modules: [{}, {}, {tendon: {clearance_mm: 0.5}}, {}, {tendon: {clearance_mm: 0.2}}, {}, {}]"
    result = build(design_copy(SIXTH, {"modules: 7": modules}), tmp_path / "out", report=False)
    report = validate(result.out_dir)
    assert report.passed, report.failures
    from fabgen.manifest import read_manifest

    manifest = read_manifest((result.out_dir / "sixth" / "manifest.json").read_bytes(), "manifest.json")
    channels = {p.stem: p.shape.channel_diameter_mm for p in manifest.link_parts}
    assert channels["link-03-straight"] == 1.5 and channels["link-05-straight"] == 1.2
    assert channels["link-04-straight"] == 1.3
    fits = {r.item: r.required for r in report.results if r.check == "fit.pocket"}
    assert set(fits.values()) == {"0/0.15/0.3 ± 0.01 mm"}


# ---------------------------------------------------------------- infill, force, plates

def test_an_infill_step_of_1e_5_prints_as_designed(design_copy, tmp_path):
    """Today's formatter holds 10 digits: a step of 0.00001 % is written exactly (plate.infill passes)."""
    result = build(design_copy(SIXTH, {"infill_step_pct: 1": "infill_step_pct: 0.00001"}),
                   tmp_path / "out", report=False)
    infill = result.solutions[0].infill.infill_pct.tolist()
    assert any(round(v, 4) != v for v in infill)  # more digits than a 1 % step has
    report = validate(result.out_dir)
    infill_checks = [r.passed for r in report.results if r.check == "plate.infill"]
    assert infill_checks and all(infill_checks)  # every plate that holds flexures


def test_an_empty_force_window_says_no_force_fits():
    from fabgen.mechanics.scale import material_window

    relative = np.array([1.0, 9.0])
    narrow = material_window(relative, 1.0, 1.0, 9.0 * (1 + 1e-11))  # ratios span all the material does
    with pytest.raises(SolveError) as info:
        narrow.scaling("fixed-force", 2.0)
    assert "no force fits: the stiffness ratios span 9x, all the material covers, which leaves only 1 N" \
        in str(info.value)
    tight = material_window(relative, 1.0, 1.0, 9.0 * (1 + 1e-5))  # 4 digits show nothing, 8 do
    with pytest.raises(SolveError, match=r"a force between 1 and 1.00001 N fits"):
        tight.scaling("fixed-force", 2.0)


def test_parts_larger_than_the_bed_are_refused_before_any_mesh(design_copy, no_mesh):
    error = refusal(design_copy(SIXTH, {"width_mm: 25": "width_mm: 195"}))
    assert error.field == "printer.bed_mm" and "larger than the ABS plate takes" in str(error)


def test_what_the_print_stage_refuses_is_refused_before_any_mesh(design_copy, no_mesh, monkeypatch):
    """The print stage runs on the parts' bounding boxes first: its refusals come before the meshes."""
    import fabgen.export.threemf as threemf
    from fabgen.errors import ExportError

    def refuse(*args, **kwargs):
        raise ExportError("plate 'sixth-tpu': a refusal of the print stage")

    monkeypatch.setattr(threemf, "export_3mf", refuse)
    error = refusal(design_copy(SIXTH))
    assert str(error) == ("fingers[0]: its parts cannot be laid out for printing: plate 'sixth-tpu': "
                          "a refusal of the print stage")


def test_the_tab_inset_is_the_plates(design_copy, no_mesh):
    from fabgen.design import consistency
    from fabgen.export import plate

    assert consistency.TAB_INSET_MM == plate.TAB_INSET_MM
    with pytest.raises(DesignError, match=r"^module.flexure.length_mm: must be more than 0.02 mm"):
        load_design(design_copy(SIXTH, {"length_mm: 13": "length_mm: 0.02"}))
    load_design(design_copy(SIXTH, {"length_mm: 13": "length_mm: 0.021"}))  # the plates take it
    with pytest.raises(SolveError, match=r"where its links touch"):  # the statics do not
        solve(design_copy(SIXTH, {"length_mm: 13": "length_mm: 0.021"}))


def test_a_refusal_at_solve_is_one_line_with_exit_2(design_copy):
    from typer.testing import CliRunner

    from fabgen.cli import app

    path = _short_crossing(design_copy, 10)
    done = CliRunner().invoke(app, ["build", str(path), "-o", str(path.parent / "out"), "-q"])
    assert done.exit_code == 2 and done.output.count("\n") == 1, done.output
    assert done.output.startswith("error: fingers[0].modules[0].link.length_mm: link-01-crossing")
    assert not (path.parent / "out").exists()

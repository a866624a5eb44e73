"""The flexures' stiffness survives the user's own PrusaSlicer profile, and their tabs print solid (issue 9).

The TPU plate is made from a real build's parts with fabgen's export API
(every stiffness setting per object, a 100 % modifier on each tab), then
sliced by PrusaSlicer 2.5 twice: with fabgen's own plate profile, and with a
hostile user profile the test writes (0.2 mm layers, 3 perimeters, 5 top /
4 bottom solid layers, 15 % gyroid, and the rest of PrusaSlicer's defaults
that add material: minimum shell thickness, solid small areas, vertical
shells, Arachne walls, wider lines, no infill anchors, infill every 2
layers). The hostile profile keeps a first layer as thick as the flexure
layers, as the profiles and the README require, because PrusaSlicer sets the
first-layer height for the whole plate: the last test shows what a 0.2 mm
first layer does.

Figures per flexure: see ``tests/fidelity.py``; ``bench/bench_print_fidelity.py``
prints them for both profiles.
"""

from __future__ import annotations

import pytest
from conftest import SIXTH
from fidelity import (built_parts, flexure_figures, flexure_plate, free_fill_filament_mm, solid_fill_filament_mm,
                      table, write_ini, write_tpu_plate)
from gcode import PRUSA_FEATURES, config_values, parse_toolpath
from slicers import prusa_slicer, slice_file

from fabgen.export.plate import layout_plate
from fabgen.export.threemf import export_3mf
from fabgen.materials.process import whole_layer_height_mm
from fabgen.pipeline import build

HOSTILE = {
    "layer_height": "0.2", "first_layer_height": "0.25", "perimeters": "3", "top_solid_layers": "5",
    "bottom_solid_layers": "4", "fill_density": "15%", "fill_pattern": "gyroid", "fill_angle": "0",
    "top_solid_min_thickness": "0.7", "bottom_solid_min_thickness": "0.5", "solid_infill_below_area": "70",
    "ensure_vertical_shell_thickness": "1", "extra_perimeters": "1", "thin_walls": "1",
    "perimeter_generator": "arachne", "infill_every_layers": "2", "solid_infill_every_layers": "3",
    "infill_only_where_needed": "1", "extrusion_width": "0.5", "perimeter_extrusion_width": "0.5",
    "external_perimeter_extrusion_width": "0.5", "infill_extrusion_width": "0.5",
    "solid_infill_extrusion_width": "0.5", "infill_overlap": "40%", "infill_anchor": "0", "infill_anchor_max": "0",
    "gap_fill_enabled": "1",
}
"""A user's own print profile, hostile to thin flexures."""
SAME = 0.05
"""Each flexure's sparse infill and bending proxy under the hostile profile, relative to fabgen's."""
AFFINE_OFFSET_PP = 2.3
"""PrusaSlicer's sparse infill is affine in the density (slicer notes): ``∝ infill + 2.3 pp``."""


@pytest.fixture(scope="module")
def fidelity(tmp_path_factory):
    prusa_slicer()
    work = tmp_path_factory.mktemp("fidelity")
    folder = build(SIXTH, work / "out").out_dir / "sixth"
    parts = {p.name: p for p in built_parts(folder)}
    thickness = next(p.shape["thickness_mm"] for p in parts.values() if p.role == "flexure")
    height = whole_layer_height_mm(thickness).layer_height_mm
    items, plate, own = write_tpu_plate(work, list(parts.values()), height)
    hostile = write_ini(work / "hostile.ini", HOSTILE)
    figures, texts = {}, {}
    for label, profile in (("fabgen", own), ("hostile", hostile)):
        text, _ = slice_file(plate, work / f"{label}.gcode", "--load", str(profile))
        path = parse_toolpath(text)
        assert not path.errors
        texts[label] = text
        figures[label] = {item.name: flexure_figures(path, item, parts[item.name], PRUSA_FEATURES) for item in items}
    return {"work": work, "parts": parts, "items": items, "height": height, "thickness": thickness,
            "figures": figures, "texts": texts, "plate": plate, "own": own}


def _by_infill(figures: dict) -> list:
    return sorted(figures.values(), key=lambda f: (f.infill_pct, f.name))


def test_the_hostile_profile_is_what_the_slicer_used(fidelity):
    config = config_values(fidelity["texts"]["hostile"])
    for key in ("perimeters", "top_solid_layers", "bottom_solid_layers", "fill_density", "fill_pattern",
                "layer_height", "solid_infill_below_area"):
        assert config[key] == HOSTILE[key], key


def test_no_layer_of_any_free_length_is_solid_under_the_hostile_profile(fidelity):
    layers = round(fidelity["thickness"] / fidelity["height"])
    rows = _by_infill(fidelity["figures"]["hostile"])
    print("\n" + table(rows, "PrusaSlicer 2.5, hostile user profile (free length; tabs apart)"))
    for row in rows:
        assert (row.layers, row.top_mm) == (layers, pytest.approx(fidelity["thickness"])), row.name
        assert row.solid_layers == 0 and row.solid == 0, row.name
        assert row.sparse_layers == layers, row.name


def test_plain_geometry_under_the_same_profile_is_mostly_solid(fidelity, tmp_path):
    """What the per-object settings prevent: the same flexures with only their infill per object."""
    items = [item for item in layout_plate(
        [(p.name, p.vertices_mm, p.faces) for p in fidelity["parts"].values() if p.role == "flexure"],
        "flat-flexure", infill_pct={n: p.infill_pct for n, p in fidelity["parts"].items() if p.role == "flexure"})]
    plate = tmp_path / "plain.3mf"
    plate.write_bytes(export_3mf(items, plate_name="plain"))
    text, _ = slice_file(plate, tmp_path / "plain.gcode", "--load", str(write_ini(tmp_path / "h.ini", HOSTILE)))
    path = parse_toolpath(text)
    rows = _by_infill({i.name: flexure_figures(path, i, fidelity["parts"][i.name], PRUSA_FEATURES) for i in items})
    print("\n" + table(rows, "PrusaSlicer 2.5, hostile profile, infill alone per object (before issue 9)"))
    assert all(row.solid_layers >= row.layers // 2 for row in rows)
    low, full = rows[0], rows[-1]
    assert low.proxy / full.proxy > 0.8  # the grading is gone: 35 % deposits nearly what 100 % does


def test_each_flexure_deposits_what_fabgens_profile_gives(fidelity):
    own, hostile = fidelity["figures"]["fabgen"], fidelity["figures"]["hostile"]
    print("\n" + table(_by_infill(own), "PrusaSlicer 2.5, fabgen's profile"))
    for name, mine in own.items():
        theirs = hostile[name]
        assert theirs.sparse == pytest.approx(mine.sparse, rel=SAME), name
        assert theirs.proxy == pytest.approx(mine.proxy, rel=SAME), name
        assert theirs.perimeter == pytest.approx(mine.perimeter, rel=SAME), name


def test_order_and_ratios_between_flexures_are_kept(fidelity):
    rows = {label: _by_infill(figures) for label, figures in fidelity["figures"].items()}
    for label, ordered in rows.items():
        infill = [r.infill_pct for r in ordered]
        for kind in ("sparse", "proxy"):
            values = [getattr(r, kind) for r in ordered]
            assert all(b > a for a, b, p, q in zip(values, values[1:], infill, infill[1:]) if q > p), (label, kind)
    stiffest = {label: ordered[-1] for label, ordered in rows.items()}
    for mine, theirs in zip(rows["fabgen"], rows["hostile"]):
        for kind in ("sparse", "proxy"):
            ratio_mine = getattr(mine, kind) / getattr(stiffest["fabgen"], kind)
            ratio_theirs = getattr(theirs, kind) / getattr(stiffest["hostile"], kind)
            assert ratio_theirs == pytest.approx(ratio_mine, rel=SAME), (mine.name, kind)


def test_tabs_print_solid_and_the_free_length_at_its_designed_infill(fidelity):
    rows = _by_infill(fidelity["figures"]["fabgen"])
    wall = 0.45
    for row in rows:
        part = fidelity["parts"][row.name]
        solid = solid_fill_filament_mm(part, wall)
        assert row.tab_sparse == pytest.approx(solid, rel=0.10), row.name  # 100 % inside both tabs
        effective = row.sparse / free_fill_filament_mm(part, wall)  # the density the free length printed at
        assert effective == pytest.approx((row.infill_pct + AFFINE_OFFSET_PP) / 100, rel=0.10), row.name
    tabs = [row.tab_sparse for row in rows]
    assert max(tabs) / min(tabs) < 1.03  # the same solid tab, whatever the flexure's own infill


def test_without_modifiers_the_tabs_print_at_the_flexures_infill(fidelity, tmp_path):
    items = flexure_plate(list(fidelity["parts"].values()), fidelity["height"], tabs=False)
    plate = tmp_path / "no-tabs.3mf"
    plate.write_bytes(export_3mf(items, plate_name="no-tabs"))
    text, _ = slice_file(plate, tmp_path / "no-tabs.gcode", "--load", str(fidelity["own"]))
    path = parse_toolpath(text)
    for item in items:
        part = fidelity["parts"][item.name]
        row = flexure_figures(path, item, part, PRUSA_FEATURES)
        shape = part.shape
        per_mm_tabs = row.tab_sparse / (2 * shape["tab_mm"])
        per_mm_free = row.sparse / shape["length_mm"]
        assert per_mm_tabs == pytest.approx(per_mm_free, rel=0.15), item.name
        if row.infill_pct < 90:
            assert row.tab_sparse < 0.8 * fidelity["figures"]["fabgen"][item.name].tab_sparse, item.name


def test_first_layer_height_is_plate_wide_so_profiles_must_keep_it(fidelity, tmp_path):
    """PrusaSlicer takes the first layer from the whole-plate configuration, never from the object."""
    thin_first = write_ini(tmp_path / "thin-first.ini", {**HOSTILE, "first_layer_height": "0.2"})
    text, _ = slice_file(fidelity["plate"], tmp_path / "thin-first.gcode", "--load", str(thin_first))
    path = parse_toolpath(text)
    height = fidelity["height"]
    rows = [flexure_figures(path, item, fidelity["parts"][item.name], PRUSA_FEATURES) for item in fidelity["items"]]
    assert {round(r.top_mm, 6) for r in rows} == {round(0.2 + 9 * height, 6)}  # 2.45 mm, not 2.5
    text, _ = slice_file(fidelity["plate"], tmp_path / "project.gcode")  # no profile: the plate's own configuration
    config = config_values(text)
    assert config["first_layer_height"] == config["layer_height"] == f"{height:g}"

"""Issue 9 end to end: what ``fabgen build`` writes prints each flexure as designed, in real slicers.

The template is built with :func:`fabgen.pipeline.build`, and its files are
sliced as a user would, with nothing made by the test but a user's own
profiles:

- ``sixth-tpu.3mf`` in PrusaSlicer 2.5 twice: with the build's
  ``profiles/prusaslicer-tpu-plate.ini``, and with the hostile user profile of
  ``tests/test_print_fidelity.py`` (0.2 mm layers, 3 perimeters, 5 top / 4
  bottom solid layers, 15 % gyroid, ...; its first layer kept at the flexure
  layer height, as the README requires);
- ``sixth-multi.3mf`` in PrusaSlicer with a two-extruder printer profile and
  the build's ``profiles/prusaslicer-multi-material.ini``;
- each flexure of ``sixth-tpu-orca.3mf`` in CuraEngine 4.13 (which reads STL,
  not 3MF): its mesh and its tabs' meshes from that file, each with the
  ``cura:`` settings the file carries, under the build's
  ``profiles/cura-tpu-plate.def.json``.

Figures per flexure: ``tests/fidelity.py``. The closing note of issue 9
gives the hostile and fabgen figures printed here.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SIXTH
from fidelity import built_parts, flexure_figures, free_fill_filament_mm, solid_fill_filament_mm, table, write_ini
from gcode import CURA_FEATURES, PRUSA_FEATURES, config_values, parse_toolpath
from slicers import cura_engine, cura_resources, cura_slice, prusa_slicer, slice_file
from test_curaengine import _region_fill as region_fill
from test_curaengine import _stl as write_stl
from test_multi_material import TWO_EXTRUDER_PRINTER
from test_print_fidelity import AFFINE_OFFSET_PP, HOSTILE, SAME

from fabgen.export.slicer_profile import cura_extruder_settings
from fabgen.export.threemf_read import read_3mf
from fabgen.pipeline import build

WALL_MM = 0.45
"""The flexures' one wall (fabgen's line width)."""


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    work = tmp_path_factory.mktemp("build-print")
    folder = build(SIXTH, work / "out").out_dir / "sixth"
    return {"work": work, "folder": folder, "parts": {p.name: p for p in built_parts(folder)}}


def _figures(text: str, plate, parts) -> dict:
    path = parse_toolpath(text)
    assert not path.errors
    return {obj.name: flexure_figures(path, obj, parts[obj.name], PRUSA_FEATURES)
            for obj in read_3mf(plate.read_bytes()) if obj.name.startswith("flexure")}


@pytest.fixture(scope="module")
def tpu(built):
    prusa_slicer()
    folder, work = built["folder"], built["work"]
    plate = folder / "sixth-tpu.3mf"
    profiles = {"fabgen": folder / "profiles" / "prusaslicer-tpu-plate.ini",
                "hostile": write_ini(work / "hostile.ini", HOSTILE)}
    texts = {label: slice_file(plate, work / f"tpu-{label}.gcode", "--load", str(profile))[0]
             for label, profile in profiles.items()}
    return {"texts": texts, "figures": {label: _figures(text, plate, built["parts"]) for label, text in texts.items()}}


def _by_infill(figures: dict) -> list:
    return sorted(figures.values(), key=lambda f: (f.infill_pct, f.name))


def test_the_hostile_profile_is_the_one_prusaslicer_used(tpu):
    config = config_values(tpu["texts"]["hostile"])
    for key in ("perimeters", "top_solid_layers", "bottom_solid_layers", "fill_density", "fill_pattern",
                "layer_height"):
        assert config[key] == HOSTILE[key], key


def test_the_built_plate_under_a_hostile_profile_prints_every_flexure_as_under_fabgens(tpu):
    """§1: whole layers, no solid free-length layer, sparse infill and bending proxy within 5 % per flexure."""
    own, hostile = tpu["figures"]["fabgen"], tpu["figures"]["hostile"]
    print("\n" + table(_by_infill(hostile), "sixth-tpu.3mf as built, PrusaSlicer 2.5, hostile user profile"))
    print(table(_by_infill(own), "sixth-tpu.3mf as built, PrusaSlicer 2.5, profiles/prusaslicer-tpu-plate.ini"))
    print(f"{'flexure':<12}{'infill%':>8}{'sparse h/f':>11}{'proxy h/f':>10}")
    for mine in _by_infill(own):
        theirs = hostile[mine.name]
        print(f"{mine.name:<12}{mine.infill_pct:>8.1f}{theirs.sparse / mine.sparse:>11.3f}"
              f"{theirs.proxy / mine.proxy:>10.3f}")
    assert len(own) == len(hostile) == 7
    for name, mine in own.items():
        theirs = hostile[name]
        for row in (mine, theirs):
            assert (row.layers, row.top_mm) == (10, pytest.approx(2.5)), name  # 2.5 mm = 10 whole 0.25 mm layers
            assert row.solid_layers == 0 and row.solid == 0 and row.sparse_layers == 10, name
        assert theirs.sparse == pytest.approx(mine.sparse, rel=SAME), name
        assert theirs.proxy == pytest.approx(mine.proxy, rel=SAME), name


def test_the_order_and_the_ratios_between_flexures_are_kept(tpu):
    rows = {label: _by_infill(figures) for label, figures in tpu["figures"].items()}
    for label, ordered in rows.items():
        for kind in ("sparse", "proxy"):
            values = [getattr(r, kind) for r in ordered]
            assert all(b > a for a, b, p, q in zip(values, values[1:], ordered, ordered[1:])
                       if q.infill_pct > p.infill_pct), (label, kind)
    for mine, theirs in zip(rows["fabgen"], rows["hostile"]):
        for kind in ("sparse", "proxy"):
            ratio_mine = getattr(mine, kind) / getattr(rows["fabgen"][-1], kind)
            ratio_theirs = getattr(theirs, kind) / getattr(rows["hostile"][-1], kind)
            assert ratio_theirs == pytest.approx(ratio_mine, rel=SAME), (mine.name, kind)


@pytest.mark.parametrize("label", ["fabgen", "hostile"])
def test_the_tabs_print_solid_and_the_free_length_at_its_infill(tpu, built, label):
    """§2: 100 % inside both tabs of every flexure, the designed infill between them."""
    rows = _by_infill(tpu["figures"][label])
    for row in rows:
        part = built["parts"][row.name]
        assert row.tab_sparse == pytest.approx(solid_fill_filament_mm(part, WALL_MM), rel=0.10), row.name
        effective = row.sparse / free_fill_filament_mm(part, WALL_MM)
        assert effective == pytest.approx((row.infill_pct + AFFINE_OFFSET_PP) / 100, rel=0.10), row.name
    tabs = [row.tab_sparse for row in rows]
    assert max(tabs) / min(tabs) < 1.03


def test_the_plate_alone_sets_the_first_layer_to_the_flexure_layers(built, tmp_path):
    """§1: the first-layer height is print-wide; the built plate's own configuration sets it to 0.25 mm."""
    prusa_slicer()
    text, _ = slice_file(built["folder"] / "sixth-tpu.3mf", tmp_path / "own.gcode")
    config = config_values(text)
    assert config["first_layer_height"] == config["layer_height"] == "0.25"
    assert {round(r.top_mm, 6) for r in _figures(text, built["folder"] / "sixth-tpu.3mf", built["parts"]).values()} \
        == {2.5}


@pytest.fixture(scope="module")
def multi(built):
    prusa_slicer()
    folder, work = built["folder"], built["work"]
    printer = write_ini(work / "two-extruders.ini", TWO_EXTRUDER_PRINTER)
    text, _ = slice_file(folder / "sixth-multi.3mf", work / "multi.gcode", "--load", str(printer),
                         "--load", str(folder / "profiles" / "prusaslicer-multi-material.ini"))
    return {"text": text, "path": parse_toolpath(text)}


def test_the_built_multi_material_plate_puts_each_part_on_its_extruder(multi, built):
    """§3: ABS on extruder 1 (T0), TPU on 2 (T1), a tool change per flexure layer, one layer height."""
    path = multi["path"]
    assert not path.errors
    printed = {o for o in path.objects if o is not None}
    assert printed == set(built["parts"])
    for name in printed:
        tools = set(path.tool[path.mask(name)].tolist())
        assert tools == {1 if built["parts"][name].role == "flexure" else 0}, (name, tools)
    on_objects = np.flatnonzero([o is not None for o in path.objects])
    assert np.count_nonzero(np.diff(path.tool[on_objects])) >= 10  # both materials on every flexure layer
    steps = path.z[on_objects] / 0.25
    assert np.allclose(steps, np.round(steps))
    config = config_values(multi["text"])
    assert config["layer_height"] == config["first_layer_height"] == "0.25" and config["wipe_tower"] == "1"
    assert set(config["bed_temperature"].split(",")) == {"90"}


def test_the_flexures_on_the_multi_plate_keep_their_infill_and_solid_tabs(multi, built):
    rows = _by_infill(_figures(multi["text"], built["folder"] / "sixth-multi.3mf", built["parts"]))
    for row in rows:
        part = built["parts"][row.name]
        assert row.solid_layers == 0, row.name
        effective = row.sparse / free_fill_filament_mm(part, WALL_MM)
        assert effective == pytest.approx((row.infill_pct + AFFINE_OFFSET_PP) / 100, rel=0.10), row.name
        assert row.tab_sparse == pytest.approx(solid_fill_filament_mm(part, WALL_MM), rel=0.10), row.name


def test_curaengine_prints_the_built_orca_cura_plate_as_designed(built, tpu):
    """§4: each flexure of sixth-tpu-orca.3mf with its cura: settings and its tabs as infill meshes."""
    cura_engine()
    cura_resources()
    folder, work = built["folder"], built["work"]
    definition = folder / "profiles" / "cura-tpu-plate.def.json"
    offset = np.array([200.0, 200.0]) / 2  # CuraEngine puts a mesh's origin at the middle of the bed
    rows = {}
    for obj in read_3mf((folder / "sixth-tpu-orca.3mf").read_bytes()):
        transform = np.asarray(obj.transform)
        place = lambda vertices: np.asarray(vertices) @ transform[:3, :3].T + transform[:3, 3]  # noqa: E731
        body = write_stl(work / f"cura-{obj.name}.stl", place(obj.vertices_mm), obj.faces)
        meshes = [(body, obj.settings["cura"])]
        assert [r.settings["cura"]["infill_mesh"] for r in obj.modifiers] == ["True", "True"]
        meshes += [(write_stl(work / f"cura-{obj.name}-{r.name}.stl", place(r.vertices_mm), r.faces),
                    r.settings["cura"]) for r in obj.modifiers]
        text = cura_slice(definition, meshes, work / f"cura-{obj.name}.gcode", cura_extruder_settings())
        path = parse_toolpath(text, "cura")
        rows[obj.name] = flexure_figures(path, obj, built["parts"][obj.name], CURA_FEATURES, label=str(body),
                                         origin=transform[:2, 3] + offset)
        for stl, _ in meshes[1:]:  # the tabs: lines that touch, over all but CuraEngine's 0.4 mm margins
            density, covered_mm = region_fill(path, str(stl), rows[obj.name].layers)
            tab = built["parts"][obj.name].shape["tab_mm"]
            assert density == pytest.approx(1.0, rel=0.05) and covered_mm >= tab - 1.0, (obj.name, stl.name)
    ordered = _by_infill(rows)
    print("\n" + table(ordered, "sixth-tpu-orca.3mf as built, CuraEngine 4.13, profiles/cura-tpu-plate.def.json"))
    prusa = tpu["figures"]["fabgen"]
    for row in ordered:
        assert (row.layers, row.top_mm) == (10, pytest.approx(2.5)), row.name
        assert row.solid_layers == 0 and row.sparse_layers == 10, row.name
        ratio_cura = row.sparse / ordered[-1].sparse
        ratio_prusa = prusa[row.name].sparse / prusa[ordered[-1].name].sparse
        assert ratio_cura == pytest.approx(ratio_prusa, rel=0.10), row.name
    sparse = [r.sparse for r in ordered]
    assert all(b > a for a, b, p, q in zip(sparse, sparse[1:], ordered, ordered[1:]) if q.infill_pct > p.infill_pct)

"""A second real slicer: CuraEngine 4.13 prints each flexure's free length at its designed infill.

CuraEngine reads STL, not 3MF, so each flexure is fed as its STL (placed as
on the plate) with the ``cura:`` settings fabgen writes into the Orca/Cura
3MF for it, read back from that file, and each tab as an STL with the tab's
settings (an infill mesh at 100 %). The print-wide settings are fabgen's
Cura definition (``profiles/cura-tpu-flexure.def.json``), which holds the
layer height: Cura has no per-object layer height.

Headless CuraEngine takes every setting's ``default_value`` and never
evaluates the formulas the Cura front end derives from the density; the
first test shows what that does to metadata that carries the density alone.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import SIXTH
from fidelity import built_parts, flexure_figures
from gcode import CURA_FEATURES, PRUSA_FEATURES, parse_toolpath
from slicers import cura_engine, cura_resources, cura_slice, prusa_slicer, slice_file

from fabgen.export.print_plates import PlatePart, tpu_plates
from fabgen.export.slicer_profile import (
    cura_extruder_settings,
    export_cura_definition,
    export_prusa_ini,
    plate_print_config,
    profile_template,
    profile_values,
)
from fabgen.export.stl import export_stl
from fabgen.export.threemf import export_3mf
from fabgen.export.threemf_read import read_3mf
from fabgen.materials.process import whole_layer_height_mm
from fabgen.pipeline import build

BED_MM = (200.0, 200.0)
RATIO_TOLERANCE = 0.10
"""Each flexure's sparse infill relative to the stiffest one, CuraEngine against PrusaSlicer."""


FILAMENT_AREA_MM2 = np.pi * (1.75 / 2) ** 2
LINE_MM = 0.45


def _region_fill(path, label: str, layers: int) -> tuple[float, float]:
    """An infill mesh's fill: filament volume over the volume its lines cover (bounding box plus a line width),
    and the length (along x) that box covers."""
    chosen = path.mask(label, CURA_FEATURES["sparse"])
    points = np.vstack([path.start[chosen], path.end[chosen]])
    size = points.max(axis=0) - points.min(axis=0) + LINE_MM
    height = float(np.unique(path.height[chosen]).max())
    return float(path.e[chosen].sum() * FILAMENT_AREA_MM2 / (size[0] * size[1] * height * layers)), float(size[0])


def _stl(path, vertices, faces):
    path.write_bytes(export_stl(SimpleNamespace(name=path.stem, vertices_mm=vertices, faces=faces)))
    return path


@pytest.fixture(scope="module")
def sliced(tmp_path_factory):
    cura_engine()
    cura_resources()
    work = tmp_path_factory.mktemp("cura")
    folder = build(SIXTH, work / "out").out_dir / "sixth"
    parts = {p.name: p for p in built_parts(folder) if p.role == "flexure"}
    height = whole_layer_height_mm(next(iter(parts.values())).shape["thickness_mm"]).layer_height_mm
    plate_parts = [PlatePart(p.name, p.vertices_mm, p.faces, "TPU", p.infill_pct, p.shape) for p in parts.values()]
    (items,) = tpu_plates(plate_parts, layer_height_mm=height, bed_mm=BED_MM)
    config = plate_print_config("tpu", layer_height_mm=height)
    orca_cura = export_3mf(items, plate_name="sixth-tpu", print_config=config, flavour="components")
    written = {obj.name: obj for obj in read_3mf(orca_cura)}  # what fabgen writes for Cura
    definition = work / "cura-tpu-flexure.def.json"
    definition.write_bytes(export_cura_definition(profile_template("cura", "tpu"), profile_values(
        "cura", "tpu", name=definition.name.removesuffix(".def.json"), layer_height_mm=height, bed_mm=BED_MM)))
    extruder = cura_extruder_settings()
    offset = np.array(BED_MM) / 2  # CuraEngine puts a mesh's origin at the middle of the bed
    results, alone = {}, {}
    for item in items:
        obj, part = written[item.name], parts[item.name]
        body = _stl(work / f"{item.name}.stl", item.placed_vertices_mm(), item.faces)
        meshes = [(body, obj.settings["cura"])]
        transform = np.asarray(item.transform)
        for modifier, region in zip(item.modifiers, obj.modifiers):
            placed = np.asarray(modifier.vertices_mm) @ transform[:3, :3].T + transform[:3, 3]
            meshes.append((_stl(work / f"{item.name}-{modifier.name}.stl", placed, modifier.faces),
                           region.settings["cura"]))
        text = cura_slice(definition, meshes, work / f"{item.name}.gcode", extruder)
        path = parse_toolpath(text, "cura")
        figures = flexure_figures(path, item, part, CURA_FEATURES, label=str(body),
                                  origin=transform[:2, 3] + offset)
        tabs = [_region_fill(path, str(stl), figures.layers) for stl, _ in meshes[1:]]
        walls = path.mask(str(body), ("WALL-OUTER",))
        extent = (np.min(path.start[walls], axis=0) - offset, np.max(path.start[walls], axis=0) - offset)
        results[item.name] = (figures, tabs, extent)
        density_only = parse_toolpath(cura_slice(
            cura_resources() / "definitions" / "fdmprinter.def.json",
            [(body, {"infill_sparse_density": obj.settings["cura"]["infill_sparse_density"]})],
            work / f"{item.name}-density-only.gcode"), "cura")
        alone[item.name] = density_only.e[density_only.mask(str(body), CURA_FEATURES["sparse"])].sum()
    return {"items": items, "parts": parts, "results": results, "density_only": alone, "height": height,
            "work": work, "config": config}


def test_density_alone_prints_every_flexure_alike_in_headless_curaengine(sliced):
    """Why fabgen writes the derived settings: fdmprinter's default infill_line_distance (2 mm) wins."""
    values = np.array(list(sliced["density_only"].values()))
    print("\nCuraEngine, density alone per mesh: sparse " + " ".join(f"{v:.1f}" for v in values))
    assert values.max() / values.min() < 1.01


def test_meshes_are_where_the_plate_puts_them(sliced):
    for item in sliced["items"]:
        _, _, (low, high) = sliced["results"][item.name]
        box_low, box_high = item.placed_bounds_mm()
        assert np.all(np.abs(low - box_low[:2]) < 0.5) and np.all(np.abs(high - box_high[:2]) < 0.5), item.name


def test_free_lengths_follow_the_design_and_no_layer_is_solid(sliced):
    rows = sorted((r[0] for r in sliced["results"].values()), key=lambda f: f.infill_pct)
    layers = round(2.5 / sliced["height"])
    print("\nCuraEngine 4.13, fabgen's Cura settings (free length)")
    print(f"{'flexure':<12}{'infill%':>8}{'layers':>7}{'top mm':>7}{'wall':>8}{'skin':>8}{'fill':>9}{'proxy':>9}")
    for r in rows:
        print(f"{r.name:<12}{r.infill_pct:>8.1f}{r.layers:>7d}{r.top_mm:>7.2f}{r.perimeter:>8.2f}{r.solid:>8.2f}"
              f"{r.sparse:>9.2f}{r.proxy:>9.2f}")
    for r in rows:
        assert (r.layers, r.top_mm) == (layers, pytest.approx(2.5)), r.name  # whole layers: 2.5 mm, not 2.6
        assert r.solid_layers == 0 and r.sparse_layers == layers, r.name
    sparse = [r.sparse for r in rows]
    assert all(b > a for a, b, p, q in zip(sparse, sparse[1:], rows, rows[1:]) if q.infill_pct > p.infill_pct)


def test_tabs_print_solid_as_infill_meshes(sliced):
    """Inside each tab's infill mesh the lines touch (100 %); CuraEngine keeps an infill mesh about 0.4 mm off
    its boundaries, so the solid region is the tab less about 0.8 mm of its length (measured)."""
    for name, (_, tabs, _) in sliced["results"].items():
        tab = sliced["parts"][name].shape["tab_mm"]
        assert len(tabs) == 2
        for density, covered_mm in tabs:
            assert density == pytest.approx(1.0, rel=0.05), name
            assert covered_mm >= tab - 1.0, name


def test_infill_ratios_agree_with_prusaslicer_within_ten_percent(sliced):
    prusa_slicer()
    work, height = sliced["work"], sliced["height"]
    plate = work / "sixth-tpu.3mf"
    plate.write_bytes(export_3mf(sliced["items"], plate_name="sixth-tpu", print_config=sliced["config"]))
    profile = work / "prusaslicer-tpu-plate.ini"
    profile.write_bytes(export_prusa_ini(profile_template("prusaslicer", "tpu"),
                                         profile_values("prusaslicer", "tpu", name=profile.stem,
                                                        layer_height_mm=height)))
    text, _ = slice_file(plate, work / "prusa.gcode", "--load", str(profile))
    path = parse_toolpath(text)
    prusa = {item.name: flexure_figures(path, item, sliced["parts"][item.name], PRUSA_FEATURES)
             for item in sliced["items"]}
    cura = {name: result[0] for name, result in sliced["results"].items()}
    stiffest = max(cura, key=lambda n: cura[n].infill_pct)
    print(f"\n{'flexure':<12}{'infill%':>8}{'Cura':>8}{'Prusa':>8}{'Cura/Prusa':>11}")
    for name in sorted(cura, key=lambda n: cura[n].infill_pct):
        ratio_cura = cura[name].sparse / cura[stiffest].sparse
        ratio_prusa = prusa[name].sparse / prusa[stiffest].sparse
        print(f"{name:<12}{cura[name].infill_pct:>8.1f}{ratio_cura:>8.3f}{ratio_prusa:>8.3f}"
              f"{ratio_cura / ratio_prusa:>11.3f}")
        assert ratio_cura == pytest.approx(ratio_prusa, rel=RATIO_TOLERANCE), name

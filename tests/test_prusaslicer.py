"""Proof with a real slicer: PrusaSlicer slices fabgen's 3MF plates and honours each flexure's infill.

Needs ``prusa-slicer`` on PATH (Debian: ``apt-get install --no-install-recommends
prusa-slicer``). Without it the tests skip, except under ``CI=true``, where
they fail.

The sparse infill is measured in each flexure's free length, between its
tabs (which print solid: the built plate gives each a 100 % modifier).

How agreement is judged: PrusaSlicer's sparse infill is affine in the
density, not proportional (the slicer notes measured an offset of about
2.3 percentage points), so each flexure's predicted extrusion is
``scale * (infill_pct + 2.3)``, with one ``scale`` for the whole plate (the
median of measured / (infill_pct + 2.3)). Each flexure must lie within 25 %
of its prediction; the offset is fixed, not fitted, so the check cannot
absorb a wrong density.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from conftest import SIXTH
from fidelity import built_parts, flexure_figures
from gcode import PRUSA_FEATURES, config_values, parse_extrusion, parse_toolpath
from slicers import prusa_slicer, slice_file

from fabgen.export.slicer_profile import flexure_print_settings
from fabgen.export.threemf_read import read_3mf
from fabgen.pipeline import build

SPARSE = "Internal infill"
AFFINE_OFFSET_PP = 2.3
"""Offset of PrusaSlicer's sparse-infill extrusion, in percentage points of density (slicer notes)."""
TOLERANCE = 0.25


def _slicer() -> str:
    return prusa_slicer()


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    """What ``fabgen build`` writes for the template, and the manifest's infill per flexure."""
    folder = build(SIXTH, tmp_path_factory.mktemp("build")).out_dir / "sixth"
    manifest = json.loads((folder / "manifest.json").read_text())
    infill = {j["plate"]["object"]: float(j["infill_pct"]) for j in manifest["joints"]}
    return folder, manifest, infill


@pytest.fixture(scope="module")
def tpu_slice(template, tmp_path_factory):
    _slicer()
    folder, _, infill = template
    assert len(infill) == 7
    text, elapsed = slice_file(folder / "sixth-tpu.3mf", tmp_path_factory.mktemp("tpu") / "sixth-tpu.gcode")
    return text, elapsed


def _free_length_sparse(text: str, folder) -> dict[str, float]:
    """Each flexure's sparse infill between its tabs (the tabs may print solid by modifier)."""
    path = parse_toolpath(text)
    parts = {p.name: p for p in built_parts(folder)}
    items = {obj.name: obj for obj in read_3mf((folder / "sixth-tpu.3mf").read_bytes())}
    return {name: flexure_figures(path, items[name], parts[name], PRUSA_FEATURES).sparse for name in items}


def test_tpu_plate_infill_follows_each_flexures_request(tpu_slice, template):
    text, elapsed = tpu_slice
    folder, _, infill = template
    extrusion = parse_extrusion(text)
    assert not extrusion.errors
    assert extrusion.objects == set(infill)
    names = sorted(infill, key=infill.get)
    requested = np.array([infill[n] for n in names])
    free = _free_length_sparse(text, folder)
    sparse = np.array([free[n] for n in names])
    scale = float(np.median(sparse / (requested + AFFINE_OFFSET_PP)))
    predicted = scale * (requested + AFFINE_OFFSET_PP)
    deviation = sparse / predicted - 1
    slope, intercept = np.polyfit(requested, sparse, 1)
    print(f"\nPrusaSlicer TPU plate sliced in {elapsed:.2f} s; sparse infill = {scale:.3f} mm/pp "
          f"x (infill + {AFFINE_OFFSET_PP} pp); least-squares line {slope:.3f} mm/pp x infill "
          f"{intercept:+.2f} mm (offset {intercept / slope:+.2f} pp)")
    print(f"{'flexure':<12}{'infill %':>9}{'sparse mm':>11}{'predicted':>11}{'deviation':>11}{'total mm':>10}")
    for n, r, s, p, d in zip(names, requested, sparse, predicted, deviation):
        print(f"{n:<12}{r:>9.1f}{s:>11.2f}{p:>11.2f}{100 * d:>10.1f}%{extrusion.of(n):>10.2f}")
    assert np.all(sparse > 0)
    assert np.all(np.diff(sparse)[np.diff(requested) > 0] > 0), "sparse infill does not rise with the request"
    assert np.all(np.abs(deviation) <= TOLERANCE), f"deviation {np.round(100 * deviation, 1)} % exceeds 25 %"


def test_tpu_plate_uses_the_thin_flexure_settings(tpu_slice, template):
    text, _ = tpu_slice
    _, _, infill = template
    config = config_values(text)
    for key, value in {**flexure_print_settings(), "perimeters": "1", "top_solid_layers": "0",
                       "bottom_solid_layers": "0", "solid_infill_below_area": "0", "fill_pattern": "rectilinear",
                       "temperature": "230"}.items():
        assert config.get(key) == value, key
    # whole layers: the printed plate is as thick as the designed flexure (2.5 mm = 10 x 0.25 mm)
    layers = [float(line[3:]) for line in text.splitlines() if line.startswith(";Z:")]
    assert layers[-1] == pytest.approx(2.5) and len(layers) == round(2.5 / float(config["layer_height"]))
    extrusion = parse_extrusion(text)
    for name in infill:  # no solid layers: everything inside the one perimeter is sparse infill
        for feature in ("Solid infill", "Top solid infill", "Bridge infill", "Perimeter"):
            assert extrusion.of(name, feature) == 0, (name, feature)
        assert extrusion.of(name, "External perimeter") > 0


def test_per_flexure_profile_gives_the_same_infill_as_the_plate(tpu_slice, template, tmp_path):
    text, _ = tpu_slice
    folder, _, infill = template
    name = "flexure-03"
    stl, ini = folder / "parts" / f"{name}.stl", folder / "profiles" / f"prusaslicer-{name}.ini"
    alone, _ = slice_file(stl, tmp_path / f"{name}.gcode", "--load", str(ini), "--center", "100,100")
    assert config_values(alone)["fill_density"] == f"{infill[name]:g}%"
    extrusion = parse_extrusion(alone)
    (label,) = extrusion.objects  # PrusaSlicer names it after the file, "flexure-03.stl"
    part = next(p for p in built_parts(folder) if p.name == name)
    length = part.shape["length_mm"] + 2 * part.shape["tab_mm"]
    figures = flexure_figures(parse_toolpath(alone), read_3mf((folder / "sixth-tpu.3mf").read_bytes())[0], part,
                              PRUSA_FEATURES, label=label, origin=(100 - length / 2, 0), axis=(1, 0))
    single = figures.sparse  # --center puts the STL's middle at (100, 100)
    on_plate = _free_length_sparse(text, folder)[name]
    print(f"\n{name}: {infill[name]:g} % -> sparse infill {single:.2f} mm alone with the .ini, "
          f"{on_plate:.2f} mm on the plate")
    assert single == pytest.approx(on_plate, rel=0.05)


def test_missing_slicer_skips_outside_ci_and_fails_in_ci(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="prusa-slicer not installed"):
        _slicer()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        _slicer()


def test_abs_plate_slices(template, tmp_path):
    _slicer()
    folder, manifest, _ = template
    links = {r["file"][len("parts/"):-len(".stl")] for r in manifest["parts"] if r["role"] != "flexure"}
    assert len(links) == 8
    text, elapsed = slice_file(folder / "sixth-abs.3mf", tmp_path / "sixth-abs.gcode")
    print(f"\nPrusaSlicer ABS plate sliced in {elapsed:.2f} s")
    extrusion = parse_extrusion(text)
    assert not extrusion.errors
    assert extrusion.objects == links
    assert all(extrusion.of(name) > 0 for name in links)
    config = config_values(text)
    assert config["perimeters"] == "3" and config["fill_density"] == "20%" and config["temperature"] == "245"
    assert config["support_material"] == "0"

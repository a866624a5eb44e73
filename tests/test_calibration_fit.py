"""``fabgen calibrate fit``: synthetic measurements back to their stiffness, bad rows refused, into a build."""

import hashlib
import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from calibration_synthetic import measurement_csv
from conftest import SIXTH, TEMPLATES
from fabgen.cli import app
from fabgen.materials import parse_table
from fabgen.pipeline import build, calibrate_coupons, calibrate_fit, validate

runner = CliRunner()
#: a printer unlike Table I's: softer at low infill, stiffer at 50 %, softer again above
TRUE_K = {20.0: 3.9, 35.0: 5.6, 50.0: 9.8, 65.0: 17.0, 80.0: 27.5, 100.0: 40.0}
SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def coupons(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calibration") / "coupons"
    return folder, calibrate_coupons(SIXTH, folder, printer="Test MK1").result.manifest


def fit(tmp_path, coupons, text: str, **kwargs):
    folder, _ = coupons
    (tmp_path / "m.csv").write_text(text)
    return calibrate_fit(tmp_path / "m.csv", folder, tmp_path / "my-tpu.csv", "Test TPU 95A",
                         kwargs.pop("date", "2026-03-01"), **kwargs)


@pytest.mark.parametrize("seed", SEEDS)
def test_synthetic_measurements_with_noise_and_creep_give_back_each_k_within_2_percent(tmp_path, coupons, seed):
    """±1 g on every mass, ±0.5 degrees on every angle, markers ±1 degree askew, 30-60 s holds while
    the TPU creeps (15 % delayed, 3 s and 15 s), loading then unloading."""
    written = fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, seed))
    levels = written.result.levels
    assert [lv.infill_pct for lv in levels] == list(TRUE_K)
    for lv in levels:
        assert lv.stiffness_nmm_per_rad == pytest.approx(TRUE_K[lv.infill_pct], rel=0.02)
        assert lv.n == 2 and lv.method == "coupon-elastica" and lv.r2 > 0.99
        assert 0 < lv.k_sd_nmm_per_rad < 0.05 * lv.stiffness_nmm_per_rad


def test_without_noise_the_fit_is_exact_and_creep_shows_as_hysteresis(tmp_path, coupons):
    exact = fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, 0, mass_error_g=0, angle_error_deg=0,
                                                   offset_deg=0, creep=False)).result
    for lv in exact.levels:
        assert lv.stiffness_nmm_per_rad == pytest.approx(TRUE_K[lv.infill_pct], rel=2e-4)  # 0.01 deg rounding
        assert abs(lv.hysteresis_deg) < 0.01
    creeping = fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, 0, mass_error_g=0, angle_error_deg=0,
                                                      offset_deg=0)).result
    for lv, coupon in zip(creeping.levels, creeping.coupons[::2]):
        assert 0.01 < lv.hysteresis_deg < 1.0  # unloading reads above loading
        assert lv.stiffness_nmm_per_rad == pytest.approx(TRUE_K[lv.infill_pct], rel=0.005)
        assert coupon.unloading_nmm_per_rad < coupon.loading_nmm_per_rad


def test_too_short_a_hold_is_warned_about_and_biases_k(tmp_path, coupons):
    written = fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, 0, mass_error_g=0, angle_error_deg=0,
                                                     offset_deg=0, hold_s=(3.0, 6.0)))
    assert any("held less than 30 s" in w for w in written.warnings)
    proper = fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, 0, mass_error_g=0, angle_error_deg=0,
                                                    offset_deg=0)).result
    short_error = max(abs(lv.stiffness_nmm_per_rad / TRUE_K[lv.infill_pct] - 1) for lv in written.result.levels)
    proper_error = max(abs(lv.stiffness_nmm_per_rad / TRUE_K[lv.infill_pct] - 1) for lv in proper.levels)
    assert short_error > 2 * proper_error


def test_the_table_is_one_material_flexure_reads_with_its_provenance(tmp_path, coupons):
    folder, m = coupons
    written = fit(tmp_path, coupons, measurement_csv(m, TRUE_K, 1))
    text = (tmp_path / "my-tpu.csv").read_text()
    table = parse_table(text, "my-tpu.csv")
    assert table.infill_pct == tuple(TRUE_K) and table.n == (2,) * 6
    assert table.geometry.length_mm == 13 and table.geometry.thickness_mm == 2.5
    assert table.unknown_columns == ("young_modulus_mpa", "lateral_stiffness_nmm_per_rad",
                                     "torsional_stiffness_nmm_per_rad")
    for line in ("# printer: Test MK1", "# nozzle_mm: 0.4", "# layer_height_mm: 0.25", "# pattern: rectilinear",
                 "# walls: 1", "# filament: Test TPU 95A", "# date: 2026-03-01",
                 f"# measurements_sha256: {hashlib.sha256((tmp_path / 'm.csv').read_bytes()).hexdigest()}",
                 f"# coupons_sha256: {hashlib.sha256((folder / 'coupons.json').read_bytes()).hexdigest()}"):
        assert line in text.splitlines(), line
    assert "printer Test MK1" in table.print_settings and "filament Test TPU 95A" in table.print_settings
    assert {p.name for p in written.files} == {"my-tpu.csv", "my-tpu-fits.csv", "my-tpu-report.png",
                                               "my-tpu-report.svg"}
    svg = (tmp_path / "my-tpu-report.svg").read_text()
    assert 'id="measured' in svg and 'id="reference' in svg and "Table I, rescaled by eq. (13)" in text + svg
    # the same inputs and date give the same table; another date another
    first = (tmp_path / "my-tpu.csv").read_bytes()
    fit(tmp_path, coupons, measurement_csv(m, TRUE_K, 1))
    assert (tmp_path / "my-tpu.csv").read_bytes() == first
    fit(tmp_path, coupons, measurement_csv(m, TRUE_K, 1), date="2026-03-02")
    assert (tmp_path / "my-tpu.csv").read_bytes() != first


def test_without_date_the_table_takes_source_date_epoch(tmp_path, coupons, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1767225600")  # 2026-01-01 00:00 UTC
    fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, 1), date=None)
    assert "# date: 2026-01-01" in (tmp_path / "my-tpu.csv").read_text().splitlines()


def test_a_printer_far_from_table_i_is_warned_about(tmp_path, coupons):
    soft = {k: 0.4 * v for k, v in TRUE_K.items()}
    done = runner.invoke(app, ["calibrate", "fit", str(_write(tmp_path, measurement_csv(coupons[1], soft, 1))),
                               "--coupons", str(coupons[0]), "--out", str(tmp_path / "t.csv"),
                               "--filament", "soft", "--date", "2026-03-01"])
    assert done.exit_code == 0, done.output
    assert "warning: your printer's k differs from Table I" in done.stderr and "more than 2x" in done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("20 %: k = ") and "x Table I" in lines[0]


def _write(tmp_path, text):
    (tmp_path / "m.csv").write_text(text)
    return tmp_path / "m.csv"


def test_the_calibrated_table_builds_a_finger_whose_manifest_cites_it(tmp_path, coupons):
    fit(tmp_path, coupons, measurement_csv(coupons[1], TRUE_K, 1))
    for csv in TEMPLATES.glob("*.csv"):
        shutil.copy(csv, tmp_path / csv.name)
    design = tmp_path / "design.yaml"
    design.write_text(SIXTH.read_text().replace("flexure: tpu-table1", "flexure: my-tpu.csv"))
    result = build(design, tmp_path / "out", report=False)
    assert validate(result.out_dir).passed
    manifest = json.loads((result.out_dir / "sixth" / "manifest.json").read_text())
    material = manifest["material"]
    assert material["table"] == "my-tpu.csv" and material["table_method"] == "coupon-elastica"
    assert material["table_sha256"] == hashlib.sha256((tmp_path / "my-tpu.csv").read_bytes()).hexdigest()
    assert material["table_print_settings"].startswith("printer Test MK1; nozzle 0.4 mm; layer height 0.25 mm")
    provenance = material["table_provenance"]
    assert provenance["measured_with_print_settings"] == material["table_print_settings"]  # known, not "unknown"
    assert "fabgen calibrate" in provenance["calibration"]
    assert all(j["young_modulus_mpa"] is None and j["torsional_stiffness_nmm_per_rad"] is None
               for j in manifest["joints"])
    assert any("joints[].young_modulus_mpa" in w for w in manifest["warnings"])
    # the table was used: its k at the printed infill, not Table I's
    joint = manifest["joints"][0]
    table = parse_table((tmp_path / "my-tpu.csv").read_text(), "my-tpu.csv")
    assert joint["stiffness_quantised_nmm_per_rad"] == pytest.approx(
        float(np.interp(joint["infill_pct"], table.infill_pct, table.stiffness_nmm_per_rad)), rel=0.05)


def test_table_i_builds_say_its_print_settings_are_unknown(tmp_path):
    result = build(SIXTH, tmp_path, report=False)
    material = json.loads((result.out_dir / "sixth" / "manifest.json").read_text())["material"]
    assert material["table_provenance"]["measured_with_print_settings"] == "unknown"
    assert material["table_method"] == ""
    data = (SIXTH.parents[1] / "fabgen" / "materials" / "data" / "tpu-table1.csv").read_bytes()
    assert material["table_sha256"] == hashlib.sha256(data).hexdigest()


HEADER = "coupon_id,infill_pct,arm_mm,mass_g,angle_deg,direction,hold_s\n"
GOOD = HEADER + "k20-1,20,2.075,0,9.5,load,40\nk20-1,20,2.075,30,35,load,40\nk20-1,20,2.075,0,10,unload,40\n"


@pytest.mark.parametrize("text,message", [
    (GOOD.replace("k20-1,20,2.075,30", "k25-1,20,2.075,30"),
     "m.csv row 3, column coupon_id: 'k25-1' is not a coupon of the coupon manifest (k20-1, k20-2,"),
    (GOOD.replace(",35,load", ",-3,load"), "m.csv row 3, column angle_deg: must be 0 or more degrees, got '-3'"),
    (GOOD.replace(",30,35,", ",-30,35,"), "m.csv row 3, column mass_g: must be 0 or more g, got '-30'"),
    (GOOD.replace(",30,35,", ",30,0,"), "m.csv row 3, column angle_deg: a loaded reading at angle 0"),
    (GOOD.replace(",35,load", ",nan,load"), "m.csv row 3, column angle_deg: must be a finite number, got 'nan'"),
    (GOOD.replace(",30,35,", ",inf,35,"), "m.csv row 3, column mass_g: must be a finite number, got 'inf'"),
    (HEADER + "k20-1,20,2.075,0,9.5,load,40\n",
     "m.csv row 2, column coupon_id: coupon k20-1 has a single reading; a fit needs two or more"),
    (GOOD.replace(",35,load", ",,load"), "m.csv row 3, column angle_deg: missing"),
    (GOOD.replace("30,35,load", "30,35,up"), "m.csv row 3, column direction: must be load or unload, got 'up'"),
    (GOOD.replace("k20-1,20,2.075,30", "k20-1,35,2.075,30"),
     "m.csv row 3, column infill_pct: 35 is not coupon k20-1's infill (20 %)"),
    (GOOD.replace("2.075,30", "0,30"), "m.csv row 3, column arm_mm: must be more than 0 for a reading with a mass"),
    (GOOD.replace(",30,35,", ",30,95,"), "m.csv row 3, column angle_deg: must be at most 89 degrees, got '95'"),
    (GOOD.replace("hold_s", "hold"), "m.csv row 1: header: unknown column 'hold'; the columns are coupon_id,"),
    (GOOD.replace(",40\nk20-1,20,2.075,30", ",40,x\nk20-1,20,2.075,30"),
     "m.csv row 2, column hold_s: expected 7 cells"),
    (HEADER, "m.csv: no readings"),
    (GOOD.replace("k20-1,20,2.075,30,35", "k20-1,20,2.075,0,35"),
     "m.csv row 4, column mass_g: every reading of coupon k20-1 hangs 0 g: a fit needs two masses or more"),
    ("# only a comment\n", "m.csv: no readings"),
])
def test_bad_rows_are_one_line_naming_row_and_column_and_exit_2(tmp_path, coupons, text, message):
    (tmp_path / "m.csv").write_text(text)
    done = runner.invoke(app, ["calibrate", "fit", str(tmp_path / "m.csv"), "--coupons", str(coupons[0]),
                               "--out", str(tmp_path / "t.csv"), "--filament", "x", "--date", "2026-03-01"])
    assert done.exit_code == 2, done.output
    assert done.stderr.startswith(f"error: {message}"), done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.output
    assert not (tmp_path / "t.csv").exists()


def test_a_zero_mass_baseline_is_accepted_and_its_arm_may_be_empty(tmp_path, coupons):
    baseline = GOOD.replace("k20-1,20,2.075,0,9.5", "k20-1,20,,0,9.5")
    for text in (GOOD, baseline):
        stiffer = GOOD.replace("k20-1", "k35-1").replace(",20,", ",35,").replace(",35,load", ",25,load")
        (tmp_path / "m.csv").write_text(text + stiffer.split("\n", 1)[1])
        assert len(calibrate_fit(tmp_path / "m.csv", coupons[0], tmp_path / "t.csv", "x", "2026-03-01")
                   .result.levels) == 2


@pytest.mark.parametrize("args,message", [
    (["--date", "March"], "error: --date: must be a date YYYY-MM-DD, got 'March'"),
    (["--filament", "a\tb"], "error: --filament: must be one line of 1 to 80 printable characters"),
    (["--coupons", "/nonexistent"], "error: --coupons: file not found: /nonexistent/coupons.json"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, coupons, args, message):
    (tmp_path / "m.csv").write_text(GOOD)
    options = {"--coupons": str(coupons[0]), "--filament": "x", "--date": "2026-03-01"}
    options.update(dict(zip(args[::2], args[1::2])))
    done = runner.invoke(app, ["calibrate", "fit", str(tmp_path / "m.csv"), "--out", str(tmp_path / "t.csv"),
                               *[x for kv in options.items() for x in kv]])
    assert done.exit_code == 2 and done.stderr.startswith(message), done.stderr


def test_a_table_that_does_not_rise_with_infill_is_refused(tmp_path, coupons):
    flat = {**TRUE_K, 80.0: 41.0}
    done = runner.invoke(app, ["calibrate", "fit", str(_write(tmp_path, measurement_csv(coupons[1], flat, 1))),
                               "--coupons", str(coupons[0]), "--out", str(tmp_path / "t.csv"),
                               "--filament", "x", "--date", "2026-03-01"])
    assert done.exit_code == 2 and "is not above k at 80 %" in done.stderr
    assert not (tmp_path / "t.csv").exists()


def test_a_weighed_lever_replaces_the_stated_one(tmp_path, coupons):
    m = coupons[1]
    text = measurement_csv(m, TRUE_K, 0, mass_error_g=0, angle_error_deg=0, offset_deg=0, creep=False)
    stated = fit(tmp_path, coupons, text).result.coupons[0].fit.stiffness_nmm_per_rad
    lines = text.splitlines()
    heavier = [lines[0] + ",lever_mass_g"] + [row + (",5.2" if row.startswith("k20-1,") else ",")
                                               for row in lines[1:]]
    weighed = fit(tmp_path, coupons, "\n".join(heavier) + "\n").result.coupons[0].fit.stiffness_nmm_per_rad
    assert weighed != pytest.approx(stated, rel=1e-3)
    mixed = "\n".join(heavier).replace("k20-1,20,2.075,0,", "k20-1,20,2.075,0,", 1)
    rows = mixed.splitlines()
    rows[2] = rows[2].rsplit(",", 1)[0] + ",5.3"
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(Exception, match="row 3, column lever_mass_g: coupon k20-1's lever weighs 5.2 g"):
        calibrate_fit(tmp_path / "m.csv", coupons[0], tmp_path / "t.csv", "x", "2026-03-01")


@pytest.mark.parametrize("make,message", [
    (lambda p: p.write_bytes(b"coupon_id" + b"," * (2 * 1024 * 1024)), "m.csv has 2097161 bytes, more than the 1048576"),
    (lambda p: p.mkdir(), "m.csv: a folder, not a regular file"),
    (lambda p: p.write_bytes(b"\xff\xfe" + GOOD.encode()), "error: measurements:"),
    (lambda p: p.write_text(GOOD.replace("k20-1,20,2.075,30", "k20-1,20,2.075,30\0")), "error: m.csv row 3"),
])
def test_measurement_files_are_read_bounded_and_refused_in_one_line(tmp_path, coupons, make, message):
    path = tmp_path / "m.csv"
    make(path)
    done = runner.invoke(app, ["calibrate", "fit", str(path), "--coupons", str(coupons[0]), "--out",
                               str(tmp_path / "t.csv"), "--filament", "x", "--date", "2026-03-01"])
    assert done.exit_code == 2 and done.stderr.startswith("error: ") and message in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.output


@pytest.mark.parametrize("edit,message", [
    (lambda d: d.update(fabgen_coupons=2), "fabgen_coupons: this fabgen reads version 1, got 2"),
    (lambda d: d["stiffness"][0].update(lever_mass_g="heavy"), "stiffness[0].lever_mass_g: must be a number"),
    (lambda d: d["stiffness"][1].update(id=d["stiffness"][0]["id"]), "stiffness[1].id: 'k20-1' appears twice"),
    (lambda d: d.pop("fabgen_coupons"), "not a fabgen coupon manifest (no fabgen_coupons version)"),
])
def test_a_tampered_coupon_manifest_is_one_line_naming_the_field(tmp_path, coupons, edit, message):
    folder = tmp_path / "coupons"
    folder.mkdir()
    document = json.loads((coupons[0] / "coupons.json").read_text())
    edit(document)
    (folder / "coupons.json").write_text(json.dumps(document))
    (tmp_path / "m.csv").write_text(GOOD)
    done = runner.invoke(app, ["calibrate", "fit", str(tmp_path / "m.csv"), "--coupons", str(folder), "--out",
                               str(tmp_path / "t.csv"), "--filament", "x", "--date", "2026-03-01"])
    assert done.exit_code == 2 and message in done.stderr and done.stderr.count("\n") == 1, done.stderr


def test_a_level_whose_spread_is_unknown_is_refused(tmp_path, coupons):
    two = HEADER + "k20-1,20,2.075,0,9.5,load,40\nk20-1,20,2.075,30,35,load,40\n"
    two += two.split("\n", 1)[1].replace("k20-1,20", "k35-1,35").replace(",35,load", ",25,load")
    (tmp_path / "m.csv").write_text(two)
    with pytest.raises(Exception, match="m.csv: the one coupon at 20 % has two readings"):
        calibrate_fit(tmp_path / "m.csv", coupons[0], tmp_path / "t.csv", "x", "2026-03-01")
    assert not (tmp_path / "t.csv").exists()

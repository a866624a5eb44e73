"""fabgen validate: every template passes, every broken case is caught by its own check."""

import importlib.util
import json
import math
import shutil
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from typer.testing import CliRunner

from fabgen.cli import app
from fabgen.errors import GeometryError, ValidationInputError
from fabgen.pipeline import build, read_tree, validate

from conftest import ROOT, SECOND, SIXTH

CORPUS = ROOT / "tests" / "data" / "broken"
CASES = sorted(p.name for p in CORPUS.iterdir() if p.is_dir())
runner = CliRunner()


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    out = tmp_path_factory.mktemp("good")
    return build(SIXTH, out).out_dir


TEMPLATE_FILES = sorted((ROOT / "templates").glob("*.yaml"))


def test_templates_are_all_covered():
    assert {SIXTH, SECOND} <= set(TEMPLATE_FILES) and len(TEMPLATE_FILES) >= 4


@pytest.mark.parametrize("template", TEMPLATE_FILES, ids=[t.stem for t in TEMPLATE_FILES])
def test_every_part_of_every_template_passes(tmp_path, template):
    result = build(template, tmp_path, report=False)
    report = validate(result.out_dir)
    assert report.passed, [r for r in report.failures]
    checks = {r.check for r in report.results}
    assert {"mesh.closed", "mesh.self_intersection", "dimensions.bounds", "wall.channel",
            "wall.pocket", "wall.anchor", "tendon.path", "tendon.side", "fit.pocket",
            "motion.collision", "plate.objects", "plate.infill", "plate.settings", "plate.tabs",
            "plate.layers", "plate.layout"} <= checks
    # 15 parts, 7 joints, 6 plate files (TPU, ABS and multi-material, each for PrusaSlicer and for Orca/Cura),
    # the finger's MuJoCo file and the hand's
    assert len({r.item for r in report.results}) == 15 + 7 + 6 + 2
    plates = {r.item for r in report.results if r.check == "plate.tabs"}
    finger = result.solutions[0].finger.name
    assert plates == {f"{finger}-{kind}{suffix}.3mf" for kind in ("tpu", "multi") for suffix in ("", "-orca")}


def test_measured_figures_match_the_geometry(good):
    report = validate(good)
    figures = {(r.item, r.check): r.figures for r in report.results}
    assert figures[("link-02-straight", "wall.channel")]["wall_mm"] == pytest.approx(8 - 6 - 0.65, abs=2e-3)
    assert figures[("link-02-straight", "wall.pocket")]["wall_mm"] == pytest.approx((25 - 21.3) / 2, abs=1e-3)
    assert figures[("link-07-tip", "wall.anchor")]["wall_mm"] == pytest.approx(8 - 6 - 1.1, abs=5e-3)
    assert figures[("joint-03", "fit.pocket")]["worst_deviation_mm"] < 1e-4
    # box links of height H touch when the flexure's radius of curvature is H / 2: q = l / (H / 2)
    touch = figures[("joint-03", "motion.collision")]["touch_angle_rad"]
    assert touch == pytest.approx(13 / 8, abs=2e-3)


def overlay(good, case, tmp_path):
    """A copy of the good build with the case's files laid over it (and its ``remove`` list gone)."""
    target = tmp_path / "design"
    shutil.copytree(good, target)
    for path in (CORPUS / case).rglob("*"):
        if path.is_file() and path.name != "expect.json":
            destination = target / path.relative_to(CORPUS / case)
            destination.write_bytes(path.read_bytes())
    for name in json.loads((CORPUS / case / "expect.json").read_text()).get("remove", []):
        (target / name).unlink()
    return target


@pytest.mark.parametrize("case", CASES)
def test_broken_case_is_caught_by_its_own_check(good, tmp_path, case):
    expect = json.loads((CORPUS / case / "expect.json").read_text())
    folder = overlay(good, case, tmp_path)
    if expect["exit"] == 2:
        with pytest.raises(ValidationInputError) as info:
            validate(folder)
        assert expect["message"] in str(info.value)
        return
    report = validate(folder)
    assert report.passed == (expect["exit"] == 0), report.failures
    failed = {(r.item, r.check) for r in report.failures}
    for item, check in expect["fails"]:
        assert (item, check) in failed, (case, sorted(failed))
    messages = " ".join(r.measured for r in report.failures if [r.item, r.check] in expect["fails"])
    assert expect["message"] in (messages if expect["fails"] else f"{len(report.results)} checks, 0 failed")


def test_corpus_is_what_the_script_makes(good):
    spec = importlib.util.spec_from_file_location("corpus", ROOT / "scripts" / "make_broken_corpus.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    made = module.corpus(read_tree(good.parent / good.name))
    committed = {p.relative_to(CORPUS).as_posix(): p.read_bytes()
                 for p in CORPUS.rglob("*") if p.is_file()}
    assert made.keys() == committed.keys()
    stale = [name for name in made if made[name] != committed[name]]
    assert not stale, f"run scripts/make_broken_corpus.py: {stale}"


def test_cli_exit_codes_and_junit_agree(good, tmp_path):
    junit, report_json = tmp_path / "report.xml", tmp_path / "report.json"
    ok = runner.invoke(app, ["validate", str(good), "--junit", str(junit), "-q"])
    assert ok.exit_code == 0, ok.output
    assert ET.parse(junit).getroot().get("failures") == "0"
    broken = overlay(good, "thin-channel-wall", tmp_path)
    bad = runner.invoke(app, ["validate", str(broken), "--junit", str(junit), "--json", str(report_json)])
    assert bad.exit_code == 1
    root = ET.parse(junit).getroot()
    cases = root.findall(".//testcase")
    failures = [c for c in cases if c.find("failure") is not None]
    document = json.loads(report_json.read_text())
    assert int(root.get("failures")) == len(failures) == document["failures"] >= 1
    assert int(root.get("tests")) == len(cases) == document["checks"]
    lines = bad.output.splitlines()
    first_row = next(line for line in lines if "FAIL" in line or " ok " in line)
    assert "FAIL" in first_row  # failures first
    assert "wall.channel" in bad.output


def test_unreadable_folder_or_manifest_exits_2(good, tmp_path):
    assert runner.invoke(app, ["validate", str(tmp_path / "missing")]).exit_code == 2
    broken = tmp_path / "broken"
    shutil.copytree(good, broken)
    (broken / "sixth" / "manifest.json").write_text("{not json")
    result = runner.invoke(app, ["validate", str(broken)])
    assert result.exit_code == 2 and "not a fabgen manifest" in result.output
    (tmp_path / "empty").mkdir()
    assert runner.invoke(app, ["validate", str(tmp_path / "empty")]).exit_code == 2


@pytest.mark.parametrize("version, which", [(1, "manifest version 1"), (None, "no manifest version")])
@pytest.mark.parametrize("command", ["validate", "report"])
def test_an_older_manifest_says_to_rebuild(good, tmp_path, command, version, which):
    """Issue 8: validate and report refuse a manifest of an older layout in one line, exit 2."""
    old = tmp_path / "old"
    shutil.copytree(good, old)
    path = old / "sixth" / "manifest.json"
    document = json.loads(path.read_text())
    document.pop("fabgen_manifest")
    if version is not None:
        document = {"fabgen_manifest": version, **document}
    path.write_text(json.dumps(document))
    result = runner.invoke(app, [command, str(old)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].endswith(f"sixth/manifest.json: written by an older fabgen ({which}); "
                             "rebuild with fabgen build")
    assert not (old / "sixth" / "report").exists()  # nothing half-written


def test_a_bad_manifest_field_is_named_by_validate(good, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(good, broken)
    path = broken / "sixth" / "manifest.json"
    document = json.loads(path.read_text())
    del document["parts"][3]["bounds_mm"]
    path.write_text(json.dumps(document))
    result = runner.invoke(app, ["validate", str(broken)])
    assert result.exit_code == 2
    assert result.output.strip().splitlines()[-1].endswith("sixth/manifest.json: parts[3].bounds_mm: missing")


def test_build_refuses_to_write_an_invalid_part(tmp_path, monkeypatch):
    import fabgen.fabrication as fabrication
    real = fabrication.build_part

    def thin(plan):
        part = real(plan)
        if plan.name != "link-03-straight":
            return part
        from fabgen.geometry import make_part
        v = np.array(part.vertices_mm)
        v[np.isclose(v[:, 1], 8.0), 1] = 7.2
        return make_part(part.name, v, part.faces, part.expected_volume_mm3)

    monkeypatch.setattr(fabrication, "build_part", thin)
    with pytest.raises(GeometryError, match="wall.channel"):
        build(SIXTH, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_validating_one_finger_folder(good):
    report = validate(good / "sixth")
    assert report.passed and len(report.results) > 100


def test_report_figures_are_finite_or_reported_as_none(good):
    report = validate(good)
    for r in report.results:
        for value in r.figures.values():
            assert math.isfinite(value) or value == math.inf


def test_the_readme_states_what_validate_reads():
    """The README's "What validate reads" table gives the caps the code enforces."""
    import re

    from fabgen.export.zipread import ZIP_LIMITS
    from fabgen.validation.files import READ_LIMITS

    text = (ROOT / "README.md").read_text()
    table = text.split("### What validate reads\n", 1)[1].split("\n## ", 1)[0]
    rows = dict(re.findall(r"^\| (.+?) \| (.+?) \|$", table, re.M))
    assert f"at most {READ_LIMITS.entries}, nested at most {READ_LIMITS.depth} deep" in \
        rows["files and folders below the folder"]
    assert f"at most {READ_LIMITS.manifest_bytes} bytes" in rows["`manifest.json`"]
    assert f"at most {READ_LIMITS.stl_bytes} bytes" in rows["a part's STL"]
    assert f"at most {READ_LIMITS.plate_bytes} bytes" in rows["a plate's 3MF"]
    assert f"at most {READ_LIMITS.other_bytes} bytes" in rows["a file fabgen writes after the manifest"]
    assert f"at most {READ_LIMITS.finger_bytes} bytes" in rows["one finger's files together"]
    zipped = rows["a 3MF's zip entries"]
    assert f"at most {ZIP_LIMITS.entries} entries" in zipped
    assert f"at most {ZIP_LIMITS.entry_bytes} bytes" in zipped
    assert f"together at most {ZIP_LIMITS.total_bytes} bytes" in zipped
    assert f"at most {ZIP_LIMITS.ratio:g}:1" in zipped


def test_files_fabgen_writes_after_the_manifest_are_never_unlisted(tmp_path):
    """A build with its report and `fabgen report` again: no warning; an extra file is one."""
    from fabgen.pipeline import report

    built = build(SIXTH, tmp_path, report=True).out_dir
    report(built)
    assert validate(built).warnings == ()
    (built / "sixth" / "report" / "notes.txt").write_text("mine")
    (built / "notes.txt").write_text("mine")
    warnings = validate(built).warnings
    assert [w.split(":")[0] for w in warnings] == ["notes.txt", "sixth/report/notes.txt"]
    strict = validate(built, strict=True)
    assert {(r.item, r.check) for r in strict.failures} == {("notes.txt", "files.unlisted"),
                                                           ("report/notes.txt", "files.unlisted")}


def test_a_link_inside_the_folder_is_followed(good, tmp_path):
    linked = tmp_path / "linked"
    shutil.copytree(good, linked)
    part = linked / "sixth" / "parts" / "flexure-01.stl"
    (linked / "sixth" / "kept.stl").write_bytes(part.read_bytes())
    part.unlink()
    part.symlink_to("../kept.stl")
    report = validate(linked)
    assert report.passed and [w.split(":")[0] for w in report.warnings] == ["sixth/kept.stl"]


def _rewrite_entry(plate, entry: str, edit) -> None:
    """Rewrite one entry of a 3MF package in place, keeping the others."""
    import io
    import zipfile

    source = zipfile.ZipFile(io.BytesIO(plate.read_bytes()))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            target.writestr(info, edit(data.decode()).encode() if info.filename == entry else data,
                            compress_type=zipfile.ZIP_DEFLATED)
    plate.write_bytes(buffer.getvalue())


def test_settings_edited_in_the_file_and_the_manifest_alike_are_still_caught(good, tmp_path):
    """Issue 9: a flexure's settings are judged against what its stiffness needs, not only against the manifest."""
    edited = tmp_path / "edited"
    shutil.copytree(good, edited)
    folder = edited / "sixth"
    _rewrite_entry(folder / "sixth-tpu.3mf", "Metadata/Slic3r_PE_model.config",
                   lambda text: text.replace('key="perimeters" value="1"', 'key="perimeters" value="3"'))
    document = json.loads((folder / "manifest.json").read_text())
    for obj in document["plates"][0]["objects"]:
        obj["settings"]["prusaslicer"]["perimeters"] = "3"
    (folder / "manifest.json").write_text(json.dumps(document))
    report = validate(edited)
    failed = {(r.item, r.check): r.measured for r in report.failures}
    assert set(failed) == {("sixth-tpu.3mf", "plate.settings")}, sorted(failed)
    assert "flexure-01 prusaslicer (manifest) perimeters = '3', not '1'" in failed["sixth-tpu.3mf", "plate.settings"]


def test_a_first_layer_thinner_than_the_flexure_layers_is_caught(good, tmp_path):
    edited = tmp_path / "edited"
    shutil.copytree(good, edited)
    _rewrite_entry(edited / "sixth" / "sixth-multi.3mf", "Metadata/Slic3r_PE.config",
                   lambda text: text.replace("; first_layer_height = 0.25", "; first_layer_height = 0.2"))
    _rewrite_entry(edited / "sixth" / "sixth-tpu-orca.3mf", "Metadata/project_settings.config",
                   lambda text: text.replace('"initial_layer_print_height": "0.25"',
                                             '"initial_layer_print_height": "0.2"'))
    failed = {(r.item, r.check): r.measured for r in validate(edited).failures}
    assert failed == {("sixth-multi.3mf", "plate.layers"): "plate config: first_layer_height = '0.2'",
                      ("sixth-tpu-orca.3mf", "plate.layers"): "plate config: initial_layer_print_height = '0.2'"}

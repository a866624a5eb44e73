"""fabgen build end to end: stiffness, parts, manifest, determinism, atomic writes."""

import json

import numpy as np
import pytest
import trimesh

import fabgen.fabrication as fabrication
from fabgen.errors import SolveError
from fabgen.pipeline import build, solve

from conftest import PAPER_FIRST_SYNERGY, SECOND, SIXTH
from meshtools import is_solid


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    return {t.stem: build(t, out) for t in (SIXTH, SECOND)}


def manifest(result):
    return json.loads((result.out_dir / "sixth" / "manifest.json").read_text())


def test_template_designs_the_papers_stiffness():
    _, (solution,) = solve(SIXTH)
    designed = solution.stiffness_nmm_per_rad
    relative = np.abs(designed / np.array(PAPER_FIRST_SYNERGY) - 1)
    print("designed:", np.round(designed, 3), "worst vs paper %.3f %%" % (100 * relative.max()))
    assert relative.max() < 0.01
    assert designed.max() == pytest.approx(46.052)  # fit-material: stiffest joint at 100 %
    # eq. (9) as printed is within 3 % (and low) on the template
    eq9 = solution.eq9_nmm_per_rad / designed - 1
    print("eq. (9) as printed vs designed, %:", np.round(100 * eq9, 2))
    assert np.all(eq9 < 0) and np.all(eq9 > -0.03)
    # the designed finger reproduces the target; the quantised one is close
    assert solution.designed.rms_error_mm < 1e-6
    assert 0 < solution.quantised.rms_error_mm < 5


def test_second_template_switches_the_proximal_joint():
    _, (solution,) = solve(SECOND)
    assert solution.stiffness.routing == ("switched",) + ("straight",) * 6
    assert np.all(solution.stiffness_nmm_per_rad > 0)


def test_manifest_fields(built):
    m = manifest(built["soft-sixthfinger"])
    import hashlib
    assert m["design"]["name"] == "soft-sixthfinger"
    assert m["design"]["sha256"] == hashlib.sha256(SIXTH.read_bytes()).hexdigest()
    target = SIXTH.parent / m["design"]["target_file"]
    assert m["design"]["target_sha256"] == hashlib.sha256(target.read_bytes()).hexdigest()
    assert m["tendon_model"] == "exact" and m["material"]["mapping"] == "pchip"
    assert [j["index"] for j in m["joints"]] == list(range(1, 8))
    for joint in m["joints"]:
        for key in ("stiffness_nmm_per_rad", "stiffness_quantised_nmm_per_rad", "routing",
                    "infill_pct", "young_modulus_mpa", "lateral_stiffness_nmm_per_rad",
                    "torsional_stiffness_nmm_per_rad", "stiffness_spread", "flexure_part",
                    "link_part", "stiffness_eq9_nmm_per_rad"):
            assert key in joint
        assert (built["soft-sixthfinger"].out_dir / "sixth" / joint["flexure_part"]).is_file()
        assert (built["soft-sixthfinger"].out_dir / "sixth" / joint["link_part"]).is_file()
    tendon = m["tendon"]
    # the user's actuation (max_force_n: 1.5, scale: fit-material) next to what the finger needs
    assert m["actuation"]["scale"] == "fit-material" and m["actuation"]["max_force_n"] == 1.5
    # the printed finger's force: the continuous design's 46.052 / 46.1 N re-optimised with its
    # whole-step infill (issue 11), within a few per cent of it
    assert m["actuation"]["force_needed_at_last_sample_n"] == pytest.approx(46.052 / 46.1, rel=0.1)
    assert m["actuation"]["scale_factor"] == m["actuation"]["force_needed_at_last_sample_n"]  # 1 N
    # travel: sum of eq. (10) over the joints at full force, by hand
    q = np.array(m["prediction"]["joint_angles_rad"][-1])
    by_hand = np.sum(13 - 2 * (13 / q) * np.sin(q / 2) * (13 / q - 6) / (13 / q))
    assert tendon["travel_mm"] == pytest.approx(by_hand, rel=1e-9)
    # straight channels: 6 links of 14 mm, tip to its anchor (14 - 3), 7 flexure gaps of 13
    # base and six links 14 mm each, the flexures 13 mm, and the tip's channel to its counterbore
    # (11 mm along x, jogging 0.75 mm toward the mid-plane where the knot's counterbore fits)
    tip_route = np.array(next(p for p in m["parts"] if p["role"] == "tip")["tendon_route_mm"])
    tip = float(np.sum(np.linalg.norm(np.diff(tip_route, axis=0), axis=1)))
    assert 11 < tip < 11.1 and tip_route[-1][0] == pytest.approx(11)
    assert tendon["rest_length_mm"] == pytest.approx(7 * 14 + tip + 7 * 13)
    prediction = m["prediction"]
    assert len(prediction["fingertip_mm"]) == len(prediction["target_fingertip_mm"]) == 21
    assert m["metrics"]["after_quantisation"]["rms_error_mm"] == pytest.approx(
        np.sqrt(np.mean(np.square(prediction["error_mm"]))), rel=1e-9)


def test_actuation_records_the_users_force_or_null(design_copy):
    """Issue 8: the design's actuation reaches the manifest: max_force_n as given, null when not."""
    from fabgen.design import load_design
    from fabgen.fabrication import finger_files
    from fabgen.solution import solve_finger

    # fit-material: the printed finger's force is re-optimised with its infill (issue 11)
    cases = {"scale: fit-material": (None, "fit-material", 46.052 / 46.1, 0.1),
             "max_force_n: 1.5, scale: fit-material": (1.5, "fit-material", 46.052 / 46.1, 0.1),
             "max_force_n: 0.99, scale: fixed-force": (0.99, "fixed-force", 0.99, 1e-9)}
    for text, (given, scale, needed, within) in cases.items():
        design = load_design(design_copy(SIXTH, {"max_force_n: 1.5, scale: fit-material": text}))
        made = finger_files(design, solve_finger(design, design.fingers[0]))
        assert json.loads(made.files["manifest.json"])["actuation"]["max_force_n"] == given  # null
        record = made.manifest.actuation
        assert (record.max_force_n, record.scale) == (given, scale)
        assert record.force_needed_at_last_sample_n == pytest.approx(needed, rel=within)


def test_every_part_is_a_valid_volume(built):
    for result in built.values():
        stls = sorted((result.out_dir / "sixth" / "parts").glob("*.stl"))
        assert len(stls) == 15 + 2  # and the fit coupon's pocket and tab
        rows = {r["file"]: r for r in manifest(result)["parts"]}
        for path in stls:
            mesh = trimesh.load(path, file_type="stl")
            assert mesh.is_volume, path.name
            assert len(mesh.split(only_watertight=False)) == 1, path.name
            assert mesh.volume == pytest.approx(rows[f"parts/{path.name}"]["volume_mm3"], rel=1e-5)


def solid_at(mesh, point):
    return is_solid(mesh.vertices, mesh.faces, point)


def test_channel_side_and_kind_follow_the_routing(built):
    result = built["second-synergy"]
    m = manifest(result)
    sides = {"straight": 1, "switched": -1}
    routing = [sides[j["routing"]] for j in m["joints"]]
    assert routing[0] == -1
    parts = result.out_dir / "sixth" / "parts"
    links = sorted(parts.glob("link-*.stl"))
    transforms = {r["file"]: np.array(r["print_transform"]) for r in m["parts"]}
    for index, path in enumerate(links):
        mesh = trimesh.load(path, file_type="stl")
        mesh.apply_transform(np.linalg.inv(transforms[f"parts/{path.name}"]))  # back to the link frame
        length = mesh.bounds[1][0]
        entry = routing[max(index - 1, 0)] if index else routing[0]
        exit_ = routing[index] if index < len(routing) else routing[-1]
        kind = path.stem.split("-")[-1]
        assert kind in ("base", "straight", "crossing", "tip"), path.name
        if kind in ("straight", "crossing"):
            assert (kind == "crossing") == (entry != exit_), path.name
        # just inside each face the channel is on its side of the mid-plane
        assert not solid_at(mesh, (0.5, 6.0 * entry, 0.0)), path.name
        assert solid_at(mesh, (0.5, -6.0 * entry, 0.0)), path.name
        if path.stem.endswith("tip"):
            continue
        assert not solid_at(mesh, (length - 0.5, 6.0 * exit_, 0.0)), path.name
        assert solid_at(mesh, (length - 0.5, -6.0 * exit_, 0.0)), path.name


def test_two_builds_are_byte_identical(tmp_path):
    first = build(SECOND, tmp_path / "a")
    second = build(SECOND, tmp_path / "b")
    names = [p.relative_to(first.out_dir) for p in first.files]
    assert names == [p.relative_to(second.out_dir) for p in second.files]
    for name in names:
        assert (first.out_dir / name).read_bytes() == (second.out_dir / name).read_bytes(), name


def test_a_failed_build_leaves_the_previous_output(tmp_path, monkeypatch):
    result = build(SIXTH, tmp_path)
    before = {p: p.read_bytes() for p in result.files}

    def broken(*args, **kwargs):
        raise SolveError("fingers[0]", "injected failure")

    monkeypatch.setattr(fabrication, "build_part", broken)
    with pytest.raises(SolveError):
        build(SIXTH, tmp_path)
    after = {p: p.read_bytes() for p in sorted(result.out_dir.rglob("*")) if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["soft-sixthfinger"]  # no staging left


def test_rebuild_replaces_the_output_whole(tmp_path):
    result = build(SIXTH, tmp_path)
    stale = result.out_dir / "sixth" / "parts" / "stale.stl"
    stale.write_bytes(b"old")
    build(SIXTH, tmp_path)
    assert not stale.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["soft-sixthfinger"]


def test_material_range_error_names_the_joints(design_copy, tmp_path):
    path = design_copy(SIXTH, {"first-synergy.csv": "wide.csv", "modules: 7": "modules: 2"})
    force = np.linspace(0, 1, 5)
    from fabgen.mechanics.chain import Chain
    from fabgen.mechanics.statics import solve_joint_angles_rad
    q = solve_joint_angles_rad(Chain.of(13.0, 6.0, 14.0, n_joints=2), np.array([3.0, 60.0]), np.ones(2), force)
    rows = ["f_n,q1,q2"] + [f"{f},{a},{b}" for f, (a, b) in zip(force, q)]
    (tmp_path / "wide.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(SolveError, match=r"fingers\[0\]: stiffness ratios span 20x \(joint 1 to joint 2\)"):
        solve(path)


def test_template_trajectories_are_what_the_script_generates():
    import importlib.util

    from conftest import ROOT
    spec = importlib.util.spec_from_file_location("make", ROOT / "scripts" / "make_trajectories.py")
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    for name, (title, stiffness, sides) in make.TRAJECTORIES.items():
        assert (ROOT / "templates" / name).read_text() == make.trajectory_csv(title, stiffness, sides)


def test_build_writes_plates_and_profiles_that_agree_with_the_manifest(built):
    """Issue 3: both plates, every slicer's per-object infill = the manifest's (read independently)."""
    import zipfile
    from xml.etree import ElementTree as ET

    folder = built["soft-sixthfinger"].out_dir / "sixth"
    m = manifest(built["soft-sixthfinger"])
    want = {j["plate"]["object"]: j["infill_pct"] for j in m["joints"]}
    assert all(j["plate"]["file"] == "sixth-tpu.3mf" for j in m["joints"])
    with zipfile.ZipFile(folder / "sixth-tpu.3mf") as z:
        model = ET.fromstring(z.read("3D/3dmodel.model"))
        prusa = ET.fromstring(z.read("Metadata/Slic3r_PE_model.config"))
        orca = ET.fromstring(z.read("Metadata/model_settings.config"))
        prusa_plate = z.read("Metadata/Slic3r_PE.config").decode()
    core = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
    ids = {o.get("id"): o.get("name") for o in model.iter(f"{core}object")}
    assert set(ids.values()) == set(want)
    for joint in m["joints"]:
        assert ids[str(joint["plate"]["object_id"])] == joint["plate"]["object"]
    for o in model.iter(f"{core}object"):
        cura = [e.text for e in o.iter(f"{core}metadata") if e.get("name") == "cura:infill_sparse_density"]
        assert cura == [f"{want[o.get('name')]:g}"]
    for config, key in ((prusa, "fill_density"), (orca, "sparse_infill_density")):
        for o in config.iter("object"):
            values = [e.get("value") for e in o.findall("metadata") if e.get("key") == key]
            assert values == [f"{want[ids[o.get('id')]]:g}%"]
    for line in ("; perimeters = 1", "; top_solid_layers = 0", "; bottom_solid_layers = 0",
                 "; solid_infill_below_area = 0", "; fill_pattern = rectilinear"):
        assert line in prusa_plate
    for joint in m["joints"]:  # the settings the k(infill) table assumes go with each flexure
        assert joint["print_settings"]["prusaslicer"]["perimeters"] == "1"
        assert joint["print_settings"]["orcaslicer"]["wall_loops"] == "1"
    profiles = sorted(p.name for p in (folder / "profiles").iterdir())
    flexures = [f"flexure-{i:02d}" for i in range(1, 8)]
    assert profiles == sorted(["prusaslicer-tpu-plate.ini", "prusaslicer-abs.ini", "prusaslicer-multi-material.ini",
                               "orcaslicer-tpu-plate.json", "orcaslicer-abs.json", "cura-tpu-plate.def.json"]
                              + [f"prusaslicer-{f}.ini" for f in flexures] + [f"orcaslicer-{f}.json" for f in flexures]
                              + [f"cura-{f}.def.json" for f in flexures])
    assert sorted(m["profiles"]) == sorted(f"profiles/{name}" for name in profiles)
    ini = (folder / "profiles" / "prusaslicer-flexure-03.ini").read_text()
    assert f"fill_density = {want['flexure-03']:g}%" in ini
    cura = json.loads((folder / "profiles" / "cura-flexure-03.def.json").read_text())["overrides"]
    assert cura["infill_sparse_density"]["default_value"] == f"{want['flexure-03']:g}"
    assert cura["layer_height"]["default_value"] == cura["layer_height_0"]["default_value"] == "0.25"
    multi = (folder / "profiles" / "prusaslicer-multi-material.ini").read_text()
    assert "wipe_tower_y = 165\n" in multi and "first_layer_height = 0.25\n" in multi
    plates = sorted(p.name for p in folder.glob("*.3mf"))
    assert plates == sorted(f"sixth-{kind}{suffix}.3mf" for kind in ("tpu", "abs", "multi") for suffix in ("", "-orca"))
    assert sorted(p["file"] for p in m["plates"]) == plates


def test_stls_are_in_print_orientation(built):
    folder = built["soft-sixthfinger"].out_dir / "sixth" / "parts"
    flexure = trimesh.load(folder / "flexure-01.stl", file_type="stl")
    assert flexure.extents[2] == pytest.approx(2.5) and flexure.bounds[0][2] == pytest.approx(0)
    link = trimesh.load(folder / "link-02-straight.stl", file_type="stl")
    assert link.extents[2] == pytest.approx(14.0)  # standing on its proximal face: channel vertical


def test_3mf_objects_read_by_trimesh_match_their_stls(built):
    """Round trip: trimesh loads each plate; every object equals its STL (volume, placed size).

    The Orca/Cura layout holds each part and each tab modifier as a mesh of its own: the parts equal
    their STLs and the tabs lie inside their flexure. The PrusaSlicer layout appends a flexure's tab
    boxes to its mesh (PrusaSlicer's volume table tells them apart; trimesh sees one mesh), so there
    a flexure's volume is its STL's and the two boxes'.
    """
    from fabgen.export.plate import TAB_INSET_MM

    folder = built["second-synergy"].out_dir / "sixth"
    m = manifest(built["second-synergy"])
    shapes = {p["file"][len("parts/"):-len(".stl")]: p["shape"] for p in m["parts"]}

    def tabs_mm3(shape):
        inset = TAB_INSET_MM
        return 2 * (shape["tab_mm"] - inset) * (shape["thickness_mm"] - 2 * inset) * (shape["width_mm"] - 2 * inset)

    for plate in ("sixth-tpu", "sixth-abs", "sixth-multi"):
        for suffix in ("", "-orca"):
            scene = trimesh.load(folder / f"{plate}{suffix}.3mf", file_type="3mf")
            placed = {name: scene.geometry[g].copy().apply_transform(scene.graph[name][0])
                      for name, g in ((n, scene.graph[n][1]) for n in scene.graph.nodes_geometry)}
            parts = {name: mesh for name, mesh in placed.items() if name in shapes}
            assert len(parts) == {"sixth-tpu": 7, "sixth-abs": 8, "sixth-multi": 15}[plate]
            tabs = [mesh for name, mesh in placed.items() if name not in shapes]
            flexures = [name for name in parts if name.startswith("flexure")]
            assert len(tabs) == (2 * len(flexures) if suffix else 0), (plate, sorted(placed))
            for name, mesh in parts.items():
                stl = trimesh.load(folder / "parts" / f"{name}.stl", file_type="stl")
                extra = tabs_mm3(shapes[name]) if name in flexures and not suffix else 0.0
                assert mesh.volume == pytest.approx(stl.volume + extra, rel=1e-6), (plate, suffix, name)
                assert np.allclose(mesh.extents, stl.extents, atol=1e-5), (plate, name)
                assert mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-6)  # on the bed, as the STL
            for tab in tabs:
                assert any(np.all(tab.bounds[0] >= parts[f].bounds[0] - 1e-9)
                           and np.all(tab.bounds[1] <= parts[f].bounds[1] + 1e-9) for f in flexures)


def test_fixed_force_at_the_trajectorys_own_force_returns_the_generating_stiffness(design_copy):
    """The template's trajectory was made at 1 N from the paper's stiffness; at 0.99 N it scales by 0.99."""
    path = design_copy(SIXTH, {"max_force_n: 1.5, scale: fit-material": "max_force_n: 0.99, scale: fixed-force"})
    _, (solution,) = solve(path)
    assert np.allclose(solution.stiffness_nmm_per_rad, 0.99 * np.array(PAPER_FIRST_SYNERGY), rtol=1e-8)
    assert solution.scaling.max_force_n == pytest.approx(0.99)
    # at 1 N the stiffest joint (46.1) is above Table I's 46.052: refused with the force that fits
    path = design_copy(SIXTH, {"max_force_n: 1.5, scale: fit-material": "max_force_n: 1.0, scale: fixed-force"})
    with pytest.raises(SolveError, match=r"fingers\[0\].actuation.max_force_n: joints 7 above .* between "
                                         r"0.7111 and 0.9989 N fits"):
        solve(path)


def test_linear_tendon_model_makes_eq9_exact(design_copy):
    path = design_copy(SIXTH, {"tendon_model: exact": "tendon_model: linear"})
    _, (solution,) = solve(path)
    assert np.allclose(solution.eq9_nmm_per_rad, solution.stiffness_nmm_per_rad, rtol=1e-12)
    # the trajectory was made with the exact model: the linear one reads it differently
    assert not np.allclose(solution.stiffness_nmm_per_rad / solution.stiffness_nmm_per_rad[-1],
                           np.array(PAPER_FIRST_SYNERGY) / PAPER_FIRST_SYNERGY[-1], rtol=1e-3)


def test_a_design_with_two_fingers_builds_both(design_copy, tmp_path):
    from conftest import TEMPLATES
    import shutil
    shutil.copy(TEMPLATES / "first-synergy-fingertip.csv", tmp_path / "first-synergy-fingertip.csv")
    second = """
  - name: thumb
    modules: 7
    actuation: {scale: fit-material}
    target:
      fingertip_trajectory: first-synergy-fingertip.csv
"""
    path = design_copy(SIXTH, {"      joint_trajectory: first-synergy.csv\n":
                               "      joint_trajectory: first-synergy.csv\n" + second})
    result = build(path, tmp_path / "out")
    assert sorted(p.name for p in result.out_dir.iterdir()) == ["sixth", "soft-sixthfinger.xml",
                                                                "thumb"]
    assert (result.out_dir / "thumb" / "report" / "fingertip-path.png").is_file()
    assert not (result.out_dir / "sixth" / "report").exists()
    sixth, thumb = result.solutions
    # the thumb designs from the sixth finger's own fingertip path: the same stiffness comes back
    assert np.allclose(thumb.stiffness_nmm_per_rad, sixth.stiffness_nmm_per_rad, rtol=1e-4)


def test_a_small_bed_numbers_the_plates_and_every_file_checks(design_copy, tmp_path):
    """Issue 9 §3: the design's printer.bed_mm lays every plate out; a finger that needs more beds is numbered."""
    from fabgen.pipeline import validate

    path = design_copy(SIXTH, {"name: soft-sixthfinger": "name: soft-sixthfinger\nprinter: {bed_mm: [60, 100]}"})
    result = build(path, tmp_path / "out", report=False)
    m = manifest(result)
    files = sorted(p["file"] for p in m["plates"])
    assert files == sorted(p.name for p in (result.out_dir / "sixth").glob("*.3mf"))
    tpu = [f for f in files if f.startswith("sixth-tpu-") and not f.endswith("-orca.3mf") and f != "sixth-tpu-orca.3mf"]
    assert tpu == ["sixth-tpu-1.3mf", "sixth-tpu-2.3mf"] and "sixth-tpu-2-orca.3mf" in files
    assert sum(f.startswith("sixth-multi-") and not f.endswith("-orca.3mf") for f in files) > 2
    assert {p["bed_mm"] == [60.0, 100.0] for p in m["plates"]} == {True} and m["printer"]["bed_mm"] == [60.0, 100.0]
    on = {j["plate"]["file"] for j in m["joints"]}
    assert on == {"sixth-tpu-1.3mf", "sixth-tpu-2.3mf"}
    report = validate(result.out_dir)  # plate.layout: every object inside the 60 x 100 mm bed, apart
    assert report.passed, report.failures
    assert {r.item for r in report.results if r.check == "plate.layout"} == set(files)

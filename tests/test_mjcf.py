"""The MuJoCo files: written by every build, loaded by MuJoCo as they are, and agreeing with fabgen.

The agreement is against fabgen's own statics (``mechanics.statics`` at the
quantised stiffness): every template and a design with several switched
joints, at five tendon forces up to the one the finger needs at its fullest
target sample, by MuJoCo's static equilibrium (Newton on its generalised
forces) and, once, by stepping until it settles.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, SIXTH, TEMPLATES
from fabgen.design import MountSpec, SimulationSpec
from fabgen.errors import DesignError
from fabgen.manifest import read_manifest
from fabgen.pipeline import build, validate

from optional import need  # noqa: E402

mujoco = need("mujoco")
from fabgen.simulation import finger_mjcf, hand_mjcf  # noqa: E402
from fabgen.simulation import mujoco_statics as ms  # noqa: E402
from fabgen.simulation.model import DENSITY_KG_M3, site_inset_mm  # noqa: E402

TEMPLATE_FILES = sorted(TEMPLATES.glob("*.yaml"))
JOINT_TOLERANCE_RAD = 0.005
FINGERTIP_TOLERANCE_MM = 0.5
TRAVEL_TOLERANCE = 0.01


def switched_design(folder):
    """The first synergy with joints 3 and 5 bent backwards: eq. (9) switches them (Remark 3)."""
    rows = [line.split(",") for line in (TEMPLATES / "first-synergy.csv").read_text().splitlines()
            if not line.startswith("#")]
    out = [rows[0]] + [[r[0]] + [f"{-float(v):.9g}" if j in (3, 5) else v
                                 for j, v in enumerate(r[1:], start=1)] for r in rows[1:]]
    (folder / "switched.csv").write_text("\n".join(",".join(r) for r in out) + "\n")
    text = SIXTH.read_text().replace("name: soft-sixthfinger", "name: switched")
    (folder / "switched.yaml").write_text(text.replace("first-synergy.csv", "switched.csv"))
    return folder / "switched.yaml"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every template and the switched design, built once: name -> (output folder, manifests)."""
    root = tmp_path_factory.mktemp("mjcf")
    designs = {t.stem: t for t in TEMPLATE_FILES}
    designs["switched"] = switched_design(root)
    out = {}
    for name, path in designs.items():
        result = build(path, root / "out", report=False)
        manifests = [read_manifest((d / "manifest.json").read_bytes(), d.name)
                     for d in sorted(result.out_dir.iterdir()) if d.is_dir()]
        out[name] = (result.out_dir, manifests)
    return out


def levels(manifest) -> np.ndarray:
    return manifest.prediction.force_n[-1] * np.arange(1, 6) / 5


def test_the_switched_design_has_switched_joints_and_crossing_links(built):
    _, (manifest,) = built["switched"]
    assert [int(s) for s in manifest.sides] == [1, 1, -1, 1, -1, 1, 1]
    assert sum(p.stem.endswith("crossing") for p in manifest.parts) == 4


@pytest.mark.parametrize("name", [t.stem for t in TEMPLATE_FILES] + ["switched"])
def test_mujoco_agrees_with_fabgens_statics_at_five_forces(built, name):
    folder, (manifest,) = built[name]
    model, data = ms.load(folder / manifest.finger / f"{manifest.finger}.xml")
    result = ms.agreement(model, data, manifest, levels(manifest))
    assert result.contacts == 0 and result.residual < 1e-10
    assert result.worst_joint_rad <= JOINT_TOLERANCE_RAD, result.joint_error_rad
    assert result.worst_fingertip_mm <= FINGERTIP_TOLERANCE_MM, result.fingertip_error_mm
    assert result.worst_travel <= TRAVEL_TOLERANCE, result.travel_error
    # at the fullest sample the manifest's own prediction is the reference
    q, tip, travel = ms.fabgen_statics(manifest, levels(manifest)[-1:])
    assert np.allclose(q[0], manifest.prediction.joint_angles_rad[-1], atol=1e-9)
    assert np.allclose(tip[0], manifest.prediction.fingertip_mm[-1], atol=1e-9)
    assert math.isclose(travel[0], manifest.tendon.travel_mm, rel_tol=1e-9)


def test_the_hand_file_agrees_for_each_finger_where_it_is_mounted(tmp_path, design_copy):
    second = """
  - name: thumb
    modules: 7
    mount: {pos_mm: [-20, 15, 40], rpy_deg: [10, -30, 75]}
    actuation: {scale: fit-material}
    target:
      fingertip_trajectory: first-synergy-fingertip.csv
"""
    path = design_copy(SIXTH, {"      joint_trajectory: first-synergy.csv\n":
                               "      joint_trajectory: first-synergy.csv\n" + second})
    result = build(path, tmp_path / "out", report=False)
    manifests = [read_manifest((result.out_dir / f / "manifest.json").read_bytes(), f)
                 for f in ("sixth", "thumb")]
    model, data = ms.load(result.out_dir / "soft-sixthfinger.xml")
    mujoco.mj_forward(model, data)
    thumb = data.body("thumb/link-00-base")
    assert np.allclose(thumb.xpos, [-0.020, 0.015, 0.040])
    assert np.allclose(thumb.xmat.reshape(3, 3), _rpy_matrix(10, -30, 75), atol=1e-12)
    for manifest in manifests:
        result_ = ms.agreement(model, data, manifest, levels(manifest))
        assert result_.contacts == 0
        assert result_.worst_joint_rad <= JOINT_TOLERANCE_RAD
        assert result_.worst_fingertip_mm <= FINGERTIP_TOLERANCE_MM
        assert result_.worst_travel <= TRAVEL_TOLERANCE


def _rpy_matrix(roll, pitch, yaw):
    """Rotation of fixed-axis roll, pitch, yaw, from scipy (an independent implementation)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", [roll, pitch, yaw], degrees=True).as_matrix()


def test_errors_shrink_with_more_hinges_and_one_hinge_is_no_model(built):
    folder, (manifest,) = built["soft-sixthfinger"]
    worst = {}
    for n in (1, 2, 4, 8):
        path = folder / "sixth" / f"hinges-{n}.xml"
        path.write_bytes(finger_mjcf(manifest, SimulationSpec(hinges_per_flexure=n), MountSpec()))
        model, data = ms.load(path)
        worst[n] = ms.agreement(model, data, manifest, levels(manifest)).worst_joint_rad
    assert worst[1] > 0.1 > worst[2] > worst[4] > worst[8]
    assert worst[4] / worst[8] > 3  # second order: about 4 per halving


def test_pulled_from_rest_it_settles_where_the_forces_balance(built):
    folder, (manifest,) = built["soft-sixthfinger"]
    model, data = ms.load(folder / "sixth" / "sixth.xml")
    ms.set_pull(model, data, "sixth", levels(manifest)[-1])
    balanced = ms.equilibrium(model, data).qpos
    stepped = mujoco.MjData(model)
    ms.set_pull(model, stepped, "sixth", levels(manifest)[-1])
    took = ms.settle(model, stepped, speed=1e-6, max_time_s=15.0)
    assert took < 15.0 and np.max(np.abs(stepped.qvel)) < 1e-6
    assert np.max(np.abs(stepped.qpos - balanced)) < 1e-5
    # the coupled hinges of a flexure turn together
    for addresses in ms.flexure_hinges(model, "sixth").values():
        assert np.ptp(stepped.qpos[addresses]) < 1e-4


def test_links_sit_where_the_manifest_says_and_weigh_what_they_print(built):
    folder, (manifest,) = built["second-synergy"]
    model, data = ms.load(folder / "sixth" / "sixth.xml")
    mujoco.mj_forward(model, data)
    x0 = -manifest.link_parts[0].shape.length_mm
    for i, part in enumerate(manifest.link_parts):
        geom = data.geom(f"sixth/{part.stem}/visual")
        mesh = model.mesh(f"sixth/{part.stem}")
        verts = model.mesh_vert[mesh.vertadr[0]: mesh.vertadr[0] + mesh.vertnum[0]]
        world = (verts @ geom.xmat.reshape(3, 3).T + geom.xpos) * 1000.0
        s = part.shape
        assert np.allclose(world.min(axis=0), [x0, -s.height_mm / 2, -s.width_mm / 2], atol=1e-4)
        assert np.allclose(world.max(axis=0), [x0 + s.length_mm, s.height_mm / 2, s.width_mm / 2],
                           atol=1e-4)
        x0 += s.length_mm + (manifest.flexure_parts[i].shape.length_mm if i < manifest.modules else 0)
    # the printed parts' masses (manifest loads), below the solid mesh's (sparse infill)
    assert math.isclose(float(np.sum(model.body_mass)), manifest.loads.total_mass_g / 1000, rel_tol=1e-9)
    abs_kg = sum(p.volume_mm3 for p in manifest.link_parts) * 1e-9 * DENSITY_KG_M3["abs"]
    tpu_kg = sum(p.volume_mm3 for p in manifest.flexure_parts) * 1e-9 * DENSITY_KG_M3["tpu"]
    assert 0.5 * (abs_kg + tpu_kg) < float(np.sum(model.body_mass)) < abs_kg + tpu_kg
    for i, part in enumerate(manifest.link_parts[1:], start=1):  # each link's centre of mass
        body = model.body(f"sixth/{part.stem}")
        if i < manifest.modules:  # with the first half segment of the next flexure
            continue
        assert np.allclose(body.ipos * 1000, manifest.loads.bodies.link_com_mm[i], atol=1e-9)


def test_with_gravity_on_mujoco_finds_fabgens_equilibria_of_the_weighted_finger(tmp_path, design_copy):
    """Held with its bending plane vertical at 9.81 m/s² (the tendon, pulled from rest, lifts the
    finger that hangs down): every joint within 0.01 rad of the coupled statics."""
    path = design_copy(SIXTH, {"fingers:\n": "loads: {gravity: {direction: -y}}\n"
                               "fingers:\n",
                               "actuation: {max_force_n: 1.5, scale: fit-material}":
                               "actuation: {scale: fit-material}"})
    folder = build(path, tmp_path / "out", report=False).out_dir / "sixth"
    manifest = read_manifest((folder / "manifest.json").read_bytes(), "manifest.json")
    model, data = ms.load(folder / "sixth.xml")
    assert np.allclose(model.opt.gravity, [0, -9.81, 0])
    forces = manifest.prediction.force_n[-1] * np.arange(0, 4) / 5
    result = ms.agreement(model, data, manifest, forces)
    q, _, _ = ms.fabgen_statics(manifest, forces)
    assert q[0, 0] < -0.2 and q[-1, 0] > 0.2  # it hangs, then the tendon lifts it past straight
    assert result.contacts == 0 and result.residual < 1e-10
    assert result.worst_joint_rad <= 0.01, result.joint_error_rad


def test_the_tendon_runs_on_each_joints_side_through_every_route_point(built):
    folder, (manifest,) = built["switched"]
    model, data = ms.load(folder / manifest.finger / f"{manifest.finger}.xml")
    mujoco.mj_forward(model, data)
    # at rest the inset face sites lie on the tendon's straight runs: the length is the channels' and gaps'
    length = data.tendon(f"{manifest.finger}/tendon").length[0] * 1000.0
    assert math.isclose(length, manifest.tendon.rest_length_mm, rel_tol=1e-9)
    sides = [int(s) for s in manifest.sides]
    for i, part in enumerate(manifest.link_parts):
        ys = [data.site(f"{manifest.finger}/{part.stem}/tendon-{k}").xpos[1]
              for k in range(len(part.tendon_route_mm))]
        entry, exit_ = sides[max(i - 1, 0)], sides[min(i, len(sides) - 1)]
        assert np.sign(ys[0]) == entry and np.sign(ys[-1]) == exit_
        # a site on every point of the route (a crossing channel's S, the tip's jog to its counterbore),
        # the faces' at the tendon's offset h
        assert np.allclose(ys, np.array(part.tendon_route_mm)[:, 1] / 1000.0)
        assert abs(ys[0]) == pytest.approx(part.shape.tendon_offset_mm / 1000.0)
        if part.role != "tip":
            assert abs(ys[-1]) == pytest.approx(part.shape.tendon_offset_mm / 1000.0)


def test_the_polygon_error_the_site_inset_cancels():
    """N hinges at equal segments' midpoints: the chord shortens l q²/(12 N²) more than eq. (10)."""
    from fabgen.mechanics.tendon import delta_length_mm

    def shortening(q, n, l, h, inset):
        point, heading, seg = np.array([seg_half := l / (2 * n), 0.0]), 0.0, l / n
        for m in range(n):
            heading += q / n
            point = point + (seg if m < n - 1 else seg_half) * np.array([math.cos(heading),
                                                                         math.sin(heading)])
        normal = np.array([-math.sin(heading), math.cos(heading)])
        tangent = np.array([math.cos(heading), math.sin(heading)])
        length = np.linalg.norm(point + h * normal - inset * tangent - np.array([inset, h]))
        return l - 2 * inset - length

    l, h = 13.0, 6.0
    for n in (2, 4, 8):
        for q in (0.01, 0.02):
            extra = shortening(q, n, l, h, 0.0) - delta_length_mm(q, l, h)
            assert math.isclose(extra, l * q * q / (12 * n * n), rel_tol=1e-3)
        plain = abs(shortening(0.8, n, l, h, 0.0) - delta_length_mm(0.8, l, h))
        inset = abs(shortening(0.8, n, l, h, site_inset_mm(l, n)) - delta_length_mm(0.8, l, h))
        assert inset < plain / 8


def test_every_file_loads_in_mujoco_unedited_and_names_every_part(built):
    for folder, manifests in built.values():
        hand, _ = ms.load(folder / f"{folder.name}.xml")
        for manifest in manifests:
            model, _ = ms.load(folder / manifest.finger / f"{manifest.finger}.xml")
            for m in (model, hand):
                names = {m.mesh(i).name for i in range(m.nmesh)}
                assert {f"{manifest.finger}/{p.stem}" for p in manifest.link_parts} <= names
            assert model.nu == 1 and model.ntendon == 1
            assert model.njnt == manifest.modules * 8 and model.neq == manifest.modules * 7
            k = [j.stiffness_quantised_nmm_per_rad * 8 / 1000 for j in manifest.joints]
            assert np.allclose(model.jnt_stiffness, np.repeat(k, 8), rtol=1e-11)
            assert np.all(model.qpos_spring == 0) and np.all(model.opt.gravity == 0)


def test_gravity_and_hinges_come_from_the_design(tmp_path, design_copy):
    path = design_copy(SIXTH, {"fingers:\n": "simulation: {hinges_per_flexure: 3}\n"
                                             "loads: {gravity: {direction: +z}}\nfingers:\n",
                               "    modules: 7\n": "    modules: 7\n    mount: {rpy_deg: [90, 0, 0]}\n"})
    result = build(path, tmp_path / "out", report=False)
    finger, _ = ms.load(result.out_dir / "sixth" / "sixth.xml")
    hand, _ = ms.load(result.out_dir / "soft-sixthfinger.xml")
    assert finger.njnt == 21 and hand.njnt == 21
    assert np.allclose(finger.opt.gravity, [0, 0, 9.81])  # the finger's own file: its base frame
    assert np.allclose(hand.opt.gravity, [0, -9.81, 0])  # the hand's: turned by the mount's roll


def test_builds_write_the_same_xml_bytes_and_never_import_mujoco(tmp_path):
    script = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); from fabgen.pipeline import build; "
              f"build({str(SIXTH)!r}, sys.argv[1], report=False); "
              "print('mujoco' in sys.modules)")
    runs = [subprocess.run([sys.executable, "-c", script, str(tmp_path / name)], capture_output=True,
                           text=True, check=True) for name in ("a", "b")]
    assert [r.stdout.strip() for r in runs] == ["False", "False"]
    for relative in ("soft-sixthfinger/soft-sixthfinger.xml", "soft-sixthfinger/sixth/sixth.xml"):
        assert (tmp_path / "a" / relative).read_bytes() == (tmp_path / "b" / relative).read_bytes()


def test_validate_catches_an_edited_mujoco_file(tmp_path):
    out = build(SIXTH, tmp_path, report=False).out_dir
    path = out / "sixth" / "sixth.xml"
    text = path.read_text()
    path.write_text(text.replace('stiffness="', 'stiffness="1', 1))
    (out / "soft-sixthfinger.xml").write_text(
        (out / "soft-sixthfinger.xml").read_text().replace("sixth/parts/link-03", "sixth/parts/link-3"))
    failed = {(r.item, r.check) for r in validate(out).failures}
    assert failed == {("sixth.xml", "simulation.springs"), ("soft-sixthfinger.xml", "simulation.hand")}
    path.unlink()
    assert ("sixth.xml", "simulation.file") in {(r.item, r.check) for r in validate(out).failures}


@pytest.mark.parametrize("text, modules, message", [
    ("simulation: {hinges_per_flexure: 0}\n", 7,
     "simulation.hinges_per_flexure: must be from 1 to 64 hinges, got 0"),
    ("simulation: {gravity_m_per_s2: [0, -9.81, 0]}\n", 7,
     "simulation.gravity_m_per_s2: moved to loads.gravity (a direction in the finger's base frame "
     "and a magnitude, e.g. loads: {gravity: {direction: -y}}), which the statics and the MuJoCo "
     "files share"),
    ("simulation: {gravity: [0, 0, -9.81]}\n", 7,
     "simulation.gravity: unknown field; expected one of hinges_per_flexure"),
    ("simulation: {hinges_per_flexure: 64}\n", 7, None),  # 1 + 7 x 65 = 456 nested bodies
    ("simulation: {hinges_per_flexure: 64}\n", 8,
     "simulation.hinges_per_flexure: sixth has 8 modules: with 64 hinges per flexure its MuJoCo "
     "file nests 521 bodies, more than the 490 MuJoCo's XML reader takes"),
])
def test_bad_simulation_fields_end_in_one_line(design_copy, text, modules, message):
    from fabgen.design import load_design

    path = design_copy(SIXTH, {"fingers:\n": text + "fingers:\n", "modules: 7": f"modules: {modules}"})
    if modules == 8:  # eight joints: the first synergy with joint 7 repeated
        csv = path.parent / "first-synergy.csv"
        rows = [line.split(",") for line in csv.read_text().splitlines() if not line.startswith("#")]
        csv.write_text("\n".join(",".join(r + [r[-1] if i else "q8"]) for i, r in enumerate(rows)))
    if message is None:
        assert load_design(path).simulation.hinges_per_flexure == 64
        return
    with pytest.raises(DesignError) as error:
        load_design(path)
    assert str(error.value) == message


def test_a_bad_mount_names_its_field(design_copy):
    from fabgen.design import load_design

    path = design_copy(SIXTH, {"    modules: 7\n": "    modules: 7\n    mount: {rpy_deg: [0, 400, 0]}\n"})
    with pytest.raises(DesignError, match=r"^fingers\[0\]\.mount\.rpy_deg\[1\]: must be from -360 to "
                                          r"360 deg, got 400$"):
        load_design(path)


def test_fingers_without_a_mount_stand_side_by_side():
    from fabgen.design import mount_of

    class Finger:
        def __init__(self, width):
            self.mount, self.base_link = None, type("L", (), {"width_mm": width})()
            self.modules = ()

    fingers = [Finger(25.0), Finger(21.0), Finger(25.0)]
    assert [mount_of(fingers, i).pos_mm for i in range(3)] == [(0, 0, 0), (0, 0, 28.0), (0, 0, 56.0)]


def test_the_hand_mjcf_of_one_finger_is_the_finger_file_but_for_paths(built):
    folder, (manifest,) = built["soft-sixthfinger"]
    spec, mount = SimulationSpec(), MountSpec()
    finger = finger_mjcf(manifest, spec, mount).decode()
    hand = hand_mjcf("soft-sixthfinger", [manifest], spec, [mount]).decode()
    assert hand.replace('file="sixth/parts/', 'file="parts/').splitlines()[4:] == finger.splitlines()[4:]


def test_a_linear_tendon_design_is_simulated_with_the_real_tendon(tmp_path, design_copy):
    path = design_copy(SIXTH, {"tendon_model: exact": "tendon_model: linear"})
    folder = build(path, tmp_path / "out", report=False).out_dir / "sixth"
    manifest = read_manifest((folder / "manifest.json").read_bytes(), "sixth")
    model, data = ms.load(folder / "sixth.xml")
    result = ms.agreement(model, data, manifest, levels(manifest))  # against eq. (10)
    assert result.worst_joint_rad <= JOINT_TOLERANCE_RAD
    assert result.worst_fingertip_mm <= FINGERTIP_TOLERANCE_MM
    # eq. (12)'s prediction in the manifest is another finger: T = h, not h cos(q/2) + l g'(q)
    q_exact = ms.fabgen_statics(manifest, levels(manifest)[-1:])[0][0]
    assert np.max(np.abs(q_exact - manifest.prediction.joint_angles_rad[-1])) > 0.02


def test_a_long_finger_gets_as_many_hinges_as_mujoco_can_nest(tmp_path):
    from fabgen.design import hinges_for
    from fabgen.design.simulation import MAX_BODY_DEPTH

    assert [hinges_for(n, SimulationSpec()) for n in (7, 54, 55, 60, 100)] == [8, 8, 7, 7, 3]
    assert hinges_for(100, SimulationSpec(hinges_per_flexure=2)) == 2
    n = 60
    q = np.outer(np.linspace(0, 1, 11), np.full(n, 1.2 / n))
    (tmp_path / "q.csv").write_text("".join(",".join(f"{v:.9g}" for v in (f, *row)) + "\n"
                                            for f, row in zip(np.linspace(0, 1, 11), q)))
    (tmp_path / "long.yaml").write_text(f"fabgen: 1\nname: long\nfingers:\n  - {{name: snake, "
                                        f"modules: {n}, target: {{joint_trajectory: q.csv}}}}\n")
    folder = build(tmp_path / "long.yaml", tmp_path / "out", report=False).out_dir
    model, _ = ms.load(folder / "snake" / "snake.xml")
    hand, _ = ms.load(folder / "long.xml")
    assert model.njnt == hand.njnt == n * 7 and 1 + n * 8 <= MAX_BODY_DEPTH
    assert model.nbody == 1 + 1 + n * 8  # the world, the base, and per module 7 hinges and a link


def test_the_example_pulls_a_finger_and_plots_it_over_the_prediction(built, tmp_path):
    folder, (manifest,) = built["second-synergy"]
    png = tmp_path / "tip.png"
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "pull_tendon.py"),
                           str(folder / "sixth" / "sixth.xml"), str(png), "--ramp", "0.5"],
                          capture_output=True, text=True, env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert done.returncode == 0, done.stderr
    gap = float(done.stdout.split("within ")[1].split(" mm")[0])
    assert gap <= FINGERTIP_TOLERANCE_MM
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

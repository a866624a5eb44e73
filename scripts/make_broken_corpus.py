"""Write tests/data/broken/: deliberately broken edits of a good build (run from the repo root).

    python scripts/make_broken_corpus.py

Each case is a folder holding only the files it changes, relative to the
template's output folder ``out/soft-sixthfinger/``, and ``expect.json``: which
check must fail on which item, and a fragment of its message. The test suite
overlays a case on a fresh build of the template and runs ``fabgen validate``;
it also checks that this script still produces exactly the committed corpus.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
import zipfile
from types import SimpleNamespace
from dataclasses import replace
from pathlib import Path

import numpy as np
from manifold3d import Manifold

from fabgen.export.jsondoc import export_json
from fabgen.export.stl import export_stl, read_stl
from fabgen.geometry.measure import to_manifold
from fabgen.manifest import frozen, manifest_json, read_manifest
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
TEMPLATE = ROOT / "templates" / "soft-sixthfinger.yaml"
CORPUS = ROOT / "tests" / "data" / "broken"
PARTS = "sixth/parts"
MANIFEST = "sixth/manifest.json"


def _manifest(files):
    return read_manifest(files[MANIFEST], MANIFEST)


def _transform(files, name) -> np.ndarray:
    part = next(p for p in _manifest(files).parts if p.stem == name)
    return np.array(part.print_transform)


def _stl(files, name):
    """A part's mesh in its local frame (the STL holds it in print orientation)."""
    vertices, faces = read_stl(files[f"{PARTS}/{name}.stl"])
    t = _transform(files, name)
    return (vertices - t[:3, 3]) @ t[:3, :3], faces


def _put(files, name, vertices, faces):
    mesh = SimpleNamespace(name=name, vertices_mm=vertices, faces=faces)
    return {f"{PARTS}/{name}.stl": export_stl(mesh, _transform(files, name), header=f"broken {name}")}


def hole(files):
    v, f = _stl(files, "flexure-03")
    return _put(files, "flexure-03", v, f[1:])


def flipped_face(files):
    v, f = _stl(files, "link-02-straight")
    f = f.copy()
    f[0] = f[0, ::-1]
    return _put(files, "link-02-straight", v, f)


def overlapping_bodies(files):
    v, f = _stl(files, "flexure-04")
    shifted = v + np.array([5.0, 0.0, 0.0])
    return _put(files, "flexure-04", np.vstack([v, shifted]), np.vstack([f, f + len(v)]))


def thin_channel_wall(files):
    v, f = _stl(files, "link-03-straight")
    v = v.copy()
    v[np.isclose(v[:, 1], 8.0), 1] = 7.2  # the top face comes down: 0.55 mm over the channel
    return _put(files, "link-03-straight", v, f)


def flexure_too_wide(files):
    v, f = _stl(files, "flexure-05")
    return _put(files, "flexure-05", v * np.array([1.0, 1.0, 1.05]), f)


def blocked_channel(files):
    v, f = _stl(files, "link-04-straight")
    plug = Manifold.cylinder(2.0, 0.7, circular_segments=16).rotate((0, 90, 0)).translate((6.0, 6.0, 0.0))
    mesh = (to_manifold(v, f) + plug).to_mesh()
    return _put(files, "link-04-straight", np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts))


def colliding_links(files):
    """The manifest predicts joint 3 bending to 2 rad at full force, past where its links touch."""
    manifest = _manifest(files)
    q = np.array(manifest.prediction.joint_angles_rad)
    q[:, 2] *= 2.0 / q[-1, 2]
    prediction = replace(manifest.prediction, joint_angles_rad=frozen(q))
    return {MANIFEST: export_json(manifest_json(replace(manifest, prediction=prediction)))}


def _edit_3mf(files, plate: str, entry: str, after: tuple[str, ...], key: str, value: str):
    """``plate`` with ``entry``'s first ``key`` value after the texts ``after`` (in turn) set to ``value``."""
    source = zipfile.ZipFile(io.BytesIO(files[f"sixth/{plate}"]))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == entry:
                text = data.decode()
                start = 0
                for anchor in after:
                    start = text.index(anchor, start)
                at = text.index(f'key="{key}" value="', start) + len(f'key="{key}" value="')
                end = text.index('"', at)
                data = (text[:at] + value + text[end:]).encode()
            target.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    return {f"sixth/{plate}": buffer.getvalue()}


def wrong_3mf_infill(files):
    """PrusaSlicer's per-object infill of flexure-03 no longer says what the manifest says."""
    return _edit_3mf(files, "sixth-tpu.3mf", "Metadata/Slic3r_PE_model.config", ('value="flexure-03"',),
                     "fill_density", "40%")


def soft_tab(files):
    """flexure-05's distal tab modifier prints at 20 %, not solid."""
    return _edit_3mf(files, "sixth-tpu.3mf", "Metadata/Slic3r_PE_model.config",
                     ('value="flexure-05"', 'value="tab-distal"'), "fill_density", "20%")


def three_orca_walls(files):
    """In the Orca/Cura file, flexure-02 gets three walls: its stiffness no longer follows its infill."""
    return _edit_3mf(files, "sixth-tpu-orca.3mf", "Metadata/model_settings.config", ('value="flexure-02"',),
                     "wall_loops", "3")


def tpu_on_the_abs_extruder(files):
    """On the multi-material plate, flexure-04 prints with the ABS extruder."""
    return _edit_3mf(files, "sixth-multi.3mf", "Metadata/Slic3r_PE_model.config", ('value="flexure-04"',),
                     "extruder", "1")


CASES = {
    "hole": (hole, [("flexure-03", "mesh.closed")], "open edges"),
    "flipped-face": (flipped_face, [("link-02-straight", "mesh.oriented")], "traversed twice"),
    "overlapping-bodies": (overlapping_bodies, [("flexure-04", "mesh.bodies"),
                                                ("flexure-04", "mesh.self_intersection")], "overlap"),
    "thin-channel-wall": (thin_channel_wall, [("link-03-straight", "wall.channel")], "0.550"),
    "flexure-does-not-fit": (flexure_too_wide, [("joint-05", "fit.pocket")], "clearance"),
    "blocked-channel": (blocked_channel, [("link-04-straight", "tendon.path")], "cuts"),
    "colliding-links": (colliding_links, [("joint-03", "motion.collision")], "at 2.000 rad"),
    "wrong-3mf-infill": (wrong_3mf_infill, [("sixth-tpu.3mf", "plate.infill")],
                         "flexure-03 prusaslicer '40%'"),
    "soft-tab": (soft_tab, [("sixth-tpu.3mf", "plate.tabs")], "flexure-05 tab-distal prusaslicer infill '20%'"),
    "three-orca-walls": (three_orca_walls, [("sixth-tpu-orca.3mf", "plate.settings")],
                         "flexure-02 orcaslicer wall_loops = '3', not '1'"),
    "tpu-on-the-abs-extruder": (tpu_on_the_abs_extruder, [("sixth-multi.3mf", "plate.settings")],
                                "flexure-04 prusaslicer extruder = '1', not '2'"),
}


def good_build() -> dict[str, bytes]:
    with tempfile.TemporaryDirectory() as out:
        result = build(TEMPLATE, out)
        return {p.relative_to(result.out_dir).as_posix(): p.read_bytes() for p in result.files}


def corpus(files: dict[str, bytes]) -> dict[str, bytes]:
    """Every file of the corpus by its path below tests/data/broken/."""
    out = {}
    for case, (edit, fails, fragment) in CASES.items():
        for name, data in edit(files).items():
            out[f"{case}/{name}"] = data
        expect = {"fails": [list(f) for f in fails], "message": fragment}
        out[f"{case}/expect.json"] = (json.dumps(expect, indent=2) + "\n").encode()
    return out


def main() -> None:
    shutil.rmtree(CORPUS, ignore_errors=True)
    for name, data in corpus(good_build()).items():
        path = CORPUS / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


if __name__ == "__main__":
    main()

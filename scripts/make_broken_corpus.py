"""Write tests/data/broken/: deliberately broken edits of a good build (run from the repo root).

    python scripts/make_broken_corpus.py

Each case is a folder holding only the files it changes, relative to a
template's output folder (``out/soft-sixthfinger/``; ``out/second-synergy/``
for the cases on its crossing link), and ``expect.json``: the template, which
check must fail on which item, and a fragment of its message. The test suite
overlays a case on a fresh build of its template and runs ``fabgen validate``;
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
from fabgen.geometry import build_flexure, build_link
from fabgen.geometry.measure import to_manifold
from fabgen.manifest import frozen, manifest_json, read_manifest
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
TEMPLATE = ROOT / "templates" / "soft-sixthfinger.yaml"
TEMPLATES = {"soft-sixthfinger": TEMPLATE, "second-synergy": ROOT / "templates" / "second-synergy.yaml"}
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


def _shape(files, name):
    return next(p for p in _manifest(files).parts if p.stem == name).shape


def misaligned_pin_hole(files):
    """flexure-03's pin holes sit 0.5 mm nearer its free length than the links' (its walls still hold)."""
    shape = _shape(files, "flexure-03")
    moved = replace(shape, pins=replace(shape.pins, inset_mm=shape.pins.inset_mm - 0.5))
    part = build_flexure(moved, "flexure-03")
    return _put(files, "flexure-03", part.vertices_mm, part.faces)


def blocked_curved_channel(files):
    """A 0.5 mm bead in the middle of the crossing link's S-shaped channel."""
    v, f = _stl(files, "link-01-crossing")
    shape = _shape(files, "link-01-crossing")
    bead = Manifold.sphere(0.5, 16).translate((shape.length_mm / 2, 0.3, 0.0))
    mesh = (to_manifold(v, f) + bead).to_mesh()
    return _put(files, "link-01-crossing", np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts))


def missing_label(files):
    """link-04-straight printed without its label (the manifest still says it carries one)."""
    part = build_link(replace(_shape(files, "link-04-straight"), label=None), "link-04-straight")
    return _put(files, "link-04-straight", part.vertices_mm, part.faces)


def colliding_links(files):
    """The manifest predicts joint 3 bending to 2 rad at full force, past where its links touch."""
    manifest = _manifest(files)
    q = np.array(manifest.prediction.joint_angles_rad)
    q[:, 2] *= 2.0 / q[-1, 2]
    prediction = replace(manifest.prediction, joint_angles_rad=frozen(q))
    return {MANIFEST: export_json(manifest_json(replace(manifest, prediction=prediction)))}


def wrong_3mf_infill(files):
    """PrusaSlicer's per-object infill of flexure-03 no longer says what the manifest says."""
    source = zipfile.ZipFile(io.BytesIO(files["sixth/sixth-tpu.3mf"]))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "Metadata/Slic3r_PE_model.config":
                text = data.decode()
                start = text.index('value="flexure-03"')
                at = text.index('key="fill_density" value="', start) + len('key="fill_density" value="')
                end = text.index('"', at)
                data = (text[:at] + "40%" + text[end:]).encode()
            target.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    return {"sixth/sixth-tpu.3mf": buffer.getvalue()}


CASES = {  # case: (edit, template, failing (item, check), a fragment of their messages)
    "hole": (hole, [("flexure-03", "mesh.closed")], "open edges"),
    "flipped-face": (flipped_face, [("link-02-straight", "mesh.oriented")], "traversed twice"),
    "overlapping-bodies": (overlapping_bodies, [("flexure-04", "mesh.bodies"),
                                                ("flexure-04", "mesh.self_intersection")], "overlap"),
    "thin-channel-wall": (thin_channel_wall, [("link-03-straight", "wall.channel")], "0.550"),
    "flexure-does-not-fit": (flexure_too_wide, [("joint-05", "fit.pocket")], "clearance"),
    "blocked-channel": (blocked_channel, [("link-04-straight", "tendon.path")], "0.000 mm clear"),
    "colliding-links": (colliding_links, [("joint-03", "motion.collision")], "at 2.000 rad"),
    "wrong-3mf-infill": (wrong_3mf_infill, [("sixth-tpu.3mf", "plate.infill")],
                         "flexure-03 prusaslicer '40%'"),
    "misaligned-pin-hole": (misaligned_pin_hole, [("joint-03", "fit.pin")], "holes 0.500 mm apart"),
    "blocked-curved-channel": (blocked_curved_channel, [("link-01-crossing", "tendon.path")], "mm clear"),
    "missing-label": (missing_label, [("link-04-straight", "label.deboss")], "differs from the label's outline"),
}
#: the template each case edits (soft-sixthfinger when not named)
CASE_TEMPLATE = {"blocked-curved-channel": "second-synergy"}


def good_build(template: str = "soft-sixthfinger") -> dict[str, bytes]:
    with tempfile.TemporaryDirectory() as out:
        result = build(TEMPLATES[template], out)
        return {p.relative_to(result.out_dir).as_posix(): p.read_bytes() for p in result.files}


def corpus(builds: dict[str, dict[str, bytes]]) -> dict[str, bytes]:
    """Every file of the corpus by its path below tests/data/broken/ (``builds``: files by template)."""
    out = {}
    for case, (edit, fails, fragment) in CASES.items():
        template = CASE_TEMPLATE.get(case, "soft-sixthfinger")
        for name, data in edit(builds[template]).items():
            out[f"{case}/{name}"] = data
        expect = {"template": template, "fails": [list(f) for f in fails], "message": fragment}
        out[f"{case}/expect.json"] = (json.dumps(expect, indent=2) + "\n").encode()
    return out


def main() -> None:
    shutil.rmtree(CORPUS, ignore_errors=True)
    builds = {name: good_build(name) for name in TEMPLATES}
    for name, data in corpus(builds).items():
        path = CORPUS / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


if __name__ == "__main__":
    main()

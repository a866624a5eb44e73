"""Write tests/data/broken/: deliberately broken edits of a good build (run from the repo root).

    python scripts/make_broken_corpus.py

Each case is a folder holding only the files it changes, relative to the
template's output folder ``out/soft-sixthfinger/``, and ``expect.json``: the
exit code of ``fabgen validate`` (1: checks fail, 2: the folder cannot be read),
which check must fail on which item, a fragment of its one line of message, the
files to remove from the build (``remove``) and the exit code with ``--strict``
when it differs. The test suite overlays a case on a fresh build of the template
and runs ``fabgen validate``; it also checks that this script still produces
exactly the committed corpus.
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


def _document(files) -> dict:
    return json.loads(files[MANIFEST])


def _edited(files, edit) -> dict[str, bytes]:
    """The manifest after ``edit(document)``, written as fabgen writes JSON."""
    document = _document(files)
    edit(document)
    return {MANIFEST: export_json(document)}


def _row(files, stem: str) -> int:
    return next(i for i, p in enumerate(_document(files)["parts"]) if p["file"] == f"parts/{stem}.stl")


def part_without_file(files):
    return _edited(files, lambda d: d["parts"][3].pop("file"))


def part_without_bounds(files):
    return _edited(files, lambda d: d["parts"][3].pop("bounds_mm"))


def infill_not_a_number(files):
    def edit(d):
        d["parts"][_row(files, "flexure-02")]["infill_pct"] = "forty"
    return _edited(files, edit)


def bad_print_transform(files):
    def edit(d):
        d["parts"][2]["print_transform"] = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    return _edited(files, edit)


def missing_part(stem: str):
    """A part gone from the manifest, and its file from the disk (``remove`` in expect.json)."""
    def edit(files):
        def drop(d):
            d["parts"].pop(_row(files, stem))
        return _edited(files, drop)
    return edit


def path_out_of_the_folder(files):
    def edit(d):
        d["parts"][0]["file"] = "../../../../etc/passwd"
    return _edited(files, edit)


def _rezipped(data: bytes, change) -> bytes:
    """A 3MF with ``change(name, bytes)`` applied to each entry, entries and their order kept."""
    source = zipfile.ZipFile(io.BytesIO(data))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as target:
        for info in source.infolist():
            target.writestr(info, change(info.filename, source.read(info)), compress_type=zipfile.ZIP_DEFLATED)
    return buffer.getvalue()


def _model_edit(files, old: bytes, new: bytes) -> dict[str, bytes]:
    def change(name, data):
        if name == "3D/3dmodel.model":
            assert old in data, old
            return data.replace(old, new, 1)
        return data
    return {"sixth/sixth-tpu.3mf": _rezipped(files["sixth/sixth-tpu.3mf"], change)}


def object_without_id(files):
    return _model_edit(files, b'<object id="2" ', b"<object ")


def bad_coordinate(files):
    model = zipfile.ZipFile(io.BytesIO(files["sixth/sixth-tpu.3mf"])).read("3D/3dmodel.model")
    at = model.index(b'<vertex x="') + len(b'<vertex x="')
    old = model[at - len(b'<vertex x="'):model.index(b'"', at) + 1]
    return _model_edit(files, old, b'<vertex x="1.2.3"')


def corrupt_deflate(files):
    """The model entry's deflate stream damaged in its middle (its header and sizes intact)."""
    data = bytearray(files["sixth/sixth-tpu.3mf"])
    info = zipfile.ZipFile(io.BytesIO(bytes(data))).getinfo("3D/3dmodel.model")
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    for offset in range(start + 20, start + 60):
        data[offset] ^= 0xA5
    return {"sixth/sixth-tpu.3mf": bytes(data)}


def ascii_stl(files):
    """A part written as ASCII STL by another tool: read as it is, every check passes."""
    vertices, faces = read_stl(files[f"{PARTS}/link-02-straight.stl"])
    lines = ["solid link-02-straight"]
    for a, b, c in faces:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {' '.join(f'{x:.9e}' for x in vertices[v])}" for v in (a, b, c)]
        lines += ["    endloop", "  endfacet"]
    lines.append("endsolid link-02-straight")
    return {f"{PARTS}/link-02-straight.stl": ("\n".join(lines) + "\n").encode()}


def not_an_stl(files):
    return {f"{PARTS}/flexure-02.stl": b"<html>not a mesh</html>\n" * 10}


def unlisted_part(files):
    return {f"{PARTS}/link-99-evil.stl": files[f"{PARTS}/link-03-straight.stl"]}


#: case -> (edit, {"exit": code, "fails": [(item, check)], "message": fragment, "remove": [...],
#: "strict_exit": code with --strict}); exit 1 is a validate FAIL, 2 input it cannot read
CASES = {
    "hole": (hole, {"fails": [("flexure-03", "mesh.closed")], "message": "open edges"}),
    "flipped-face": (flipped_face, {"fails": [("link-02-straight", "mesh.oriented")],
                                    "message": "traversed twice"}),
    "overlapping-bodies": (overlapping_bodies, {"fails": [("flexure-04", "mesh.bodies"),
                                                          ("flexure-04", "mesh.self_intersection")],
                                                "message": "overlap"}),
    "thin-channel-wall": (thin_channel_wall, {"fails": [("link-03-straight", "wall.channel")],
                                              "message": "0.550"}),
    "flexure-does-not-fit": (flexure_too_wide, {"fails": [("joint-05", "fit.pocket")], "message": "clearance"}),
    "blocked-channel": (blocked_channel, {"fails": [("link-04-straight", "tendon.path")], "message": "cuts"}),
    "colliding-links": (colliding_links, {"fails": [("joint-03", "motion.collision")],
                                          "message": "at 2.000 rad"}),
    "wrong-3mf-infill": (wrong_3mf_infill, {"fails": [("sixth-tpu.3mf", "plate.infill")],
                                            "message": "flexure-03 prusaslicer '40%'"}),
    "soft-tab": (soft_tab, {"fails": [("sixth-tpu.3mf", "plate.tabs")],
                            "message": "flexure-05 tab-distal prusaslicer infill '20%'"}),
    "three-orca-walls": (three_orca_walls, {"fails": [("sixth-tpu-orca.3mf", "plate.settings")],
                                            "message": "flexure-02 orcaslicer wall_loops = '3', not '1'"}),
    "tpu-on-the-abs-extruder": (tpu_on_the_abs_extruder, {"fails": [("sixth-multi.3mf", "plate.settings")],
                                                          "message": "flexure-04 prusaslicer extruder = '1', not '2'"}),
    "manifest-part-without-file": (part_without_file, {
        "exit": 2, "message": "sixth/manifest.json: parts[3].file: missing"}),
    "manifest-part-without-bounds": (part_without_bounds, {
        "exit": 2, "message": "sixth/manifest.json: parts[3].bounds_mm: missing"}),
    "manifest-infill-not-a-number": (infill_not_a_number, {
        "exit": 2, "message": ".infill_pct: must be a number, got 'forty'"}),
    "manifest-bad-print-transform": (bad_print_transform, {
        "exit": 2, "message": "parts[2].print_transform: must be a list of 4 lists of 4 numbers, got a list of 3"}),
    "manifest-flexure-missing": (missing_part("flexure-03"), {
        "exit": 2, "remove": [f"{PARTS}/flexure-03.stl"],
        "message": "sixth/manifest.json: parts: must hold one flexure per module 1 to 7, got modules [1, 2, 4, 5, 6, 7]"}),
    "manifest-link-missing": (missing_part("link-04-straight"), {
        "exit": 2, "remove": [f"{PARTS}/link-04-straight.stl"],
        "message": "sixth/manifest.json: parts: must hold one link per module 0 to 7, got modules [0, 1, 2, 3, 5, 6, 7]"}),
    "manifest-path-out-of-the-folder": (path_out_of_the_folder, {
        "exit": 2, "message": "sixth/manifest.json: parts[0].file: '../../../../etc/passwd' is not a path inside "
                              "the finger's folder"}),
    "3mf-object-without-id": (object_without_id, {
        "fails": [("sixth-tpu.3mf", "plate.objects")], "message": "3D/3dmodel.model object #2: id missing"}),
    "3mf-bad-coordinate": (bad_coordinate, {
        "fails": [("sixth-tpu.3mf", "plate.objects")],
        "message": "3D/3dmodel.model object 1 vertex 0: x '1.2.3' is not a finite number"}),
    "3mf-corrupt-deflate": (corrupt_deflate, {
        "fails": [("sixth-tpu.3mf", "plate.objects")], "message": "zip entry 3D/3dmodel.model cannot be inflated"}),
    "stl-ascii": (ascii_stl, {"exit": 0, "fails": [], "message": "checks, 0 failed"}),
    "stl-not-an-stl": (not_an_stl, {
        "exit": 2, "message": "sixth/parts/flexure-02.stl: not a binary STL (543236212 facets need "
                              "27161810684 bytes, got 240) nor an ASCII one (no 'solid' at the start)"}),
    "unlisted-part": (unlisted_part, {
        "exit": 0, "strict_exit": 1, "fails": [], "message": "checks, 0 failed",
        "warning": "sixth/parts/link-99-evil.stl: its manifest does not list it"}),
}


def good_build() -> dict[str, bytes]:
    with tempfile.TemporaryDirectory() as out:
        result = build(TEMPLATE, out)
        return {p.relative_to(result.out_dir).as_posix(): p.read_bytes() for p in result.files}


def corpus(files: dict[str, bytes]) -> dict[str, bytes]:
    """Every file of the corpus by its path below tests/data/broken/."""
    out = {}
    for case, (edit, expect) in CASES.items():
        for name, data in edit(files).items():
            out[f"{case}/{name}"] = data
        expect = {"exit": 1, "fails": [], **expect}
        expect["fails"] = [list(f) for f in expect["fails"]]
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

"""Reading back fabgen's 3MF plates (for ``fabgen validate`` and the tests).

Both layouts of :mod:`fabgen.export.threemf` are read: an object's mesh is
its model part only (PrusaSlicer's ``ModelPart`` triangle range, or the
``normal_part`` component), and its modifiers are listed apart, with each
slicer's settings as written.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from fabgen.errors import ExportError
from fabgen.export.threemf import CORE_NS, MODEL_PATH, ORCA_MODEL_CONFIG_PATH, PRUSA_MODEL_CONFIG_PATH

_INFILL_KEYS = {"prusaslicer": "fill_density", "orcaslicer": "sparse_infill_density", "cura": "infill_sparse_density"}


@dataclass(frozen=True, eq=False)
class ThreeMFRegion:
    """A modifier of an object: its mesh (object frame) and each slicer's settings for it."""

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    settings: Mapping[str, Mapping[str, str]]


@dataclass(frozen=True, eq=False)
class ThreeMFObject:
    """One object of a 3MF plate as read back, with what each slicer would take as its infill."""

    object_id: int
    name: str
    vertices_mm: np.ndarray  # object (local) frame, the model part only
    faces: np.ndarray
    transform: np.ndarray  # 4 × 4 column-vector placement of its build item
    infill: Mapping[str, str | None]  # slicer -> the value as written, or None; only slicers the file is for
    settings: Mapping[str, Mapping[str, str]] = field(default_factory=dict)  # slicer -> object settings
    modifiers: tuple[ThreeMFRegion, ...] = ()


def _broken(reason: str) -> ExportError:
    return ExportError(f"not a readable 3MF package ({reason})")


def _number(text: str | None, where: str, name: str) -> float:
    """A finite number attribute, or ExportError naming the element and the attribute."""
    try:
        value = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        raise _broken(f"{where}: {name} " + ("missing" if text is None else
                                            f"{text[:40]!r} is not a finite number"))
    return value


def _integer(text: str | None, where: str, name: str) -> int:
    """A whole number attribute (an id, an index), or ExportError naming it."""
    try:
        return int(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _broken(f"{where}: {name} " + ("missing" if text is None else
                                            f"{text[:40]!r} is not a whole number")) from None


def _xml(texts: Mapping[str, bytes], path: str, ET):
    """One XML part of the package; a DOCTYPE (entities) is refused, as OPC forbids it."""
    data = texts[path]
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise _broken(f"{path} declares a DOCTYPE")
    try:
        return ET.fromstring(data)
    except (ET.ParseError, LookupError, ValueError) as error:  # LookupError: an unknown encoding
        raise _broken(f"{path}: {str(error)[:120]}") from None


def _model(texts: Mapping[str, bytes], ET):
    """The model's element tree, with its mesh blocks lifted out (:mod:`fabgen.export.threemf_mesh`).

    A model that does not parse is parsed again as it is, so the error names its own lines."""
    from fabgen.export.threemf_mesh import lift_meshes

    skeleton, lifted = lift_meshes(texts[MODEL_PATH])
    try:
        return _xml({MODEL_PATH: skeleton}, MODEL_PATH, ET), lifted
    except ExportError:
        return _xml(texts, MODEL_PATH, ET), []


def _parse_transform(text: str | None, where: str) -> np.ndarray:
    matrix = np.eye(4)
    if text:
        values = [_number(v, where, "transform") for v in text.split()]
        if len(values) != 12:
            raise _broken(f"{where}: transform has {len(values)} numbers, not 12")
        matrix[:3, :] = np.array(values, dtype=float).reshape(4, 3).T
    return matrix


def _mesh(element, core: str, where: str, lifted: list[np.ndarray] = ()) -> tuple[np.ndarray, np.ndarray]:
    """The vertices and triangles of a ``<mesh>`` (every ``<vertex>`` and ``<triangle>`` within
    ``element``, in document order): blocks lifted by :func:`~fabgen.export.threemf_mesh.lift_meshes`
    come converted already; the rest is converted here in one numpy call per run of elements, and
    only a run with a bad number is walked again, to name the element."""
    from fabgen.export.threemf_mesh import MARK

    chunks: dict[str, list] = {"vertex": [], "triangle": []}
    for node in element.iter():
        tag = node.tag[len(core):] if node.tag.startswith(core) else None
        if tag in ("vertex", "triangle"):
            run = chunks[tag]
            if not run or not isinstance(run[-1], list):
                run.append([])
            run[-1].append((node.get("x"), node.get("y"), node.get("z")) if tag == "vertex" else
                           (node.get("v1"), node.get("v2"), node.get("v3")))
        elif tag in ("vertices", "triangles") and node.get(MARK) is not None and lifted:
            chunks["vertex" if tag == "vertices" else "triangle"].append(lifted[int(node.get(MARK))])
    vertices = np.concatenate([np.empty((0, 3))] + [
        _vertices(c, where, sum(len(d) for d in chunks["vertex"][:i]))
        if isinstance(c, list) else c for i, c in enumerate(chunks["vertex"])])
    faces = np.concatenate([np.empty((0, 3), dtype=np.int64)] + [
        _triangles(c, where, sum(len(d) for d in chunks["triangle"][:i]))
        if isinstance(c, list) else c for i, c in enumerate(chunks["triangle"])])
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise _broken(f"{where}: a triangle refers to a vertex outside 0 to {len(vertices) - 1}")
    return vertices, faces


def _vertices(texts: list, where: str, first: int) -> np.ndarray:
    try:
        vertices = np.array(texts, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(vertices)):
            raise ValueError
        return vertices
    except (TypeError, ValueError):
        return np.array([[_number(text, f"{where} vertex {first + i}", a) for a, text in zip("xyz", row)]
                         for i, row in enumerate(texts)], dtype=float).reshape(-1, 3)


def _triangles(indices: list, where: str, first: int) -> np.ndarray:
    try:
        return np.array(indices, dtype=np.int64).reshape(-1, 3)
    except (TypeError, ValueError, OverflowError):
        for i, row in enumerate(indices):  # names the bad attribute; else a whole number too large
            for a, text in zip(("v1", "v2", "v3"), row):
                _integer(text, f"{where} triangle {first + i}", a)
        raise _broken(f"{where}: a triangle refers to a vertex index beyond 64 bits") from None


def _submesh(vertices: np.ndarray, faces: np.ndarray, first: int, last: int,
             where: str) -> tuple[np.ndarray, np.ndarray]:
    if not 0 <= first <= last < len(faces):
        raise _broken(f"{where}: triangles {first} to {last} of {len(faces)}")
    chosen = faces[first:last + 1]
    low, high = int(chosen.min()), int(chosen.max())
    return vertices[low:high + 1], chosen - low


def _metadata(element, kind: str | None = None) -> dict[str, str]:
    return {m.get("key"): m.get("value") for m in element.findall("metadata")
            if kind is None or m.get("type") == kind}


def _cura(element, core: str) -> dict[str, str]:
    return {m.get("name", "").split(":", 1)[-1]: m.text or "" for m in element.iter(f"{core}metadata")
            if m.get("name", "").startswith("cura:")}


def _prusa_volumes(texts, ET) -> dict[int, list]:
    if PRUSA_MODEL_CONFIG_PATH not in texts:
        return {}
    root, where = _xml(texts, PRUSA_MODEL_CONFIG_PATH, ET), f"{PRUSA_MODEL_CONFIG_PATH} object"
    return {_integer(o.get("id"), where, "id"): (
        _metadata(o, "object"),
        [(_integer(v.get("firstid"), f"{where} volume", "firstid"),
          _integer(v.get("lastid"), f"{where} volume", "lastid"), _metadata(v, "volume"))
         for v in o.findall("volume")]) for o in root.iter("object")}


def _orca_objects(texts, ET) -> dict[int, tuple[dict[str, str], dict[int, tuple[str, dict[str, str]]]]]:
    if ORCA_MODEL_CONFIG_PATH not in texts:
        return {}
    root, where = _xml(texts, ORCA_MODEL_CONFIG_PATH, ET), f"{ORCA_MODEL_CONFIG_PATH} object"
    return {_integer(o.get("id"), where, "id"): (
        _metadata(o), {_integer(p.get("id"), f"{where} part", "id"): (p.get("subtype", "normal_part"), _metadata(p))
                       for p in o.findall("part")}) for o in root.iter("object")}


def read_3mf(data: bytes) -> tuple[ThreeMFObject, ...]:
    """The objects of a 3MF package written by :func:`~fabgen.export.threemf.export_3mf` (either layout).

    Also reads any 3MF whose build items are single-mesh objects. The zip is
    read within :data:`fabgen.export.zipread.ZIP_LIMITS`. Raises ExportError,
    in one line naming the entry, element and attribute, for a package that is
    not a readable 3MF.
    """
    from xml.etree import ElementTree as ET

    from fabgen.export.zipread import read_entries

    core = f"{{{CORE_NS}}}"
    texts = read_entries(data, (MODEL_PATH, PRUSA_MODEL_CONFIG_PATH, ORCA_MODEL_CONFIG_PATH))
    if MODEL_PATH not in texts:
        raise _broken(f"no {MODEL_PATH}")
    model, lifted = _model(texts, ET)
    prusa, orca = _prusa_volumes(texts, ET), _orca_objects(texts, ET)
    elements = {_integer(e.get("id"), f"{MODEL_PATH} object #{i + 1}", "id"): e
                for i, e in enumerate(model.iter(f"{core}object"))}
    objects = []
    for i, item in enumerate(model.iter(f"{core}item")):
        where = f"{MODEL_PATH} build item #{i + 1}"
        object_id = _integer(item.get("objectid"), where, "objectid")
        element = elements.get(object_id)
        if element is None:
            raise _broken(f"build item of a missing object {object_id}")
        mesh_at = f"{MODEL_PATH} object {object_id}"
        components = element.find(f"{core}components")
        orca_object, orca_parts = orca.get(object_id, ({}, {}))
        if components is None:
            vertices, faces = _mesh(element, core, mesh_at, lifted)
            prusa_object, volumes = prusa.get(object_id, ({}, [(0, len(faces) - 1, {"volume_type": "ModelPart"})]))
            body = next((v for v in volumes if v[2].get("volume_type", "ModelPart") == "ModelPart"), None)
            if body is None:
                raise _broken(f"{mesh_at} has no model part")
            body_cura, regions = _cura(element, core), []
            for first, last, meta in volumes:
                if meta.get("volume_type") == "ParameterModifier" or meta.get("modifier") == "1":
                    mv, mf = _submesh(vertices, faces, first, last, mesh_at)
                    settings = {k: v for k, v in meta.items() if k not in ("name", "modifier", "volume_type")}
                    regions.append(ThreeMFRegion(meta.get("name", ""), mv, mf, {"prusaslicer": settings}))
            vertices, faces = _submesh(vertices, faces, body[0], body[1], mesh_at)
        else:
            prusa_object, regions, body_cura = {}, [], {}
            vertices = faces = None
            for component in components.findall(f"{core}component"):
                part_id = _integer(component.get("objectid"), f"{mesh_at} component", "objectid")
                part = elements.get(part_id)
                if part is None:
                    raise _broken(f"{mesh_at}: component of a missing object {part_id}")
                subtype, meta = orca_parts.get(part_id, ("normal_part", {}))
                mv, mf = _mesh(part, core, f"{MODEL_PATH} object {part_id}", lifted)
                if subtype == "normal_part" and vertices is None:
                    vertices, faces, body_cura = mv, mf, _cura(part, core)
                else:
                    settings = {k: v for k, v in meta.items() if k not in ("name", "matrix")}
                    regions.append(ThreeMFRegion(meta.get("name", part.get("name", "")), mv, mf,
                                                 {"orcaslicer": settings, "cura": _cura(part, core)}))
            if vertices is None:
                raise _broken(f"object {object_id} has no model part")
        settings = {"prusaslicer": {k: v for k, v in prusa_object.items() if k != "name"},
                    "orcaslicer": {k: v for k, v in orca_object.items() if k != "name"}, "cura": body_cura}
        present = {"prusaslicer": PRUSA_MODEL_CONFIG_PATH in texts, "orcaslicer": ORCA_MODEL_CONFIG_PATH in texts,
                   "cura": True}  # a slicer whose file the package lacks has no say about its infill
        objects.append(ThreeMFObject(
            object_id=object_id, name=element.get("name", ""), vertices_mm=vertices, faces=faces,
            transform=_parse_transform(item.get("transform"), where),
            infill={slicer: settings[slicer].get(key) for slicer, key in _INFILL_KEYS.items() if present[slicer]},
            settings=settings, modifiers=tuple(regions)))
    return tuple(objects)

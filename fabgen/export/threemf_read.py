"""Reading back fabgen's 3MF plates (for ``fabgen validate`` and the tests).

Both layouts of :mod:`fabgen.export.threemf` are read: an object's mesh is
its model part only (PrusaSlicer's ``ModelPart`` triangle range, or the
``normal_part`` component), and its modifiers are listed apart, with each
slicer's settings as written.
"""

from __future__ import annotations

import io
import zipfile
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


def _parse_transform(text: str | None) -> np.ndarray:
    matrix = np.eye(4)
    if text:
        values = np.array([float(v) for v in text.split()], dtype=float).reshape(4, 3)
        matrix[:3, :] = values.T
    return matrix


def _mesh(element, core: str) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.array([[float(v.get(a)) for a in "xyz"] for v in element.iter(f"{core}vertex")],
                        dtype=float).reshape(-1, 3)
    faces = np.array([[int(t.get(a)) for a in ("v1", "v2", "v3")] for t in element.iter(f"{core}triangle")],
                     dtype=np.int64).reshape(-1, 3)
    return vertices, faces


def _submesh(vertices: np.ndarray, faces: np.ndarray, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
    chosen = faces[first:last + 1]
    low, high = int(chosen.min()), int(chosen.max())
    return vertices[low:high + 1], chosen - low


def _metadata(element, kind: str | None = None) -> dict[str, str]:
    return {m.get("key"): m.get("value") for m in element.findall("metadata")
            if kind is None or m.get("type") == kind}


def _cura(element, core: str) -> dict[str, str]:
    return {m.get("name").split(":", 1)[-1]: m.text or "" for m in element.iter(f"{core}metadata")
            if m.get("name", "").startswith("cura:")}


def _prusa_volumes(texts, ET) -> dict[int, list]:
    if PRUSA_MODEL_CONFIG_PATH not in texts:
        return {}
    root = ET.fromstring(texts[PRUSA_MODEL_CONFIG_PATH])
    return {int(o.get("id")): (_metadata(o, "object"),
                               [(int(v.get("firstid")), int(v.get("lastid")), _metadata(v, "volume"))
                                for v in o.findall("volume")])
            for o in root.iter("object")}


def _orca_objects(texts, ET) -> dict[int, tuple[dict[str, str], dict[int, tuple[str, dict[str, str]]]]]:
    if ORCA_MODEL_CONFIG_PATH not in texts:
        return {}
    root = ET.fromstring(texts[ORCA_MODEL_CONFIG_PATH])
    return {int(o.get("id")): (_metadata(o), {int(p.get("id")): (p.get("subtype", "normal_part"), _metadata(p))
                                             for p in o.findall("part")})
            for o in root.iter("object")}


def read_3mf(data: bytes) -> tuple[ThreeMFObject, ...]:
    """The objects of a 3MF package written by :func:`~fabgen.export.threemf.export_3mf` (either layout).

    Also reads any 3MF whose build items are single-mesh objects. Raises
    ExportError for a package that is not a readable 3MF.
    """
    from xml.etree import ElementTree as ET

    core = f"{{{CORE_NS}}}"
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            texts = {name: archive.read(name) for name in archive.namelist()}
        model = ET.fromstring(texts[MODEL_PATH])
        prusa, orca = _prusa_volumes(texts, ET), _orca_objects(texts, ET)
    except (zipfile.BadZipFile, KeyError, ET.ParseError) as error:
        raise ExportError(f"not a readable 3MF package ({error})") from None
    elements = {int(e.get("id")): e for e in model.iter(f"{core}object")}
    objects = []
    for item in model.iter(f"{core}item"):
        object_id = int(item.get("objectid"))
        element = elements.get(object_id)
        if element is None:
            raise ExportError(f"not a readable 3MF package (build item of a missing object {object_id})")
        components = element.find(f"{core}components")
        orca_object, orca_parts = orca.get(object_id, ({}, {}))
        if components is None:
            vertices, faces = _mesh(element, core)
            prusa_object, volumes = prusa.get(object_id, ({}, [(0, len(faces) - 1, {"volume_type": "ModelPart"})]))
            body = next(v for v in volumes if v[2].get("volume_type", "ModelPart") == "ModelPart")
            body_cura, regions = _cura(element, core), []
            for first, last, meta in volumes:
                if meta.get("volume_type") == "ParameterModifier" or meta.get("modifier") == "1":
                    mv, mf = _submesh(vertices, faces, first, last)
                    settings = {k: v for k, v in meta.items() if k not in ("name", "modifier", "volume_type")}
                    regions.append(ThreeMFRegion(meta.get("name", ""), mv, mf, {"prusaslicer": settings}))
            vertices, faces = _submesh(vertices, faces, body[0], body[1])
        else:
            prusa_object, regions, body_cura = {}, [], {}
            vertices = faces = None
            for component in components.findall(f"{core}component"):
                part_id = int(component.get("objectid"))
                part = elements[part_id]
                subtype, meta = orca_parts.get(part_id, ("normal_part", {}))
                mv, mf = _mesh(part, core)
                if subtype == "normal_part" and vertices is None:
                    vertices, faces, body_cura = mv, mf, _cura(part, core)
                else:
                    settings = {k: v for k, v in meta.items() if k not in ("name", "matrix")}
                    regions.append(ThreeMFRegion(meta.get("name", part.get("name", "")), mv, mf,
                                                 {"orcaslicer": settings, "cura": _cura(part, core)}))
            if vertices is None:
                raise ExportError(f"not a readable 3MF package (object {object_id} has no model part)")
        settings = {"prusaslicer": {k: v for k, v in prusa_object.items() if k != "name"},
                    "orcaslicer": {k: v for k, v in orca_object.items() if k != "name"}, "cura": body_cura}
        present = {"prusaslicer": PRUSA_MODEL_CONFIG_PATH in texts, "orcaslicer": ORCA_MODEL_CONFIG_PATH in texts,
                   "cura": True}  # a slicer whose file the package lacks has no say about its infill
        objects.append(ThreeMFObject(
            object_id=object_id, name=element.get("name", ""), vertices_mm=vertices, faces=faces,
            transform=_parse_transform(item.get("transform")),
            infill={slicer: settings[slicer].get(key) for slicer, key in _INFILL_KEYS.items() if present[slicer]},
            settings=settings, modifiers=tuple(regions)))
    return tuple(objects)

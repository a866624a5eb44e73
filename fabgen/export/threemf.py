"""A build plate as a 3MF package whose every object carries its own infill for three slicers.

The package is written here with :mod:`zipfile` and plain XML strings, not
with trimesh or lib3mf:

- trimesh's 3MF writer gives every object and build item a random
  ``p:UUID`` (so two builds differ), and writes no metadata and no files
  besides the three core parts, so per-object slicer settings could only be
  added by rewriting its zip;
- lib3mf is a compiled dependency that handles 3MF metadata, but not the
  slicers' own ``Metadata/*.config`` files, which are what PrusaSlicer and
  Orca actually read for per-object settings.

What is written (entries always in this order, with fixed timestamps
1980-01-01 00:00 and fixed float formatting, so equal inputs give equal bytes):

``[Content_Types].xml``, ``_rels/.rels``
    The OPC parts every 3MF reader needs.
``3D/3dmodel.model``
    3MF core, ``unit="millimeter"``: one ``<object type="model">`` per plate
    item (ids 1, 2, ... in item order), its mesh in the part's local frame,
    and one build ``<item>`` per object with the placement as the 3MF
    ``transform`` (``m00 m01 m02 m10 m11 m12 m20 m21 m22 m30 m31 m32``, row
    vectors: ``[x y z 1] · M``). For **Cura**, each object has a
    ``<metadatagroup>`` of ``cura:`` settings (``cura:infill_sparse_density``
    in percent without a sign, and the plate's Cura settings, since a plain
    3MF carries no Cura global settings).
``Metadata/Slic3r_PE.config``
    **PrusaSlicer** plate print configuration, ``; key = value`` lines.
    PrusaSlicer reads them backwards up to the first line of another form (or
    shorter than 10 characters) and never reads the first line, which is
    therefore a header.
``Metadata/Slic3r_PE_model.config``
    **PrusaSlicer** per object: name, ``fill_density`` (always with ``%``;
    without it the value is a legacy fraction), and the ``<volume firstid
    lastid>`` triangle range (inclusive) without which PrusaSlicer drops the
    object's geometry.
``Metadata/model_settings.config``
    **OrcaSlicer / Bambu Studio** per object: ``name`` and
    ``sparse_infill_density``, plus one ``<part>``.
``Metadata/project_settings.config``
    **OrcaSlicer / Bambu Studio** plate print configuration as JSON.

Deflate output depends on the zlib build; byte-identity holds on one machine
(and across machines with the same zlib).
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fabgen.errors import ExportError
from fabgen.export.plate import PlateItem

CORE_NS = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
CURA_NS = "http://software.ultimaker.com/xml/cura/3mf/2015/10"
MODEL_REL_TYPE = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
MODEL_PATH = "3D/3dmodel.model"
PRUSA_CONFIG_PATH = "Metadata/Slic3r_PE.config"
PRUSA_MODEL_CONFIG_PATH = "Metadata/Slic3r_PE_model.config"
ORCA_MODEL_CONFIG_PATH = "Metadata/model_settings.config"
ORCA_PROJECT_CONFIG_PATH = "Metadata/project_settings.config"
ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)
APPLICATION = "fabgen"

SLICERS = ("prusaslicer", "orcaslicer", "cura")
"""Keys of ``print_config``."""

_CONTENT_TYPES = {
    PRUSA_CONFIG_PATH: "text/plain",
    PRUSA_MODEL_CONFIG_PATH: "application/xml",
    ORCA_MODEL_CONFIG_PATH: "application/xml",
    ORCA_PROJECT_CONFIG_PATH: "application/json",
}


def format_number(value: float) -> str:
    """Shortest text that reads back as the same float64 (``repr``), without a trailing ``.0``.

    ``-0.0`` is written ``0``; NaN and infinity raise ExportError.
    """
    number = float(value)
    if not math.isfinite(number):
        raise ExportError(f"cannot write the non-finite number {number!r} to 3MF")
    if number == 0.0:
        return "0"
    text = repr(number)
    return text.removesuffix(".0")


def format_percent(infill_pct: float) -> str:
    """An infill density as text without a sign (``33.6``), checked to be in 0-100."""
    value = float(infill_pct)
    if not (math.isfinite(value) and 0.0 <= value <= 100.0):
        raise ExportError(f"infill {infill_pct!r} % is outside 0-100 %")
    return f"{value:.6g}"


def format_transform(transform: np.ndarray) -> str:
    """A 4 × 4 column-vector transform as the 3MF ``transform`` attribute (12 numbers, row-vector form).

    3MF applies ``[x y z 1] · M`` with ``M``'s last column ``0 0 0 1``, so
    ``M`` is the transpose of the column-vector matrix and its first three
    columns are written row by row.
    """
    matrix = np.asarray(transform, dtype=np.float64)
    if matrix.shape != (4, 4) or not np.allclose(matrix[3], (0, 0, 0, 1)):
        raise ExportError("a build transform must be a 4 x 4 affine matrix with last row 0 0 0 1")
    return " ".join(format_number(v) for v in matrix[:3, :].T.reshape(-1))


_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
_ATTRIBUTE_ESCAPES = {**_ESCAPES, '"': "&quot;", "\n": "&#10;", "\r": "&#13;", "\t": "&#9;"}


def escape(text: str) -> str:
    """Text content for XML (``&``, ``<``, ``>``).

    Written out rather than taken from :mod:`xml.sax.saxutils`, which imports
    urllib.request and http.client: 20 ms of every build's start-up, measured.
    """
    return "".join(_ESCAPES.get(c, c) for c in text)


def _attr(value: str) -> str:
    """A double-quoted XML attribute value (also escapes quotes and white space controls)."""
    return '"' + "".join(_ATTRIBUTE_ESCAPES.get(c, c) for c in value) + '"'


def _check_items(items: Sequence[PlateItem], plate_name: str) -> None:
    if not items:
        raise ExportError(f"plate {plate_name!r}: no objects")
    names = [item.name for item in items]
    if len(set(names)) != len(names) or not all(names):
        raise ExportError(f"plate {plate_name!r}: object names must be unique and non-empty, got {names}")
    for item in items:
        vertices, faces = np.asarray(item.vertices_mm), np.asarray(item.faces)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
            raise ExportError(f"plate {plate_name!r}, object {item.name!r}: vertices must be an (N, 3) array")
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0 or not np.issubdtype(faces.dtype, np.integer) \
                or faces.min() < 0 or faces.max() >= len(vertices):
            raise ExportError(f"plate {plate_name!r}, object {item.name!r}: faces must be an integer (M, 3) "
                              "array of vertex indices")


def _check_config(print_config: Mapping[str, Mapping[str, str]], plate_name: str) -> None:
    unknown = sorted(set(print_config) - set(SLICERS))
    if unknown:
        raise ExportError(f"plate {plate_name!r}: unknown slicer(s) {unknown} in print_config, "
                          f"expected {', '.join(SLICERS)}")
    for slicer, settings in print_config.items():
        for key, value in settings.items():
            if not isinstance(key, str) or not key or not key.replace("_", "").isalnum():
                raise ExportError(f"plate {plate_name!r}: {slicer} setting {key!r} is not a plain key")
            if not isinstance(value, str) or "\n" in value or "\r" in value:
                raise ExportError(f"plate {plate_name!r}: {slicer} setting {key!r} must be a one-line string")


def _content_types(paths: Sequence[str]) -> str:
    overrides = "".join(f'\n <Override PartName="/{path}" ContentType="{_CONTENT_TYPES[path]}"/>'
                        for path in paths if path in _CONTENT_TYPES)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">\n'
            ' <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>\n'
            ' <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
            f'{overrides}\n</Types>\n')


def _relationships() -> str:
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">\n'
            f' <Relationship Target="/{MODEL_PATH}" Id="rel0" Type="{MODEL_REL_TYPE}"/>\n'
            '</Relationships>\n')


def _mesh_xml(vertices: np.ndarray, faces: np.ndarray) -> str:
    lines = ["   <mesh>", "    <vertices>"]
    lines += [f'     <vertex x="{format_number(x)}" y="{format_number(y)}" z="{format_number(z)}"/>'
              for x, y, z in np.asarray(vertices, dtype=np.float64).tolist()]
    lines += ["    </vertices>", "    <triangles>"]
    lines += [f'     <triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in np.asarray(faces).tolist()]
    lines += ["    </triangles>", "   </mesh>"]
    return "\n".join(lines)


def _cura_settings(item: PlateItem, plate: Mapping[str, str]) -> dict[str, str]:
    settings = dict(plate)
    if item.infill_pct is not None:
        settings["infill_sparse_density"] = format_percent(item.infill_pct)
    return settings


def _model(items: Sequence[PlateItem], plate_name: str, cura: Mapping[str, str]) -> str:
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<model unit="millimeter" xml:lang="en-US" xmlns="{CORE_NS}" xmlns:cura="{CURA_NS}">',
             f' <metadata name="Title">{escape(plate_name)}</metadata>',
             f' <metadata name="Application">{APPLICATION}</metadata>',
             " <resources>"]
    for object_id, item in enumerate(items, start=1):
        parts.append(f'  <object id="{object_id}" name={_attr(item.name)} type="model">')
        settings = _cura_settings(item, cura)
        if settings:
            parts.append("   <metadatagroup>")
            parts += [f'    <metadata name={_attr("cura:" + key)} preserve="true">{escape(value)}</metadata>'
                      for key, value in settings.items()]
            parts.append("   </metadatagroup>")
        parts.append(_mesh_xml(item.vertices_mm, item.faces))
        parts.append("  </object>")
    parts += [" </resources>", " <build>"]
    parts += [f'  <item objectid="{object_id}" transform="{format_transform(item.transform)}"/>'
              for object_id, item in enumerate(items, start=1)]
    parts += [" </build>", "</model>", ""]
    return "\n".join(parts)


def _prusa_config(plate_name: str, settings: Mapping[str, str]) -> str:
    lines = [f"; generated by {APPLICATION} for plate {plate_name}"]
    for key in sorted(settings):
        line = f"; {key} = {settings[key]}"
        if len(line) < 10:  # PrusaSlicer stops reading at a line shorter than 10 characters
            raise ExportError(f"plate {plate_name!r}: PrusaSlicer setting line {line!r} is too short to be read")
        lines.append(line)
    return "\n".join(lines) + "\n"


def _prusa_model_config(items: Sequence[PlateItem]) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<config>"]
    for object_id, item in enumerate(items, start=1):
        name = _attr(item.name)
        lines.append(f' <object id="{object_id}" instances_count="1">')
        lines.append(f'  <metadata type="object" key="name" value={name}/>')
        if item.infill_pct is not None:
            lines.append(f'  <metadata type="object" key="fill_density" value="{format_percent(item.infill_pct)}%"/>')
        lines.append(f'  <volume firstid="0" lastid="{len(item.faces) - 1}">')
        lines.append(f'   <metadata type="volume" key="name" value={name}/>')
        lines.append('   <metadata type="volume" key="volume_type" value="ModelPart"/>')
        lines += ["  </volume>", " </object>"]
    lines += ["</config>", ""]
    return "\n".join(lines)


def _orca_model_config(items: Sequence[PlateItem]) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<config>"]
    for object_id, item in enumerate(items, start=1):
        name = _attr(item.name)
        lines.append(f'  <object id="{object_id}">')
        lines.append(f'    <metadata key="name" value={name}/>')
        if item.infill_pct is not None:
            lines.append(f'    <metadata key="sparse_infill_density" value="{format_percent(item.infill_pct)}%"/>')
        lines.append(f'    <part id="{object_id}" subtype="normal_part">')
        lines.append(f'      <metadata key="name" value={name}/>')
        lines += ["    </part>", "  </object>"]
    lines += ["</config>", ""]
    return "\n".join(lines)


def _orca_project_config(settings: Mapping[str, str]) -> str:
    return json.dumps({key: settings[key] for key in sorted(settings)}, indent=4, ensure_ascii=False) + "\n"


def export_3mf(items: Sequence[PlateItem], *, plate_name: str,
               print_config: Mapping[str, Mapping[str, str]] | None = None) -> bytes:
    """Serialise a laid-out plate as a 3MF package (see the module docstring for its contents).

    Args:
        items: The placed parts (:func:`fabgen.export.plate.layout_plate`), in
            object order; each ``infill_pct`` that is not None becomes the
            object's own infill for PrusaSlicer, Orca/Bambu and Cura.
        plate_name: The model's title, used in error messages.
        print_config: The plate's print settings per slicer: keys
            ``"prusaslicer"`` (-> ``Metadata/Slic3r_PE.config``),
            ``"orcaslicer"`` (-> ``Metadata/project_settings.config``) and
            ``"cura"`` (-> every object's ``cura:`` metadata); values map a
            setting key to its text in that slicer's own form. A slicer left
            out gets no plate file.

    Returns:
        The bytes of the ``.3mf`` zip, identical for identical inputs.

    Raises:
        ExportError: naming the plate, for no items, duplicate names, bad
            arrays, non-finite numbers, infill outside 0-100 % or unknown
            slicers or malformed settings.
    """
    config = {slicer: dict(settings) for slicer, settings in (print_config or {}).items()}
    _check_items(items, plate_name)
    _check_config(config, plate_name)
    entries = [("_rels/.rels", _relationships()),
               (MODEL_PATH, _model(items, plate_name, config.get("cura", {})))]
    if "prusaslicer" in config:
        entries.append((PRUSA_CONFIG_PATH, _prusa_config(plate_name, config["prusaslicer"])))
    entries.append((PRUSA_MODEL_CONFIG_PATH, _prusa_model_config(items)))
    entries.append((ORCA_MODEL_CONFIG_PATH, _orca_model_config(items)))
    if "orcaslicer" in config:
        entries.append((ORCA_PROJECT_CONFIG_PATH, _orca_project_config(config["orcaslicer"])))
    entries.insert(0, ("[Content_Types].xml", _content_types([path for path, _ in entries])))

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for path, text in entries:
            info = zipfile.ZipInfo(path, date_time=ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o100644 << 16
            archive.writestr(info, text.encode("utf-8"), compress_type=zipfile.ZIP_DEFLATED, compresslevel=6)
    return buffer.getvalue()


# ---------------------------------------------------------------- reading (for fabgen validate)

@dataclass(frozen=True, eq=False)
class ThreeMFObject:
    """One object of a 3MF plate as read back, with what each slicer would take as its infill."""

    object_id: int
    name: str
    vertices_mm: np.ndarray  # object (local) frame
    faces: np.ndarray
    transform: np.ndarray  # 4 × 4 column-vector placement of its build item
    infill: Mapping[str, str | None]  # slicer -> the value as written, or None


def _parse_transform(text: str | None, where: str) -> np.ndarray:
    matrix = np.eye(4)
    if text:
        values = [_number(v, where, "transform") for v in text.split()]
        if len(values) != 12:
            raise ExportError(f"not a readable 3MF package ({where}: transform has {len(values)} "
                              "numbers, not 12)")
        matrix[:3, :] = np.array(values, dtype=float).reshape(4, 3).T
    return matrix


def _number(text: str | None, where: str, name: str) -> float:
    """A finite number attribute, or ExportError naming the element and the attribute."""
    try:
        value = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        shown = "missing" if text is None else f"{text[:40]!r} is not a finite number"
        raise ExportError(f"not a readable 3MF package ({where}: {name} {shown})")
    return value


def _integer(text: str | None, where: str, name: str) -> int:
    """A whole number attribute (an id or a vertex index), or ExportError naming it."""
    try:
        return int(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        shown = "missing" if text is None else f"{text[:40]!r} is not a whole number"
        raise ExportError(f"not a readable 3MF package ({where}: {name} {shown})") from None


def _xml(data: bytes, path: str, ET):
    """One XML part of the package; a DOCTYPE (entities) is refused, as OPC forbids it."""
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise ExportError(f"not a readable 3MF package ({path} declares a DOCTYPE)")
    try:
        return ET.fromstring(data)
    except (ET.ParseError, LookupError, ValueError) as error:  # LookupError: an unknown encoding
        raise ExportError(f"not a readable 3MF package ({path}: {str(error)[:120]})") from None


def _mesh(element, core: str, where: str) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.array([[_number(v.get(a), f"{where} vertex {i}", a) for a in "xyz"]
                         for i, v in enumerate(element.iter(f"{core}vertex"))], dtype=float).reshape(-1, 3)
    faces = np.array([[_integer(t.get(a), f"{where} triangle {i}", a) for a in ("v1", "v2", "v3")]
                      for i, t in enumerate(element.iter(f"{core}triangle"))], dtype=np.int64).reshape(-1, 3)
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ExportError(f"not a readable 3MF package ({where}: a triangle refers to a vertex "
                          f"outside 0 to {len(vertices) - 1})")
    return vertices, faces


def read_3mf(data: bytes) -> tuple[ThreeMFObject, ...]:
    """The objects of a 3MF package written by :func:`export_3mf` (or any single-mesh-object 3MF).

    The zip is read within :data:`fabgen.export.zipread.ZIP_LIMITS`. Raises
    ExportError, naming the entry, element and attribute, for a package that is
    not a readable 3MF.
    """
    from xml.etree import ElementTree as ET

    from fabgen.export.zipread import read_entries

    core = f"{{{CORE_NS}}}"
    texts = read_entries(data, (MODEL_PATH, PRUSA_MODEL_CONFIG_PATH, ORCA_MODEL_CONFIG_PATH))
    if MODEL_PATH not in texts:
        raise ExportError(f"not a readable 3MF package (no {MODEL_PATH})")
    model = _xml(texts[MODEL_PATH], MODEL_PATH, ET)

    def per_object(path: str, find) -> dict[int, str | None]:
        if path not in texts:
            return {}
        root = _xml(texts[path], path, ET)
        return {_integer(o.get("id"), f"{path} object", "id"): find(o) for o in root.iter("object")}

    prusa = per_object(PRUSA_MODEL_CONFIG_PATH, lambda o: next(
        (m.get("value") for m in o.findall("metadata") if m.get("key") == "fill_density"), None))
    orca = per_object(ORCA_MODEL_CONFIG_PATH, lambda o: next(
        (m.get("value") for m in o.findall("metadata") if m.get("key") == "sparse_infill_density"),
        None))
    transforms = {}
    for i, item in enumerate(model.iter(f"{core}item")):
        where = f"{MODEL_PATH} build item {i}"
        transforms[_integer(item.get("objectid"), where, "objectid")] = \
            _parse_transform(item.get("transform"), where)
    objects = []
    for i, element in enumerate(model.iter(f"{core}object")):
        object_id = _integer(element.get("id"), f"{MODEL_PATH} object {i}", "id")
        vertices, faces = _mesh(element, core, f"{MODEL_PATH} object {object_id}")
        cura = next((m.text for m in element.iter(f"{core}metadata")
                     if m.get("name", "").endswith("infill_sparse_density")), None)
        objects.append(ThreeMFObject(
            object_id=object_id, name=element.get("name", ""), vertices_mm=vertices, faces=faces,
            transform=transforms.get(object_id, np.eye(4)),
            infill={"prusaslicer": prusa.get(object_id), "orcaslicer": orca.get(object_id),
                    "cura": cura}))
    return tuple(objects)

"""A build plate as a 3MF package whose every object carries its own print settings for three slicers.

The package is written here with :mod:`zipfile` and plain XML strings, not
with trimesh or lib3mf:

- trimesh's 3MF writer gives every object and build item a random
  ``p:UUID`` (so two builds differ), and writes no metadata and no files
  besides the three core parts, so per-object slicer settings could only be
  added by rewriting its zip;
- lib3mf is a compiled dependency that handles 3MF metadata, but not the
  slicers' own ``Metadata/*.config`` files, which are what PrusaSlicer and
  Orca actually read for per-object settings.

Each object's settings are a :class:`~fabgen.export.print_intent.PrintIntent`
(the part's ``settings``) translated by
:func:`~fabgen.export.print_intent.slicer_settings` into each slicer's keys.

Two layouts (``flavour``), because the slicers disagree on what a part of
an object is (read from their sources):

``"prusaslicer"`` (default)
    One mesh per object; its modifier volumes are extra closed shells
    appended to that mesh, and ``Metadata/Slic3r_PE_model.config`` gives each
    volume its triangle range (PrusaSlicer 2.5 ``3mf.cpp``
    ``_generate_volumes``). PrusaSlicer makes every ``<component>`` a separate
    object, so it cannot read the other layout. Orca and Cura read this file
    with the tab boxes as part of the object's mesh (they sit 0.01 mm inside
    it, so they union away) and their per-object settings, but no tabs.
``"components"`` (OrcaSlicer / Bambu Studio, and Cura)
    Each object is a ``<components>`` object over one mesh object per part:
    Orca builds one volume per component and reads each ``<part id>`` of
    ``Metadata/model_settings.config`` with its ``subtype`` (``normal_part``,
    ``modifier_part``; OrcaSlicer ``bbs_3mf.cpp`` ``_generate_volumes_new``),
    and Cura makes a group whose children keep their own ``cura:`` settings
    (``ThreeMFReader._convertSavitarNodeToUMNode``), so a tab is an infill
    mesh. See :mod:`fabgen.export.threemf_orca`.

What the ``"prusaslicer"`` layout holds (entries in this order, fixed
timestamps 1980-01-01 00:00, fixed float formatting, so equal inputs give
equal bytes):

``[Content_Types].xml``, ``_rels/.rels``
    The OPC parts every 3MF reader needs (and the thumbnail relationship).
``3D/3dmodel.model``
    3MF core, ``unit="millimeter"``: one ``<object type="model">`` per plate
    item (ids 1, 2, ... in item order), its mesh in the part's local frame,
    and one build ``<item>`` per object with the placement as the 3MF
    ``transform`` (``m00 m01 m02 m10 m11 m12 m20 m21 m22 m30 m31 m32``, row
    vectors: ``[x y z 1] · M``). For **Cura**, each object has a
    ``<metadatagroup>`` of ``cura:`` settings (the plate's Cura settings,
    since a plain 3MF carries no Cura global settings, then the object's).
``Metadata/Slic3r_PE.config``
    **PrusaSlicer** plate print configuration, ``; key = value`` lines.
    PrusaSlicer reads them backwards up to the first line of another form (or
    shorter than 10 characters) and never reads the first line, which is
    therefore a header.
``Metadata/Slic3r_PE_model.config``
    **PrusaSlicer** per object: name and settings (``fill_density`` always
    with ``%``: without it the value is a legacy fraction), and per volume
    its ``firstid``/``lastid`` triangle range (inclusive; without a volume
    PrusaSlicer drops the object's geometry), ``volume_type`` and, for a
    modifier, ``modifier`` = 1 and its own settings.
``Metadata/model_settings.config``
    **OrcaSlicer / Bambu Studio** per object: ``name`` and its settings, plus
    one ``<part>``.
``Metadata/project_settings.config``
    **OrcaSlicer / Bambu Studio** plate print configuration as JSON.
``Metadata/thumbnail.png``
    With ``thumbnail=True``: a top view of the plate (PrusaSlicer's file name).

Deflate output depends on the zlib build; byte-identity holds on one machine
(and across machines with the same zlib).
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from collections.abc import Mapping, Sequence

import numpy as np

from fabgen.errors import ExportError
from fabgen.export.memo import SizedMemo
from fabgen.export.plate import PlateItem
from fabgen.export.print_intent import format_infill, slicer_settings

CORE_NS = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
CURA_NS = "http://software.ultimaker.com/xml/cura/3mf/2015/10"
SLIC3RPE_NS = "http://schemas.slic3r.org/3mf/2017/06"
PRUSA_3MF_VERSION = 1
"""``slic3rpe:Version3mf``: PrusaSlicer 2.5 bakes the build item's transform into the first volume of a
file without it (version 0) and then resets the instance, so every modifier volume after the first
stays at the origin (``3mf.cpp`` ``_generate_volumes``, measured); version 1 keeps the meshes in
the object frame and the placement on the instance."""
MODEL_REL_TYPE = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
THUMBNAIL_REL_TYPE = "http://schemas.openxmlformats.org/package/2006/relationships/metadata/thumbnail"
MODEL_PATH = "3D/3dmodel.model"
PRUSA_CONFIG_PATH = "Metadata/Slic3r_PE.config"
PRUSA_MODEL_CONFIG_PATH = "Metadata/Slic3r_PE_model.config"
PRUSA_THUMBNAIL_PATH = "Metadata/thumbnail.png"
ORCA_MODEL_CONFIG_PATH = "Metadata/model_settings.config"
ORCA_PROJECT_CONFIG_PATH = "Metadata/project_settings.config"
ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)
APPLICATION = "fabgen"
FLAVOURS = ("prusaslicer", "components")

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
_TEXT_TABLE = str.maketrans(_ESCAPES)
_ATTRIBUTE_TABLE = str.maketrans(_ATTRIBUTE_ESCAPES)  # str.translate: a tenth of the time of a per-character join


def escape(text: str) -> str:
    """Text content for XML (``&``, ``<``, ``>``).

    Written out rather than taken from :mod:`xml.sax.saxutils`, which imports
    urllib.request and http.client: 20 ms of every build's start-up, measured.
    """
    return text.translate(_TEXT_TABLE)


def _attr(value: str) -> str:
    """A double-quoted XML attribute value (also escapes quotes and white space controls)."""
    return '"' + value.translate(_ATTRIBUTE_TABLE) + '"'


def _check_mesh(vertices, faces, where: str) -> None:
    vertices, faces = np.asarray(vertices), np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise ExportError(f"{where}: vertices must be an (N, 3) array")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0 or not np.issubdtype(faces.dtype, np.integer) \
            or faces.min() < 0 or faces.max() >= len(vertices):
        raise ExportError(f"{where}: faces must be an integer (M, 3) array of vertex indices")


def _check_items(items: Sequence[PlateItem], plate_name: str) -> None:
    if not items:
        raise ExportError(f"plate {plate_name!r}: no objects")
    names = [item.name for item in items]
    if len(set(names)) != len(names) or not all(names):
        raise ExportError(f"plate {plate_name!r}: object names must be unique and non-empty, got {names}")
    for item in items:
        where = f"plate {plate_name!r}, object {item.name!r}"
        _check_mesh(item.vertices_mm, item.faces, where)
        if item.infill_pct is not None:
            format_infill(item.infill_pct, "cura")  # in 0-100 %, or ExportError
        item.settings  # noqa: B018 - raises when infill_pct and the intent disagree
        regions = [m.name for m in item.modifiers]
        if len(set(regions)) != len(regions) or not all(regions) or item.name in regions:
            raise ExportError(f"{where}: modifier names must be unique, non-empty and not the object's, got {regions}")
        for modifier in item.modifiers:
            _check_mesh(modifier.vertices_mm, modifier.faces, f"{where}, modifier {modifier.name!r}")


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


def content_types(paths: Sequence[str], overrides: Mapping[str, str] = _CONTENT_TYPES) -> str:
    """``[Content_Types].xml`` for the package's parts (PNG as a default extension when present)."""
    png = any(path.endswith(".png") for path in paths)
    lines = "".join(f'\n <Override PartName="/{path}" ContentType="{overrides[path]}"/>'
                    for path in paths if path in overrides)
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">\n'
            ' <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>\n'
            ' <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
            + ('\n <Default Extension="png" ContentType="image/png"/>' if png else "")
            + f'{lines}\n</Types>\n')


def relationships(thumbnail_path: str | None = None) -> str:
    """``_rels/.rels``: the model, and the thumbnail when there is one."""
    thumbnail = (f' <Relationship Target="/{thumbnail_path}" Id="rel1" Type="{THUMBNAIL_REL_TYPE}"/>\n'
                 if thumbnail_path else "")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">\n'
            f' <Relationship Target="/{MODEL_PATH}" Id="rel0" Type="{MODEL_REL_TYPE}"/>\n'
            f'{thumbnail}</Relationships>\n')


def mesh_xml(vertices: np.ndarray, faces: np.ndarray) -> str:
    """A 3MF ``<mesh>`` element (vertices in full float64 precision).

    Kept by the arrays' bytes (checked (N, 3) by ``_check_mesh``), up to 48 M characters
    (:mod:`fabgen.export.memo`): a build writes each part into up to four plate files, and
    formatting the numbers was a sixth of the plate export.
    """
    v, f = np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int64)
    return _MESH_TEXT.get(v.tobytes() + b"|" + f.tobytes(), lambda: _mesh_text(v, f))


_MESH_TEXT: SizedMemo[str] = SizedMemo(48 << 20, lambda key, text: len(text))


def _mesh_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """Each distinct coordinate formatted once (:func:`format_number`), and each block's lines
    by one ``%`` over the whole block: a part's coordinates repeat, a call per coordinate was two
    thirds of this, and a line per f-string took 0.074 s against 0.045 s for the template's 27
    meshes (measured)."""
    distinct, where = np.unique(vertices.reshape(-1), return_inverse=True)
    texts = [format_number(value) for value in distinct.tolist()]
    coordinates = tuple([texts[i] for i in where.tolist()])
    return ("   <mesh>\n    <vertices>\n"
            + ('     <vertex x="%s" y="%s" z="%s"/>\n' * len(vertices)) % coordinates
            + "    </vertices>\n    <triangles>\n"
            + ('     <triangle v1="%d" v2="%d" v3="%d"/>\n' * len(faces)) % tuple(faces.reshape(-1).tolist())
            + "    </triangles>\n   </mesh>")


def cura_metadata(settings: Mapping[str, str]) -> list[str]:
    """An object's ``cura:`` settings as a 3MF ``<metadatagroup>`` (nothing when there are none)."""
    if not settings:
        return []
    return (["   <metadatagroup>"]
            + [f'    <metadata name={_attr("cura:" + key)} preserve="true">{escape(value)}</metadata>'
               for key, value in settings.items()]
            + ["   </metadatagroup>"])


def object_mesh(item: PlateItem) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """The part's mesh followed by its modifiers' shells, and each volume's inclusive triangle range."""
    vertices, faces, ranges = [np.asarray(item.vertices_mm, dtype=np.float64)], [np.asarray(item.faces)], []
    start = offset = 0
    for mesh_vertices, mesh_faces in [(item.vertices_mm, item.faces)] + [(m.vertices_mm, m.faces)
                                                                         for m in item.modifiers]:
        count = len(mesh_faces)
        ranges.append((start, start + count - 1))
        if start:
            vertices.append(np.asarray(mesh_vertices, dtype=np.float64))
            faces.append(np.asarray(mesh_faces) + offset)
        start += count
        offset += len(mesh_vertices)
    return np.concatenate(vertices), np.concatenate(faces).astype(np.int64), ranges


def _model(items: Sequence[PlateItem], plate_name: str, cura: Mapping[str, str]) -> str:
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<model unit="millimeter" xml:lang="en-US" xmlns="{CORE_NS}" xmlns:cura="{CURA_NS}" '
             f'xmlns:slic3rpe="{SLIC3RPE_NS}">',
             f' <metadata name="slic3rpe:Version3mf">{PRUSA_3MF_VERSION}</metadata>',
             f' <metadata name="Title">{escape(plate_name)}</metadata>',
             f' <metadata name="Application">{APPLICATION}</metadata>',
             " <resources>"]
    for object_id, item in enumerate(items, start=1):
        parts.append(f'  <object id="{object_id}" name={_attr(item.name)} type="model">')
        parts += cura_metadata({**cura, **slicer_settings(item.settings, "cura", "object")})
        vertices, faces, _ = object_mesh(item)
        parts.append(mesh_xml(vertices, faces))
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


def _prusa_metadata(kind: str, settings: Mapping[str, str], indent: str) -> list[str]:
    return [f'{indent}<metadata type="{kind}" key={_attr(key)} value={_attr(value)}/>'
            for key, value in settings.items()]


def _prusa_model_config(items: Sequence[PlateItem]) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<config>"]
    for object_id, item in enumerate(items, start=1):
        lines.append(f' <object id="{object_id}" instances_count="1">')
        lines += _prusa_metadata("object", {"name": item.name, **slicer_settings(item.settings, "prusaslicer")},
                                 "  ")
        _, _, ranges = object_mesh(item)
        volumes = [(item.name, "ModelPart", {})] + [
            (m.name, "ParameterModifier", slicer_settings(m.intent, "prusaslicer", "volume")) for m in item.modifiers]
        for (first, last), (name, kind, settings) in zip(ranges, volumes):
            lines.append(f'  <volume firstid="{first}" lastid="{last}">')
            modifier = {"modifier": "1"} if kind == "ParameterModifier" else {}
            lines += _prusa_metadata("volume", {"name": name, **modifier, "volume_type": kind, **settings}, "   ")
            lines.append("  </volume>")
        lines.append(" </object>")
    lines += ["</config>", ""]
    return "\n".join(lines)


def orca_metadata(settings: Mapping[str, str], indent: str) -> list[str]:
    """Orca / Bambu ``<metadata key value>`` lines."""
    return [f'{indent}<metadata key={_attr(key)} value={_attr(value)}/>' for key, value in settings.items()]


def _orca_model_config(items: Sequence[PlateItem]) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<config>"]
    for object_id, item in enumerate(items, start=1):
        lines.append(f'  <object id="{object_id}">')
        lines += orca_metadata({"name": item.name, **slicer_settings(item.settings, "orcaslicer")}, "    ")
        lines.append(f'    <part id="{object_id}" subtype="normal_part">')
        lines += orca_metadata({"name": item.name}, "      ")
        lines += ["    </part>", "  </object>"]
    lines += ["</config>", ""]
    return "\n".join(lines)


def orca_project_config(settings: Mapping[str, object]) -> str:
    """``Metadata/project_settings.config``: the print configuration as sorted, indented JSON."""
    return json.dumps({key: settings[key] for key in sorted(settings)}, indent=4, ensure_ascii=False) + "\n"


def zip_entries(entries: Sequence[tuple[str, str | bytes]]) -> bytes:
    """A deterministic zip: fixed timestamps and attributes, entries in the given order.

    Deflated at level 1: for the template's six plates level 6 took 0.111 s (0.85 MB), level 1
    0.031 s (1.05 MB), measured; it was the largest single cost of writing a plate."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for path, content in entries:
            data = content.encode("utf-8") if isinstance(content, str) else content
            info = zipfile.ZipInfo(path, date_time=ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o100644 << 16
            archive.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED, compresslevel=1)
    return buffer.getvalue()


def export_3mf(items: Sequence[PlateItem], *, plate_name: str,
               print_config: Mapping[str, Mapping[str, str]] | None = None, flavour: str = "prusaslicer",
               thumbnail: bool = False, bed_mm: tuple[float, float] = (200.0, 200.0)) -> bytes:
    """Serialise a laid-out plate as a 3MF package (see the module docstring for its contents).

    Args:
        items: The placed parts (:func:`fabgen.export.plate.layout_plate`), in
            object order; each part's ``settings`` (its intent, with its
            ``infill_pct``) become its own settings for PrusaSlicer,
            Orca/Bambu and Cura, and its ``modifiers`` its settings regions.
        plate_name: The model's title, used in error messages.
        print_config: The plate's print settings per slicer: keys
            ``"prusaslicer"`` (-> ``Metadata/Slic3r_PE.config``),
            ``"orcaslicer"`` (-> ``Metadata/project_settings.config``) and
            ``"cura"`` (-> every object's ``cura:`` metadata); values map a
            setting key to its text in that slicer's own form. A slicer left
            out gets no plate file.
        flavour: ``"prusaslicer"`` or ``"components"`` (see the module
            docstring and :func:`fabgen.export.threemf_orca.export_components_3mf`).
        thumbnail: Add a top view of the plate as a PNG.
        bed_mm: The bed the thumbnail shows.

    Returns:
        The bytes of the ``.3mf`` zip, identical for identical inputs.

    Raises:
        ExportError: naming the plate, for no items, duplicate names, bad
            arrays, non-finite numbers, infill outside 0-100 % or unknown
            slicers, flavours or malformed settings.
    """
    config = {slicer: dict(settings) for slicer, settings in (print_config or {}).items()}
    if flavour not in FLAVOURS:
        raise ExportError(f"plate {plate_name!r}: unknown 3MF flavour {flavour!r}, expected {', '.join(FLAVOURS)}")
    _check_items(items, plate_name)
    _check_config(config, plate_name)
    if flavour == "components":
        from fabgen.export.threemf_orca import components_entries

        entries = components_entries(items, plate_name, config, thumbnail=thumbnail, bed_mm=bed_mm)
        return zip_entries([("[Content_Types].xml", content_types([p for p, _ in entries]))] + entries)
    entries: list[tuple[str, str | bytes]] = [
        ("_rels/.rels", relationships(PRUSA_THUMBNAIL_PATH if thumbnail else None)),
        (MODEL_PATH, _model(items, plate_name, config.get("cura", {})))]
    if "prusaslicer" in config:
        entries.append((PRUSA_CONFIG_PATH, _prusa_config(plate_name, config["prusaslicer"])))
    entries.append((PRUSA_MODEL_CONFIG_PATH, _prusa_model_config(items)))
    entries.append((ORCA_MODEL_CONFIG_PATH, _orca_model_config(items)))
    if "orcaslicer" in config:
        entries.append((ORCA_PROJECT_CONFIG_PATH, orca_project_config(config["orcaslicer"])))
    if thumbnail:
        from fabgen.export.png import plate_thumbnail

        entries.append((PRUSA_THUMBNAIL_PATH, plate_thumbnail(items, bed_mm)))
    return zip_entries([("[Content_Types].xml", content_types([path for path, _ in entries]))] + entries)


def object_ids(items: Sequence[PlateItem], flavour: str = "prusaslicer") -> tuple[int, ...]:
    """The 3MF object id of each item's build item, as :func:`export_3mf` numbers them in ``flavour``.

    ``"prusaslicer"``: 1, 2, ...; ``"components"``: the id of the object of
    components over the item's part and modifiers (what a manifest points to).
    """
    if flavour == "components":
        from fabgen.export.threemf_orca import build_object_ids

        return build_object_ids(items)
    return tuple(range(1, len(items) + 1))

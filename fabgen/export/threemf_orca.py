"""The ``components`` 3MF layout: objects made of parts, as OrcaSlicer and Bambu Studio write them (and Cura reads).

Read from OrcaSlicer's source (``src/libslic3r/Format/bbs_3mf.cpp`` at
OrcaSlicer/OrcaSlicer 00fcb7e5 and e2011340): its importer builds one volume
per ``<component>`` of an object (``_generate_volumes_new``) and takes each
volume's type and settings from the ``<part id subtype>`` of
``Metadata/model_settings.config`` whose ``id`` is that component's object;
``subtype`` is ``normal_part`` or ``modifier_part``, other keys are the
part's settings (``extruder`` among them). Orca trusts a file's
``project_settings.config`` as its own project only when the model's
``Application`` is ``BambuStudio-...`` or ``OrcaSlicer-...``, or an
``OrcaSlicer`` version is given (``_handle_end_metadata``); Bambu Studio
refuses an incomplete one, so it holds every key Orca's export writes
(``fabgen/export/data/orca_project_settings.json``, made by
``scripts/orca_project_settings.py`` from Orca's source at the commit it
names) with fabgen's settings over Orca's defaults.

What is written (fixed order and timestamps, as in :mod:`fabgen.export.threemf`):

``3D/3dmodel.model``
    The metadata Orca's export writes (``Application``, ``BambuStudio:3mfVersion``,
    ``OrcaSlicer``, ``Title``, ``Designer``, ``Description``, ...); per plate
    item one mesh object for the part, one per modifier, and an object of
    ``<components>`` over them that the build item places. For **Cura** each
    mesh object carries its own ``cura:`` settings: the part its
    flexure settings, a tab ``infill_mesh`` and 100 % (Cura's reader makes a
    group whose children keep their settings).
``Metadata/model_settings.config``
    Per object its name and settings, a ``<part>`` per component, and the
    ``<plate>`` with its objects and thumbnail.
``Metadata/project_settings.config``
    Orca's whole print configuration (JSON, keys sorted, vectors as lists).
``Metadata/plate_1.png``, ``Metadata/plate_1_small.png``
    With ``thumbnail=True``: the plate's top view, referenced from ``_rels/.rels``
    as Orca's export does.

PrusaSlicer cannot read this layout: it makes every component a separate
object (``3mf.cpp`` ``_create_object_instance``), so its plates use the
``"prusaslicer"`` layout.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from functools import lru_cache
from importlib import resources

import numpy as np

from fabgen.errors import ExportError
from fabgen.export.plate import PlateItem
from fabgen.export.print_intent import slicer_settings
from fabgen.export.threemf import (
    CORE_NS,
    CURA_NS,
    MODEL_PATH,
    MODEL_REL_TYPE,
    ORCA_MODEL_CONFIG_PATH,
    ORCA_PROJECT_CONFIG_PATH,
    THUMBNAIL_REL_TYPE,
    _attr,
    cura_metadata,
    escape,
    format_transform,
    mesh_xml,
    orca_metadata,
    orca_project_config,
)

BAMBU_NS = "http://schemas.bambulab.com/package/2021"
PLATE_THUMBNAIL_PATH = "Metadata/plate_1.png"
PLATE_THUMBNAIL_SMALL_PATH = "Metadata/plate_1_small.png"
IDENTITY_MATRIX = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"


@lru_cache(maxsize=1)
def orca_defaults() -> dict:
    """Orca's project keys and defaults, and the source they were read from (a new dict each time is not needed)."""
    text = resources.files("fabgen.export").joinpath("data", "orca_project_settings.json").read_text("utf-8")
    return json.loads(text)


def _as_orca(key: str, value, vectors: set[str]):
    if key not in vectors or isinstance(value, list):
        return value
    separator = ";" if key in ("filament_type", "filament_settings_id", "filament_ids", "filament_vendor") else ","
    return [part.strip().strip('"') for part in str(value).split(separator)]


def project_settings(overrides: Mapping[str, object], *, plate_name: str, filaments: int = 1) -> dict:
    """Orca's full project configuration: every key its 3MF export writes, fabgen's values over its defaults.

    Filament vectors (one value per filament) are sized to ``filaments``,
    repeating their first value where fabgen gives fewer.
    """
    data = orca_defaults()
    vectors = set(data["vector_keys"])
    settings = dict(data["settings"])
    filament_keys = set(data.get("filament_keys", ()))
    for key, value in overrides.items():
        settings[key] = _as_orca(key, value, vectors)
    for key in filament_keys & vectors:
        values = list(settings[key])
        if values and len(values) < filaments:
            settings[key] = values + [values[0]] * (filaments - len(values))
    colours = list(settings.get("filament_colour", ["#F2754E"]))
    settings["filament_colour"] = (colours + [colours[-1]] * filaments)[:filaments]
    settings["flush_volumes_matrix"] = ["0" if i == j else "280" for i in range(filaments) for j in range(filaments)]
    settings["flush_volumes_vector"] = ["140"] * (2 * filaments)
    settings.update({
        "name": "project_settings", "from": "project", "version": data["slic3r_version"],
        "print_settings_id": f"fabgen {plate_name}", "printer_settings_id": "",
        "filament_settings_id": [f"fabgen {plate_name} {i + 1}" for i in range(filaments)],
        "filament_ids": [""] * filaments,
        "inherits_group": [""] * (filaments + 2), "different_settings_to_system": [""] * (filaments + 2),
    })
    return settings


def _ids(items: Sequence[PlateItem]) -> list[tuple[int, list[int], int]]:
    """Per item: its part's mesh object id, its modifiers' ids, and the id of the object over them."""
    out, next_id = [], 1
    for item in items:
        body = next_id
        modifiers = list(range(body + 1, body + 1 + len(item.modifiers)))
        top = body + 1 + len(item.modifiers)
        out.append((body, modifiers, top))
        next_id = top + 1
    return out


def build_object_ids(items: Sequence[PlateItem]) -> tuple[int, ...]:
    """The id of each item's object of components (its build item's ``objectid``)."""
    return tuple(top for _, _, top in _ids(items))


def _model(items: Sequence[PlateItem], ids, plate_name: str, cura: Mapping[str, str]) -> str:
    data = orca_defaults()
    metadata = {"Application": f"BambuStudio-{data['slic3r_version']}", "BambuStudio:3mfVersion": "1",
                "Copyright": "", "CreationDate": "", "Description": "Made with fabgen", "Designer": "",
                "DesignerCover": "", "DesignerUserId": "", "License": "", "ModificationDate": "", "Origin": "",
                "Title": plate_name}
    parts = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<model unit="millimeter" xml:lang="en-US" xmlns="{CORE_NS}" xmlns:BambuStudio="{BAMBU_NS}" '
             f'xmlns:cura="{CURA_NS}">']
    for key in sorted(metadata):  # Orca keeps its metadata in a std::map: sorted, OrcaSlicer after Application
        parts.append(f' <metadata name="{key}">{escape(metadata[key])}</metadata>')
        if key == "Application":
            parts.append(f' <metadata name="OrcaSlicer">{escape(data["orcaslicer_version"])}</metadata>')
    parts.append(" <resources>")
    for item, (body, modifier_ids, top) in zip(items, ids):
        meshes = [(body, item.name, item.vertices_mm, item.faces,
                   {**cura, **slicer_settings(item.settings, "cura", "object")})]
        meshes += [(mid, m.name, m.vertices_mm, m.faces, slicer_settings(m.intent, "cura", "volume"))
                   for mid, m in zip(modifier_ids, item.modifiers)]
        for object_id, name, vertices, faces, settings in meshes:
            parts.append(f'  <object id="{object_id}" name={_attr(name)} type="model">')
            parts += cura_metadata(settings)
            parts.append(mesh_xml(vertices, faces))
            parts.append("  </object>")
        parts.append(f'  <object id="{top}" name={_attr(item.name)} type="model">')
        parts.append("   <components>")
        parts += [f'    <component objectid="{object_id}" transform="{format_transform(np.eye(4))}"/>'
                  for object_id in [body, *modifier_ids]]
        parts += ["   </components>", "  </object>"]
    parts += [" </resources>", " <build>"]
    parts += [f'  <item objectid="{top}" transform="{format_transform(item.transform)}" printable="1"/>'
              for item, (_, _, top) in zip(items, ids)]
    parts += [" </build>", "</model>", ""]
    return "\n".join(parts)


def _model_config(items: Sequence[PlateItem], ids, thumbnail: bool) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<config>"]
    for item, (body, modifier_ids, top) in zip(items, ids):
        lines.append(f'  <object id="{top}">')
        lines += orca_metadata({"name": item.name, **slicer_settings(item.settings, "orcaslicer")}, "    ")
        parts = [(body, "normal_part", item.name, {})]
        parts += [(mid, "modifier_part", m.name, slicer_settings(m.intent, "orcaslicer", "volume"))
                  for mid, m in zip(modifier_ids, item.modifiers)]
        for part_id, subtype, name, settings in parts:
            lines.append(f'    <part id="{part_id}" subtype="{subtype}">')
            lines += orca_metadata({"name": name, "matrix": IDENTITY_MATRIX, **settings}, "      ")
            lines.append("    </part>")
        lines.append("  </object>")
    lines += ["  <plate>", *orca_metadata({"plater_id": "1", "plater_name": "", "locked": "false"}, "    ")]
    if thumbnail:
        lines += orca_metadata({"thumbnail_file": PLATE_THUMBNAIL_PATH}, "    ")
    for index, (_, _, top) in enumerate(ids):
        lines += ["    <model_instance>",
                  *orca_metadata({"object_id": str(top), "instance_id": "0", "identify_id": str(index + 1)}, "      "),
                  "    </model_instance>"]
    lines += ["  </plate>", "</config>", ""]
    return "\n".join(lines)


def _relationships(thumbnail: bool) -> str:
    rels = [f' <Relationship Target="/{MODEL_PATH}" Id="rel-1" Type="{MODEL_REL_TYPE}"/>']
    if thumbnail:
        rels += [f' <Relationship Target="/{PLATE_THUMBNAIL_PATH}" Id="rel-2" Type="{THUMBNAIL_REL_TYPE}"/>',
                 f' <Relationship Target="/{PLATE_THUMBNAIL_PATH}" Id="rel-4" '
                 f'Type="{BAMBU_NS}/cover-thumbnail-middle"/>',
                 f' <Relationship Target="/{PLATE_THUMBNAIL_SMALL_PATH}" Id="rel-5" '
                 f'Type="{BAMBU_NS}/cover-thumbnail-small"/>']
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">\n'
            + "\n".join(rels) + "\n</Relationships>\n")


def filament_count(items: Sequence[PlateItem]) -> int:
    """Filaments the plate uses: the highest extruder any object or modifier asks for (at least 1)."""
    extruders = [item.settings.extruder for item in items] + [m.intent.extruder for item in items
                                                              for m in item.modifiers]
    return max([e for e in extruders if e is not None] + [1])


def components_entries(items: Sequence[PlateItem], plate_name: str, config: Mapping[str, Mapping[str, str]], *,
                       thumbnail: bool, bed_mm: tuple[float, float]) -> list[tuple[str, str | bytes]]:
    """The package parts of the ``components`` layout (without ``[Content_Types].xml``)."""
    if not items:
        raise ExportError(f"plate {plate_name!r}: no objects")
    ids = _ids(items)
    entries: list[tuple[str, str | bytes]] = [
        ("_rels/.rels", _relationships(thumbnail)),
        (MODEL_PATH, _model(items, ids, plate_name, config.get("cura", {}))),
        (ORCA_MODEL_CONFIG_PATH, _model_config(items, ids, thumbnail)),
        (ORCA_PROJECT_CONFIG_PATH, orca_project_config(
            project_settings(config.get("orcaslicer", {}), plate_name=plate_name, filaments=filament_count(items))))]
    if thumbnail:
        from fabgen.export.png import plate_thumbnail

        entries += [(PLATE_THUMBNAIL_PATH, plate_thumbnail(items, bed_mm, 256)),
                    (PLATE_THUMBNAIL_SMALL_PATH, plate_thumbnail(items, bed_mm, 128))]
    return entries

"""Write fabgen/export/data/orca_project_settings.json: every key OrcaSlicer's 3MF export writes, with its default.

    python scripts/orca_project_settings.py /path/to/OrcaSlicer [commit]

Reads an OrcaSlicer source checkout (no build). What Orca writes to
``Metadata/project_settings.config`` is ``PresetBundle::full_fff_config()``
saved by ``ConfigBase::save_to_json`` (``bbs_3mf.cpp``
``_add_project_config_file_to_archive``):

- every option of ``FullPrintConfig`` (``PrintConfig.hpp``: PrintObjectConfig,
  PrintRegionConfig, MachineEnvelopeConfig, GCodeConfig, PrintConfig) and of
  the print, filament, machine-limit and printer presets (``Preset.cpp``
  ``s_Preset_*_options`` and the extruder keys), and the project options
  (``PresetBundle.cpp`` ``s_project_options``);
- less what ``full_fff_config`` erases (``compatible_*``, ``inherits``),
  plus ``print_settings_id``, ``filament_settings_id``, ``printer_settings_id``,
  ``filament_ids``, ``printer_technology``, ``inherits_group`` and
  ``different_settings_to_system``;
- headed by ``version``, ``name`` (``project_settings``) and ``from`` (``project``).

Each value is the option's default (``PrintConfig.cpp`` ``set_default_value``)
in Orca's JSON form: a string for a scalar, a list of strings for a vector,
``"nil"`` for the nullable filament overrides (Orca's filament presets null
them). Defaults that are not literals are listed in ``unparsed`` and written
as the values fabgen sets or Orca's own files show for them (see ``_BY_HAND``).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "fabgen" / "export" / "data" / "orca_project_settings.json"
VECTOR_TYPES = {"Floats", "Ints", "Bools", "Strings", "Percents", "FloatsOrPercents", "Points", "EnumsGeneric",
                "FloatsNullable", "IntsNullable", "BoolsNullable", "PercentsNullable", "FloatsOrPercentsNullable",
                "EnumsGenericNullable", "StringsNullable"}
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?f?"
_BY_HAND = {}
"""Defaults computed in code, not written as literals (none needed at the commit this was run on)."""


def _strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def _strings(text: str, start: str) -> list[str]:
    match = re.search(re.escape(start) + r"\s*\{(.*?)\};", text, re.S)
    if not match:
        raise SystemExit(f"not found: {start}")
    return re.findall(r'"([^"]+)"', _strip_comments(match[1]))


def class_options(hpp: str) -> dict[str, dict[str, str]]:
    """Option name -> type name per ``PRINT_CONFIG_CLASS_*DEFINE`` block of PrintConfig.hpp."""
    classes = {}
    starts = list(re.finditer(r"PRINT_CONFIG_CLASS_(?:DERIVED_)?DEFINE0?\(\s*(\w+)\s*,", hpp))
    for i, match in enumerate(starts):
        body = hpp[match.end(): starts[i + 1].start() if i + 1 < len(starts) else len(hpp)]
        body = _strip_comments(body)
        classes[match[1]] = {name: kind for kind, name in
                             re.findall(r"\(\(\s*ConfigOption([\w<>]+)\s*,\s*(\w+)\s*\)\)", body)}
    return classes


def _num(text: str) -> str:
    value = float(text.rstrip("f"))
    return str(int(value)) if value.is_integer() else repr(value)


def _enum_maps(cpp: str) -> dict[str, dict[str, str]]:
    maps = {}
    for name, body in re.findall(r"t_config_enum_values\s+s_keys_map_(\w+)\s*(?:=\s*)?\{(.*?)\};", cpp, re.S):
        for key, enumerator in re.findall(r'\{\s*"([^"]+)"\s*,\s*([^}]+?)\s*\}', body):
            enumerator = re.sub(r"^int\((.*)\)$", r"\1", enumerator.strip())
            maps.setdefault(name, {})[enumerator.split("::")[-1]] = key
    return maps


def _value(kind: str, args: str, maps: dict, enum_type: str | None = None):
    """One ``ConfigOption<kind>(args)`` default in Orca's JSON form, or raise ValueError."""
    base = kind.replace("Nullable", "")
    args = args.replace("(int)", "")
    text = re.sub(r'\bL\(\s*("(?:[^"\\]|\\.)*")\s*\)', r"\1", args.strip())
    text = re.sub(r'"\s*\n\s*"', "", text)
    if text.startswith(("(", "{")) and text.endswith((")", "}")) and base not in ("Points",):
        inner = text[1:-1].strip()
    else:
        inner = text
    vector = base in VECTOR_TYPES
    if base.startswith("Enum<"):
        enum = base[5:-1]
        key = maps.get(enum, {}).get(inner.split("::")[-1].strip())
        if key is None:
            raise ValueError(f"enum {enum} {inner}")
        return key
    if base == "String":
        if inner == "":
            return ""
        match = re.fullmatch(r'"((?:[^"\\]|\\.)*)"', inner)
        if not match:
            raise ValueError(inner)
        return bytes(match[1], "utf-8").decode("unicode_escape")
    if base == "Bool":
        if inner in ("true", "false", "1", "0"):
            return "1" if inner in ("true", "1") else "0"
        raise ValueError(inner)
    if base in ("Float", "Int"):
        if re.fullmatch(_NUM, inner):
            return _num(inner)
        raise ValueError(inner)
    if base == "Percent":
        if re.fullmatch(_NUM, inner):
            return _num(inner) + "%"
        raise ValueError(inner)
    if base == "FloatOrPercent":
        match = re.fullmatch(rf"({_NUM})\s*,\s*(true|false)", inner)
        if match:
            return _num(match[1]) + ("%" if match[2] == "true" else "")
        raise ValueError(inner)
    if base == "Point":
        match = re.fullmatch(rf"Vec2d\(\s*({_NUM})\s*,\s*({_NUM})\s*\)", inner)
        if match:
            return f"{_num(match[1])}x{_num(match[2])}"
        raise ValueError(inner)
    if base == "Points":
        points = re.findall(rf"Vec2d\(\s*({_NUM})\s*,\s*({_NUM})\s*\)", inner)
        if not points and inner.strip("{}() "):
            raise ValueError(inner)
        return [f"{_num(x)}x{_num(y)}" for x, y in points]
    if vector:
        inner = inner.strip()
        if inner.startswith("{") and inner.endswith("}"):
            inner = inner[1:-1]
        items = [x.strip() for x in re.split(r",(?=(?:[^\"]*\"[^\"]*\")*[^\"]*$)", inner) if x.strip()]
        out = []
        for item in items:
            if base == "Strings":
                match = re.fullmatch(r'"((?:[^"\\]|\\.)*)"', item)
                if not match:
                    raise ValueError(item)
                out.append(bytes(match[1], "utf-8").decode("unicode_escape"))
            elif base == "Bools":
                if item not in ("true", "false"):
                    raise ValueError(item)
                out.append("1" if item == "true" else "0")
            elif base == "EnumsGeneric":
                enum, _, enumerator = item.replace(" ", "").rpartition("::")
                key = maps.get(enum.split("::")[-1] or enum_type or "", {}).get(enumerator)
                if key is None:
                    raise ValueError(item)
                out.append(key)
            elif base == "FloatsOrPercents":
                match = re.fullmatch(rf"FloatOrPercent\s*[{{(]\s*({_NUM})\s*,\s*(true|false)\s*[}})]", item)
                if not match:
                    raise ValueError(item)
                out.append(_num(match[1]) + ("%" if match[2] == "true" else ""))
            elif re.fullmatch(_NUM, item):
                out.append(_num(item) + ("%" if base == "Percents" else ""))
            else:
                raise ValueError(item)
        return out
    raise ValueError(f"type {kind}")


def enum_values(cpp: str) -> dict[str, list[str]]:
    """The values each enum option accepts (its ``enum_keys_map``)."""
    maps = _enum_maps(cpp)
    out = {}
    starts = [(m.start(), m[1]) for m in re.finditer(r'this->add(?:_nullable)?\(\s*"([A-Za-z0-9_]+)"', cpp)]
    for i, (position, key) in enumerate(starts):
        chunk = cpp[position: starts[i + 1][0] if i + 1 < len(starts) else len(cpp)]
        match = re.search(r"ConfigOptionEnum<(\w+)>::get_enum_values", chunk)
        if match and match[1] in maps:
            out[key] = sorted(maps[match[1]].values())
    return out


def defaults(cpp: str, hpp: str) -> tuple[dict, dict]:
    maps = _enum_maps(cpp)
    constants = dict(re.findall(r"#define\s+(\w+)\s+(" + _NUM + r")\b", hpp + cpp))
    out, unparsed = {}, {}
    starts = [(m.start(), m[1], m[2]) for m in
              re.finditer(r'this->add(_nullable)?\(\s*"([A-Za-z0-9_]+)"', cpp)]
    for i, (position, nullable, key) in enumerate(starts):
        chunk = cpp[position: starts[i + 1][0] if i + 1 < len(starts) else len(cpp)]
        match = re.search(r"set_default_value\(\s*new\s+ConfigOption([\w<>]+)\s*(\(.*?\)|\{.*?\})\s*\)\s*;", chunk, re.S)
        if nullable:
            out[key] = ["nil"]
            continue
        if not match:
            unparsed[key] = "no literal default"
            continue
        args = match[2]
        for name, value in constants.items():
            args = re.sub(rf"\b{name}\b", value, args)
        enum_type = re.search(r"ConfigOptionEnum<(\w+)>::get_enum_values", chunk)
        try:
            out[key] = _value(match[1], args, maps, enum_type[1] if enum_type else None)
        except ValueError as error:
            unparsed[key] = f"{match[1]}{match[2][:80]}: {error}"
    # the filament overrides of the printer's retraction, declared in a loop over the printer keys
    loop = re.search(r'for \(const char \*opt_key : \{(.*?)\}\)\s*\{\s*auto it_opt = options\.find\(opt_key\);'
                     r'.*?add_nullable\(std::string\("filament_"\)', cpp, re.S)
    if loop:
        for key in re.findall(r'"([a-z0-9_]+)"', _strip_comments(loop[1])):
            out[f"filament_{key}"] = ["nil"]
    # machine limits: a loop over an axes table { "x", { feedrates }, { accelerations }, { jerks } }
    pair = rf"\{{\s*({_NUM})\s*,\s*({_NUM})\s*\}}"
    for axis, *values in re.findall(rf'\{{\s*"([xyze])"\s*,\s*{pair}\s*,\s*{pair}\s*,\s*{pair}\s*\}}', cpp):
        for j, name in enumerate(("machine_max_speed_", "machine_max_acceleration_", "machine_max_jerk_")):
            out[name + axis] = [_num(values[2 * j]), _num(values[2 * j + 1])]
            unparsed.pop(name + axis, None)
    return out, unparsed


def main(root: Path, commit: str) -> None:
    def read(path: str) -> str:
        return (root / path).read_text(encoding="utf-8")

    hpp, cpp = read("src/libslic3r/PrintConfig.hpp"), read("src/libslic3r/PrintConfig.cpp")
    preset, bundle = read("src/libslic3r/Preset.cpp"), read("src/libslic3r/PresetBundle.cpp")
    classes = class_options(hpp)
    full = {}
    for name in ("PrintObjectConfig", "PrintRegionConfig", "MachineEnvelopeConfig", "GCodeConfig", "PrintConfig"):
        full.update(classes[name])
    keys = set(full)
    filament_keys = _strings(preset, "static std::vector<std::string> s_Preset_filament_options")
    for start in ("static std::vector<std::string> s_Preset_print_options",
                  "static std::vector<std::string> s_Preset_filament_options",
                  "static std::vector<std::string> s_Preset_machine_limits_options",
                  "static std::vector<std::string> s_Preset_printer_options"):
        keys.update(_strings(preset, start))
    keys.update(_strings(cpp, "m_extruder_option_keys ="))
    keys.update(_strings(bundle, "static std::vector<std::string> s_project_options"))
    keys -= {"compatible_prints", "compatible_prints_condition", "compatible_printers",
             "compatible_printers_condition", "inherits", "different_settings_to_system"}
    values, unparsed = defaults(cpp, hpp)
    # a key without a definition (a legacy member or list entry) is not in any config Orca builds
    legacy = sorted(keys - set(values) - set(unparsed))
    keys -= set(legacy)
    settings = {}
    for key in sorted(keys):
        if key in values:
            settings[key] = values[key]
        elif key in _BY_HAND:
            settings[key] = _BY_HAND[key]
    settings.update({"print_settings_id": "", "filament_settings_id": [""], "printer_settings_id": "",
                     "filament_ids": [""], "printer_technology": "FFF",
                     # written when any preset inherits a system one; Bambu Studio's own files always have them
                     "inherits_group": [""], "different_settings_to_system": [""]})
    version = re.search(r'set\(SLIC3R_VERSION "([^"]+)"\)', read("version.inc"))[1]
    orca = re.search(r'set\(SoftFever_VERSION "([^"]+)"\)', read("version.inc"))[1]
    missing = sorted(keys - set(settings))
    vectors = sorted(k for k in settings if isinstance(settings[k], list))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({
        "source": f"OrcaSlicer/OrcaSlicer @ {commit} (OrcaSlicer {orca}, SLIC3R_VERSION {version}): "
                  "src/libslic3r/{PrintConfig.hpp,PrintConfig.cpp,Preset.cpp,PresetBundle.cpp}",
        "slic3r_version": version, "orcaslicer_version": orca,
        "settings": settings, "vector_keys": vectors,
        "filament_keys": sorted(k for k in filament_keys if k in settings),
        "enum_values": {k: v for k, v in sorted(enum_values(cpp).items()) if k in settings},
        "without_a_literal_default": missing, "declared_but_not_defined": legacy,
    }, indent=1, ensure_ascii=False, sort_keys=False) + "\n")
    print(f"{len(settings)} keys ({len(vectors)} vectors), {len(missing)} without a literal default -> {OUT}")
    if missing:
        print("  " + " ".join(missing))


if __name__ == "__main__":
    source = Path(sys.argv[1])
    revision = sys.argv[2] if len(sys.argv) > 2 else subprocess.run(
        ["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    main(source, revision)

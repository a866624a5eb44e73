"""The manifest's one conversion to and from JSON, generic over its records.

:func:`manifest_json` writes a :class:`FingerManifest` as plain data (bytes:
:func:`fabgen.export.jsondoc.export_json`); :func:`read_manifest` reads it
back, driven by the records' type hints, and raises
:class:`~fabgen.errors.ManifestError` with one line naming the file and the
field path. A part's shape is tagged ``"kind": "link" | "flexure"``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
from collections.abc import Mapping
from enum import Enum
from functools import lru_cache
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from fabgen.enums import PartRole, Side
from fabgen.errors import FabgenError, ManifestError
from fabgen.geometry.shapes import FlexureShape, LinkShape
from fabgen.manifest.records import FingerManifest

MANIFEST_VERSION = 5
"""Version of the manifest's layout, written as ``fabgen_manifest``."""

SHAPE_KINDS: dict[str, type] = {"link": LinkShape, "flexure": FlexureShape}
_KIND_OF = {cls: kind for kind, cls in SHAPE_KINDS.items()}
_TAG = "kind"


def to_json(value: Any) -> Any:
    """A record as plain JSON data: objects in field order, enums as their text, tuples as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        document = {_TAG: _KIND_OF[type(value)]} if type(value) in _KIND_OF else {}
        document.update({f.name: to_json(getattr(value, f.name)) for f in dataclasses.fields(value)})
        return document
    if isinstance(value, Side):
        return value.label
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, Mapping):
        if all(type(k) is str and type(v) is str for k, v in value.items()):
            return dict(value)  # slicer settings, the common case
        return {str(to_json(k)): to_json(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [to_json(v) for v in value]
    return value


def manifest_json(manifest: FingerManifest) -> dict:
    """The manifest document (bytes: :func:`fabgen.export.jsondoc.export_json`)."""
    return {"fabgen_manifest": MANIFEST_VERSION, **to_json(manifest)}


# ---------------------------------------------------------------- from JSON

class _Bad(Exception):
    """A field of the document that cannot be read: where, and why."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason


def _at(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _got(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if value is None or isinstance(value, bool):
        return json.dumps(value)
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:36]}...{text[-1]}"


_NAMES = {float: ("a number", "numbers"), int: ("an integer", "integers"), str: ("text", "texts"),
          bool: ("true or false", "true or false values")}


def _expected(hint: Any, plural: bool = False) -> str:
    """What a type looks like in JSON, for messages: ``a list of 4 lists of 4 numbers``."""
    args = get_args(hint)
    if get_origin(hint) is tuple and args[-1] is not Ellipsis:
        items = {_expected(a, plural=True) for a in args}
        text = f"list{'s' * plural} of {len(args)} {items.pop() if len(items) == 1 else 'values'}"
    elif get_origin(hint) is tuple:
        text = "lists" if plural else "list"
    else:
        return _NAMES.get(hint, ("an object", "objects"))[plural]
    return text if plural else f"a {text}"


@lru_cache(maxsize=None)
def _hints(cls: type) -> dict[str, Any]:
    return get_type_hints(cls)


def _record(cls: type, value: Any, path: str) -> Any:
    if not isinstance(value, dict):
        raise _Bad(path, f"must be an object, got {_got(value)}")
    hints = _hints(cls)
    extra = [key for key in value if key not in hints and not (key == _TAG and cls in _KIND_OF)]
    if extra:
        raise _Bad(_at(path, extra[0]), "unknown field")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in value:
            kwargs[f.name] = _decode(hints[f.name], value[f.name], _at(path, f.name))
        elif f.default is dataclasses.MISSING:
            raise _Bad(_at(path, f.name), "missing")
    try:
        return cls(**kwargs)
    except FabgenError as error:  # a shape's own checks (LinkShape reports every problem)
        raise _Bad(path, str(error)) from None


def _tagged(options: tuple[type, ...], value: Any, path: str) -> Any:
    if not isinstance(value, dict):
        raise _Bad(path, f"must be an object, got {_got(value)}")
    kinds = {_KIND_OF[cls]: cls for cls in options}
    if _TAG not in value:
        raise _Bad(_at(path, _TAG), "missing")
    tag = value[_TAG]
    if not isinstance(tag, str) or tag not in kinds:
        raise _Bad(_at(path, _TAG), f"must be one of {', '.join(sorted(kinds))}, got {_got(tag)}")
    return _record(kinds[tag], value, path)


def _sequence(hint: Any, value: Any, path: str) -> tuple:
    args = get_args(hint)
    if not isinstance(value, list):
        raise _Bad(path, f"must be {_expected(hint)}, got {_got(value)}")
    if len(args) == 2 and args[1] is Ellipsis:
        if args[0] is float and all(type(v) in (int, float) and math.isfinite(v) for v in value):
            return tuple(float(v) for v in value)  # the common case, without a path per element
        return tuple(_decode(args[0], v, _at(path, i)) for i, v in enumerate(value))
    if len(value) != len(args):
        raise _Bad(path, f"must be {_expected(hint)}, got {_got(value)}")
    return tuple(_decode(a, v, _at(path, i)) for i, (a, v) in enumerate(zip(args, value)))


def _scalar(hint: Any, value: Any, path: str) -> Any:
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        if math.isfinite(value):
            return float(value)
    elif hint is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    elif hint in (str, bool) and isinstance(value, hint):
        return value
    raise _Bad(path, f"must be {_expected(hint)}, got {_got(value)}")


def _choice(hint: Any, value: Any, path: str) -> Any:
    if hint is Side:
        by_text = {side.label: side for side in Side}
    elif get_origin(hint) is Literal:
        by_text = {v: v for v in get_args(hint)}
    else:
        by_text = {member.value: member for member in hint}
    if isinstance(value, str) and value in by_text:
        return by_text[value]
    raise _Bad(path, f"must be one of {', '.join(by_text)}, got {_got(value)}")


def _decode(hint: Any, value: Any, path: str) -> Any:
    """``value`` (plain JSON data) as type ``hint``; :class:`_Bad` names the first field that is not."""
    origin = get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return _record(hint, value, path)
    if origin in (Union, types.UnionType):
        options = tuple(a for a in get_args(hint) if a is not type(None))
        if value is None and len(options) < len(get_args(hint)):
            return None
        return _decode(options[0], value, path) if len(options) == 1 else _tagged(options, value, path)
    if origin is tuple:
        return _sequence(hint, value, path)
    if origin is Mapping:
        key_type, value_type = get_args(hint)
        if not isinstance(value, dict):
            raise _Bad(path, f"must be an object, got {_got(value)}")
        if key_type is str and value_type is str and all(type(k) is str and type(v) is str for k, v in value.items()):
            return types.MappingProxyType(dict(value))  # slicer settings, the common case, without a path per key
        return types.MappingProxyType({_decode(key_type, k, _at(path, k)): _decode(value_type, v, _at(path, k))
                                       for k, v in value.items()})
    if origin is Literal or (isinstance(hint, type) and issubclass(hint, Enum)):
        return _choice(hint, value, path)
    return _scalar(hint, value, path)


def _consistent(m: FingerManifest) -> None:
    """What the checks and the report index by: one joint per module, every part, every sample."""
    n = m.modules
    if len(m.joints) != n:
        raise _Bad("joints", f"must list {n} joints (modules), got {len(m.joints)}")
    for i, joint in enumerate(m.joints):
        if joint.index != i + 1:
            raise _Bad(f"joints[{i}].index", f"must be {i + 1} (joints in order from 1), got {joint.index}")
    for role, shape, wanted, found in (
            ("link", LinkShape, list(range(n + 1)), m.link_parts),
            ("flexure", FlexureShape, list(range(1, n + 1)), m.flexure_parts)):
        if [p.module for p in found] != wanted:
            raise _Bad("parts", f"must hold one {role} per module {wanted[0]} to {n}, got modules "
                       f"{[p.module for p in found]}")
        for part in found:
            where = f"parts[{m.parts.index(part)}]"
            role_here = PartRole.FLEXURE if shape is FlexureShape else \
                PartRole.BASE if part.module == 0 else PartRole.TIP if part.module == n else PartRole.LINK
            if part.role is not role_here:
                raise _Bad(f"{where}.role", f"module {part.module} must be {role_here}, got {part.role}")
            if not isinstance(part.shape, shape) or (shape is LinkShape) != (part.tendon_route_mm is not None):
                raise _Bad(f"{where}.shape", f"a {part.role} needs a {role} shape"
                           " (and a tendon route exactly when it is a link)")
    coupons = [p for p in m.parts if p.role is PartRole.COUPON]
    if coupons and sorted(type(p.shape).__name__ for p in coupons) != ["FlexureShape", "LinkShape"]:
        raise _Bad("parts", "the fit coupon must be one pocket block (a link shape) and one tab (a flexure shape)")
    if len(m.play.per_joint_rad) != n:
        raise _Bad("play.per_joint_rad", f"must have {n} values (one per joint), got {len(m.play.per_joint_rad)}")
    p = m.prediction
    samples = len(p.force_n)
    for name in ("target_fingertip_mm", "fingertip_mm", "error_mm", "designed_fingertip_mm",
                 "designed_error_mm", "joint_angles_rad", "extending_fingertip_mm",
                 "extending_error_mm"):
        if len(getattr(p, name)) != samples:
            raise _Bad(f"prediction.{name}", f"must have {samples} samples (as force_n), got {len(getattr(p, name))}")
    for name in ("joint_angles_rad", "per_sample_stiffness_nmm_per_rad"):
        for k, row in enumerate(getattr(p, name)):
            if len(row) != n:
                raise _Bad(f"prediction.{name}[{k}]", f"must have {n} values (one per joint), got {len(row)}")


def _version(document: dict, name: str) -> None:
    version = document.get("fabgen_manifest")
    if version is not None and (isinstance(version, bool) or not isinstance(version, int)):
        raise ManifestError(f"{name}: fabgen_manifest: must be an integer, got {_got(version)}")
    if version == MANIFEST_VERSION:
        return
    if version is not None and version > MANIFEST_VERSION:
        raise ManifestError(f"{name}: written by a newer fabgen (manifest version {version}); "
                            f"this fabgen reads version {MANIFEST_VERSION}")
    which = "no manifest version" if version is None else f"manifest version {version}"
    raise ManifestError(f"{name}: written by an older fabgen ({which}); rebuild with fabgen build")


def _no_constants(text: str) -> None:
    raise ValueError(f"{text} is not a number JSON allows")


def read_manifest(data: bytes, name: str = "manifest.json") -> FingerManifest:
    """The records of a ``manifest.json``; :class:`ManifestError` names ``name`` and the bad field.

    The records are frozen all through (tuples, read-only mappings), so the last few manifests
    read are kept by their bytes: a build reads each one it writes twice (the stage returns
    the manifest as written, and the checks read the file), 0.03 s a finger (measured).
    """
    data = bytes(data)
    return _kept_manifest(data, name) if len(data) <= KEPT_MANIFEST_BYTES else _read_manifest(data, name)


#: a manifest is kept (16 at most) only up to this size: a 50-module finger's is 1.7 MB
KEPT_MANIFEST_BYTES = 4 << 20


@lru_cache(maxsize=16)
def _kept_manifest(data: bytes, name: str) -> FingerManifest:
    return _read_manifest(data, name)


def _read_manifest(data: bytes, name: str) -> FingerManifest:
    try:
        document = json.loads(data.decode("utf-8"), parse_constant=_no_constants)
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        raise ManifestError(f"{name}: not a fabgen manifest ({error})") from None
    if not isinstance(document, dict):
        raise ManifestError(f"{name}: not a fabgen manifest (a JSON {type(document).__name__}, not an object)")
    _version(document, name)
    body = {key: value for key, value in document.items() if key != "fabgen_manifest"}
    try:
        manifest = _record(FingerManifest, body, "")
        _consistent(manifest)
    except _Bad as bad:
        raise ManifestError(f"{name}: {bad.path}: {bad.reason}") from None
    return manifest


def record_fields(cls: type = FingerManifest, prefix: str = "") -> tuple[str, ...]:
    """Every field path of the manifest (``joints[].infill_pct``), for its documentation."""
    out = []
    for f in dataclasses.fields(cls):
        hint, path = _hints(cls)[f.name], _at(prefix, f.name)
        while get_origin(hint) in (Union, types.UnionType) and type(None) in get_args(hint):
            hint = next(a for a in get_args(hint) if a is not type(None))
        if get_origin(hint) is tuple and get_args(hint)[-1] is Ellipsis \
                and dataclasses.is_dataclass(get_args(hint)[0]):
            hint, path = get_args(hint)[0], f"{path}[]"
        options = get_args(hint) if get_origin(hint) is Union else (hint,)
        records = [o for o in options if dataclasses.is_dataclass(o)]
        if not records:
            out.append(path)
        if len(records) > 1:
            out.append(_at(path, _TAG))
        for record in records:
            out += [p for p in record_fields(record, path) if p not in out]
    return tuple(out)

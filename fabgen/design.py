"""design.yaml, version 1: read once into frozen, validated records.

This is the only module that parses YAML. Every field is checked on load; a bad
one raises :class:`~fabgen.errors.DesignError` whose message names the field
by its path, e.g. ``fingers[0].module.flexure.thickness_mm: must be > 0, got -2``.

The file (lengths in mm, forces in N, angles in rad)::

    fabgen: 1
    name: soft-sixthfinger
    checks: {min_wall_mm: 0.8}     # printability limits that build and validate enforce
    module:                        # defaults for every module
      flexure: {length_mm: 13, thickness_mm: 2.5, width_mm: 21, tab_mm: 4}
      link:    {length_mm: 14, height_mm: 16, width_mm: 25, pocket_clearance_mm: 0.15}
      tendon:  {offset_mm: 6, diameter_mm: 1.0, clearance_mm: 0.3, chamfer_mm: 0.4}
    material:
      flexure: tpu-table1          # built-in table, or a path to a CSV table
      mapping: pchip               # pchip | linear | proportional
      infill_step_pct: 1
    fingers:
      - name: sixth
        modules: 7                 # or a list of per-module overrides: [{}, {link: {length_mm: 16}}, ...]
        module: {...}              # optional overrides for this finger's modules
        routing: auto              # auto | straight | switched, or a list per joint
        tendon_model: exact        # exact: eqs. (10)-(11); linear: eq. (12)
        actuation: {max_force_n: 1.0, scale: fit-material}   # or scale: fixed-force
        target:
          joint_trajectory: first-synergy.csv   # rows f_n, q1..qn; path relative to the design file
          # or fingertip_trajectory: tip.csv    # rows f_n, x_mm, y_mm[, phi_rad], or an inline list
        design_method: fit         # fingertip targets: fit (default) | paper
        match: points              # fit: points (default) | path
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DesignError
from .materials import BUILTIN_TABLES, MAPPINGS, MaterialTable, builtin_table, parse_table

FORMAT_VERSION = 1
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
ROUTINGS = ("auto", "straight", "switched")
TENDON_MODELS = ("exact", "linear")
SCALES = ("fit-material", "fixed-force")
DESIGN_METHODS = ("fit", "paper")
MATCHES = ("points", "path")
#: how far the first fingertip sample may be from the straight finger's tip, mm
REST_TIP_TOLERANCE_MM = 0.01


@dataclass(frozen=True)
class FlexureSpec:
    """TPU flexure: free bending length, thickness, width, and the tab in each link pocket."""

    length_mm: float = 13.0
    thickness_mm: float = 2.5
    width_mm: float = 21.0
    tab_mm: float = 4.0


@dataclass(frozen=True)
class LinkSpec:
    """ABS link: length (between the flexures it joins), height (bending direction), width."""

    length_mm: float = 14.0
    height_mm: float = 16.0
    width_mm: float = 25.0
    pocket_clearance_mm: float = 0.15


@dataclass(frozen=True)
class TendonSpec:
    """Tendon: offset ``h`` from the flexure mid-plane (eq. 10), diameter, channel clearance."""

    offset_mm: float = 6.0
    diameter_mm: float = 1.0
    clearance_mm: float = 0.3
    chamfer_mm: float = 0.4
    anchor_diameter_mm: float = 2.2  # knot or crimp pocket in the tip link
    anchor_depth_mm: float = 3.0

    @property
    def channel_diameter_mm(self) -> float:
        return self.diameter_mm + self.clearance_mm


@dataclass(frozen=True)
class ModuleSpec:
    flexure: FlexureSpec = FlexureSpec()
    link: LinkSpec = LinkSpec()
    tendon: TendonSpec = TendonSpec()


@dataclass(frozen=True)
class MaterialSpec:
    table: MaterialTable
    mapping: str = "pchip"
    infill_step_pct: float = 1.0


@dataclass(frozen=True)
class ActuationSpec:
    scale: str = "fit-material"
    max_force_n: float | None = None


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Target samples: tendon force (N,) and joint angles (N × n); sample 0 is the rest pose."""

    source: str
    force_n: np.ndarray
    angle_rad: np.ndarray
    sha256: str = ""  # of the file's text, so a manifest pins the exact target


@dataclass(frozen=True, eq=False)
class FingertipTrajectory:
    """Target fingertip samples: force (N,), position (N × 2) in the finger frame, optional heading.

    The frame: origin on the flexure mid-plane at the distal face of the base
    link, x along the straight finger, y toward the side straight routing curls
    it; the fingertip is the distal end of the tip link. Sample 0 is the rest
    pose: the straight finger's tip, heading 0.
    """

    source: str
    force_n: np.ndarray
    xy_mm: np.ndarray
    phi_rad: np.ndarray | None
    sha256: str = ""  # of the file's text ("" for inline rows, which the design's hash covers)


@dataclass(frozen=True, eq=False)
class FingerSpec:
    name: str
    field: str  # e.g. "fingers[0]", for messages
    modules: tuple[ModuleSpec, ...]
    base_link: LinkSpec
    routing: tuple[str, ...]
    tendon_model: str
    actuation: ActuationSpec
    target: JointTrajectory | FingertipTrajectory
    design_method: str = "fit"  # fingertip targets: "fit" or "paper"
    match: str = "points"  # fit: "points" (at the target's forces) or "path" (shape only)

    @property
    def n_joints(self) -> int:
        return len(self.modules)

    @property
    def rest_fingertip_mm(self) -> tuple[float, float]:
        """Tip of the straight finger: every flexure and link length end to end."""
        return (float(sum(m.flexure.length_mm + m.link.length_mm for m in self.modules)), 0.0)


@dataclass(frozen=True, eq=False)
class Design:
    name: str
    path: Path
    sha256: str
    material: MaterialSpec
    fingers: tuple[FingerSpec, ...]
    min_wall_mm: float = 0.8  # printability: thinnest wall a part may have


# ---------------------------------------------------------------- validation helpers

def _type_name(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "text", bool: "true/false",
            type(None): "nothing"}.get(type(value), type(value).__name__)


def _mapping(value: Any, where: str, allowed: tuple[str, ...]) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise DesignError(where, f"must be a mapping, got {_type_name(value)}")
    for key in value:
        if key not in allowed:
            raise DesignError(f"{where}.{key}" if where else str(key),
                              f"unknown field; expected one of {', '.join(allowed)}")
    return value


def _number(value: Any, where: str, *, minimum: float = 0.0, strict: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(where, f"must be a number, got {_type_name(value)} {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise DesignError(where, f"must be finite, got {value!r}")
    if strict and number <= minimum:
        raise DesignError(where, f"must be > {minimum:g}, got {value:g}")
    if not strict and number < minimum:
        raise DesignError(where, f"must be >= {minimum:g}, got {value:g}")
    return number


def _choice(value: Any, where: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise DesignError(where, f"must be one of {', '.join(choices)}, got {value!r}")
    return value


def _record(cls, base, raw: Any, where: str, *, non_negative: tuple[str, ...] = ()):
    """A copy of frozen record ``base`` with the numeric fields given in ``raw`` replaced."""
    names = tuple(f.name for f in fields(cls))
    raw = _mapping(raw, where, names)
    values = {n: getattr(base, n) for n in names}
    for key, value in raw.items():
        values[key] = _number(value, f"{where}.{key}", strict=key not in non_negative)
    return cls(**values)


def _module(raw: Any, base: ModuleSpec, where: str, min_wall_mm: float) -> ModuleSpec:
    raw = _mapping(raw, where, ("flexure", "link", "tendon"))
    module = ModuleSpec(
        flexure=_record(FlexureSpec, base.flexure, raw.get("flexure"), f"{where}.flexure"),
        link=_record(LinkSpec, base.link, raw.get("link"), f"{where}.link",
                     non_negative=("pocket_clearance_mm",)),
        tendon=_record(TendonSpec, base.tendon, raw.get("tendon"), f"{where}.tendon",
                       non_negative=("clearance_mm", "chamfer_mm")),
    )
    _check_module(module, where, min_wall_mm)
    return module


def _check_module(m: ModuleSpec, where: str, min_wall_mm: float) -> None:
    """Relations between fields that the geometry needs, walls of at least ``min_wall_mm``."""
    f, k, t = m.flexure, m.link, m.tendon
    if f.width_mm + 2 * k.pocket_clearance_mm >= k.width_mm:
        raise DesignError(f"{where}.link.width_mm", (
            f"must exceed the flexure pocket ({f.width_mm:g} + 2 × {k.pocket_clearance_mm:g} mm), "
            f"got {k.width_mm:g}"))
    if f.thickness_mm / 2 + k.pocket_clearance_mm >= t.offset_mm - t.channel_diameter_mm / 2:
        raise DesignError(f"{where}.tendon.offset_mm", (
            f"the tendon channel must clear the flexure pocket: need > "
            f"{f.thickness_mm / 2 + k.pocket_clearance_mm + t.channel_diameter_mm / 2:g}, "
            f"got {t.offset_mm:g}"))
    if t.offset_mm + t.channel_diameter_mm / 2 + t.chamfer_mm >= k.height_mm / 2:
        raise DesignError(f"{where}.link.height_mm", (
            f"must leave a wall outside the tendon channel: need > "
            f"{2 * (t.offset_mm + t.channel_diameter_mm / 2 + t.chamfer_mm):g}, got {k.height_mm:g}"))
    if t.anchor_diameter_mm <= t.channel_diameter_mm:
        raise DesignError(f"{where}.tendon.anchor_diameter_mm", (
            f"must exceed the channel diameter {t.channel_diameter_mm:g}, got {t.anchor_diameter_mm:g}"))
    if t.offset_mm + t.anchor_diameter_mm / 2 >= k.height_mm / 2:
        raise DesignError(f"{where}.tendon.anchor_diameter_mm", (
            f"the anchor pocket breaks through the link: need < "
            f"{k.height_mm - 2 * t.offset_mm:g}, got {t.anchor_diameter_mm:g}"))
    if t.anchor_depth_mm >= k.length_mm:
        raise DesignError(f"{where}.tendon.anchor_depth_mm", (
            f"must be shorter than the link ({k.length_mm:g}), got {t.anchor_depth_mm:g}"))
    if k.length_mm <= 2 * (f.tab_mm + k.pocket_clearance_mm):
        raise DesignError(f"{where}.link.length_mm", (
            f"must be longer than two flexure pockets (2 × {f.tab_mm + k.pocket_clearance_mm:g} mm),"
            f" got {k.length_mm:g}"))
    walls = (
        ("link.width_mm", (k.width_mm - f.width_mm) / 2 - k.pocket_clearance_mm,
         "the wall beside the flexure pocket"),
        ("link.height_mm", k.height_mm / 2 - t.offset_mm - t.channel_diameter_mm / 2,
         "the wall outside the tendon channel"),
        ("tendon.offset_mm", t.offset_mm - t.channel_diameter_mm / 2 - t.chamfer_mm
         - f.thickness_mm / 2 - k.pocket_clearance_mm,
         "the wall between the tendon channel's mouth and the flexure pocket"),
        ("tendon.anchor_diameter_mm", k.height_mm / 2 - t.offset_mm - t.anchor_diameter_mm / 2,
         "the wall outside the tip's anchor pocket"),
    )
    for name, wall, what in walls:
        if wall < min_wall_mm:
            raise DesignError(f"{where}.{name}", (
                f"{what} is {wall:.3g} mm, thinner than checks.min_wall_mm = {min_wall_mm:g}"))


# ---------------------------------------------------------------- files

def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _read_text(path: Path, where: str) -> str:
    try:
        return path.read_text("utf-8")
    except FileNotFoundError:
        raise DesignError(where, f"file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise DesignError(where, f"cannot read {path}: {error}") from None


def _material(raw: Any, base_dir: Path) -> MaterialSpec:
    raw = _mapping(raw, "material", ("flexure", "mapping", "infill_step_pct"))
    source = raw.get("flexure", "tpu-table1")
    if not isinstance(source, str) or not source:
        raise DesignError("material.flexure", f"must be {' or '.join(BUILTIN_TABLES)} or a path")
    if source in BUILTIN_TABLES:
        table = builtin_table(source)
    else:
        path = base_dir / source
        table = parse_table(_read_text(path, "material.flexure"), path.name)
    mapping = _choice(raw.get("mapping", "pchip"), "material.mapping", MAPPINGS)
    step = _number(raw.get("infill_step_pct", 1), "material.infill_step_pct")
    if step > 50:
        raise DesignError("material.infill_step_pct", f"must be <= 50, got {step:g}")
    return MaterialSpec(table=table, mapping=mapping, infill_step_pct=step)


def _csv_rows(text: str, where: str, source: str, widths: tuple[int, ...],
              columns: str) -> list[list[float]]:
    """Numeric CSV rows of one of ``widths`` cells; a first line of names and ``#`` comments are skipped."""
    rows = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        if not rows and cells[0].lower() in ("f_n", "f", "force_n"):
            continue  # header
        if len(cells) not in widths:
            raise DesignError(where, (f"{source} line {number}: expected "
                                      f"{' or '.join(map(str, widths))} columns ({columns}), "
                                      f"got {len(cells)}"))
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise DesignError(where, f"{source} line {number}: not a number") from None
    return rows


def parse_joint_trajectory(text: str, n_joints: int, where: str, source: str) -> JointTrajectory:
    """Rows ``f_n, q1..qn`` (a header line naming the columns is allowed, ``#`` starts a comment)."""
    rows = _csv_rows(text, where, source, (n_joints + 1,), f"f_n, q1..q{n_joints}")
    data = np.array(rows, dtype=float)
    if len(rows) < 2:
        raise DesignError(where, f"{source}: needs the rest pose and at least one more sample")
    if not np.all(np.isfinite(data)):
        raise DesignError(where, f"{source}: values must be finite")
    force, angle = data[:, 0], data[:, 1:]
    if force[0] != 0.0:
        raise DesignError(where, f"{source}: the first sample is the rest pose and must have f_n = 0")
    if np.any(np.abs(angle[0]) > 1e-12):
        raise DesignError(where, (f"{source}: the rest pose is not straight (q = "
                                  f"{', '.join(f'{v:g}' for v in angle[0])}); pre-shaped fingers "
                                  "with pre-bent flexures are not supported yet"))
    if np.any(np.diff(force) <= 0):
        bad = int(np.flatnonzero(np.diff(force) <= 0)[0]) + 1
        raise DesignError(where, f"{source}: f_n must increase from sample to sample "
                                 f"(sample {bad + 1} does not)")
    force.setflags(write=False)
    angle = np.ascontiguousarray(angle)
    angle.setflags(write=False)
    return JointTrajectory(source=source, force_n=force, angle_rad=angle, sha256=_sha256(text))


def parse_fingertip_trajectory(raw: Any, where: str, base_dir: Path,
                               rest_tip_mm: tuple[float, float]) -> FingertipTrajectory:
    """A CSV file (columns ``f_n, x_mm, y_mm`` and optionally ``phi_rad``) or an inline list of rows."""
    digest = ""
    if isinstance(raw, str) and raw:
        source = raw
        text = _read_text(base_dir / raw, where)
        digest = _sha256(text)
        rows = _csv_rows(text, where, source, (3, 4), "f_n, x_mm, y_mm[, phi_rad]")
    elif isinstance(raw, list):
        source = "inline"
        rows = []
        for i, row in enumerate(raw):
            if not isinstance(row, list):
                raise DesignError(f"{where}[{i}]", f"must be a row [f_n, x_mm, y_mm(, phi_rad)], got {row!r}")
            rows.append([_number(v, f"{where}[{i}][{j}]", strict=False, minimum=-math.inf)
                         for j, v in enumerate(row)])
    else:
        raise DesignError(where, "must name a CSV file (f_n, x_mm, y_mm[, phi_rad]) or list rows")
    widths = {len(r) for r in rows}
    if len(rows) < 3:
        raise DesignError(where, f"{source}: needs the rest pose and at least two more samples")
    if len(widths) != 1 or widths.pop() not in (3, 4):
        raise DesignError(where, f"{source}: every row must have 3 (f_n, x_mm, y_mm) or 4 (and phi_rad) values")
    data = np.array(rows, dtype=float)
    if not np.all(np.isfinite(data)):
        raise DesignError(where, f"{source}: values must be finite")
    force, xy = data[:, 0], data[:, 1:3]
    phi = data[:, 3] if data.shape[1] == 4 else None
    if force[0] != 0.0:
        raise DesignError(where, f"{source}: the first sample is the rest pose and must have f_n = 0")
    distance = float(np.hypot(*(xy[0] - np.array(rest_tip_mm))))
    if distance > REST_TIP_TOLERANCE_MM or (phi is not None and abs(phi[0]) > 1e-9):
        raise DesignError(where, (
            f"{source}: the first sample must be the straight finger's tip ({rest_tip_mm[0]:g}, 0)"
            f"{' with phi 0' if phi is not None else ''}, got ({xy[0, 0]:g}, {xy[0, 1]:g}); "
            "pre-shaped fingers are not supported yet"))
    if np.any(np.diff(force) <= 0):
        bad = int(np.flatnonzero(np.diff(force) <= 0)[0]) + 1
        raise DesignError(where, f"{source}: f_n must increase from sample to sample (sample {bad + 1} does not)")
    for array in (force, xy, phi):
        if array is not None:
            array.setflags(write=False)
    return FingertipTrajectory(source=source, force_n=force, xy_mm=np.ascontiguousarray(xy),
                               phi_rad=phi, sha256=digest)


def _finger(raw: Any, index: int, defaults: ModuleSpec, base_dir: Path,
            min_wall_mm: float) -> FingerSpec:
    where = f"fingers[{index}]"
    raw = _mapping(raw, where, ("name", "modules", "module", "routing", "tendon_model",
                                "actuation", "target", "design_method", "match"))
    name = raw.get("name")
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise DesignError(f"{where}.name", f"must be a name of letters, digits, '.', '_' or '-', got {name!r}")
    finger_module = _module(raw.get("module"), defaults, f"{where}.module", min_wall_mm)
    count = raw.get("modules")
    if isinstance(count, bool) or not isinstance(count, (int, list)):
        raise DesignError(f"{where}.modules", f"must be a count or a list of modules, got {_type_name(count)}")
    overrides = [None] * count if isinstance(count, int) else count
    if not 1 <= len(overrides) <= 30:
        raise DesignError(f"{where}.modules", f"must be between 1 and 30 modules, got {len(overrides)}")
    modules = tuple(_module(o, finger_module, f"{where}.modules[{i}]", min_wall_mm)
                    for i, o in enumerate(overrides))
    n = len(modules)
    for i, m in enumerate(modules[1:], start=1):
        for key in ("thickness_mm", "width_mm", "tab_mm"):
            if getattr(m.flexure, key) != getattr(modules[0].flexure, key):
                raise DesignError(f"{where}.modules[{i}].flexure.{key}", (
                    "must be the same in every module of a finger (the links' pockets take one "
                    "flexure section); the flexure length may differ"))

    routing_raw = raw.get("routing", "auto")
    if isinstance(routing_raw, str):
        routing = (_choice(routing_raw, f"{where}.routing", ROUTINGS),) * n
    elif isinstance(routing_raw, list):
        if len(routing_raw) != n:
            raise DesignError(f"{where}.routing", f"must list {n} joints, got {len(routing_raw)}")
        routing = tuple(_choice(r, f"{where}.routing[{i}]", ROUTINGS) for i, r in enumerate(routing_raw))
    else:
        raise DesignError(f"{where}.routing", f"must be auto, straight, switched or a list, got {routing_raw!r}")

    tendon_model = _choice(raw.get("tendon_model", "exact"), f"{where}.tendon_model", TENDON_MODELS)
    act = _mapping(raw.get("actuation"), f"{where}.actuation", ("max_force_n", "scale"))
    scale = _choice(act.get("scale", "fit-material"), f"{where}.actuation.scale", SCALES)
    max_force = act.get("max_force_n")
    max_force = None if max_force is None else _number(max_force, f"{where}.actuation.max_force_n")
    if scale == "fixed-force" and max_force is None:
        raise DesignError(f"{where}.actuation.max_force_n", "required with scale: fixed-force")

    target_raw = _mapping(raw.get("target"), f"{where}.target",
                          ("joint_trajectory", "fingertip_trajectory"))
    if len(target_raw) != 1:
        raise DesignError(f"{where}.target", "must give one of joint_trajectory or fingertip_trajectory")
    spec = FingerSpec(name=name, field=where, modules=modules, base_link=finger_module.link,
                      routing=routing, tendon_model=tendon_model,
                      actuation=ActuationSpec(scale=scale, max_force_n=max_force), target=None)
    if "joint_trajectory" in target_raw:
        for key in ("design_method", "match"):
            if key in raw:
                raise DesignError(f"{where}.{key}", "applies to a fingertip_trajectory target only")
        source = target_raw["joint_trajectory"]
        if not isinstance(source, str) or not source:
            raise DesignError(f"{where}.target.joint_trajectory", "must name a CSV file (f_n, q1..qn)")
        field_name = f"{where}.target.joint_trajectory"
        target = parse_joint_trajectory(_read_text(base_dir / source, field_name), n, field_name, source)
        return dataclasses.replace(spec, target=target)
    target = parse_fingertip_trajectory(target_raw["fingertip_trajectory"],
                                        f"{where}.target.fingertip_trajectory", base_dir,
                                        spec.rest_fingertip_mm)
    method = _choice(raw.get("design_method", "fit"), f"{where}.design_method", DESIGN_METHODS)
    match = _choice(raw.get("match", "points"), f"{where}.match", MATCHES)
    if match == "path" and method == "paper":
        raise DesignError(f"{where}.match", "path matching applies to design_method: fit only")
    return dataclasses.replace(spec, target=target, design_method=method, match=match)


def parse_design(text: str, path: Path) -> Design:
    """Validate the text of a design file; relative paths resolve against ``path``'s folder."""
    import yaml  # deferred: only needed here

    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise DesignError("", f"{path.name}: not valid YAML{at}") from None
    raw = _mapping(raw, "", ("fabgen", "name", "checks", "module", "material", "fingers"))
    if raw.get("fabgen") != FORMAT_VERSION:
        raise DesignError("fabgen", f"must be {FORMAT_VERSION} (the design file format version), "
                                    f"got {raw.get('fabgen')!r}")
    name = raw.get("name")
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise DesignError("name", f"must be a name of letters, digits, '.', '_' or '-', got {name!r}")
    checks = _mapping(raw.get("checks"), "checks", ("min_wall_mm",))
    min_wall = _number(checks.get("min_wall_mm", 0.8), "checks.min_wall_mm")
    defaults = _module(raw.get("module"), ModuleSpec(), "module", min_wall)
    material = _material(raw.get("material"), path.parent)
    fingers_raw = raw.get("fingers")
    if not isinstance(fingers_raw, list) or not fingers_raw:
        raise DesignError("fingers", "must be a list of at least one finger")
    fingers = tuple(_finger(f, i, defaults, path.parent, min_wall) for i, f in enumerate(fingers_raw))
    seen: set[str] = set()
    for i, finger in enumerate(fingers):
        if finger.name in seen:
            raise DesignError(f"fingers[{i}].name", f"duplicate finger name {finger.name!r}")
        seen.add(finger.name)
    return Design(name=name, path=path, sha256=_sha256(text),
                  material=material, fingers=fingers, min_wall_mm=min_wall)


def load_design(path: str | Path) -> Design:
    """Read and validate a design file (the only place fabgen reads YAML)."""
    path = Path(path)
    return parse_design(_read_text(path, "design"), path)

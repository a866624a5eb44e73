"""design.yaml, version 1: read once into frozen, validated records.

This is the only package that parses YAML. Every field is checked on load; a bad
one raises :class:`~fabgen.errors.DesignError` whose message names the field
by its path, e.g. ``fingers[0].module.flexure.thickness_mm: must be from 0.01 to
500 mm, got -2``. The parts: :mod:`.records` (the frozen records and the
:data:`LIMITS` on every count, length and file), :mod:`.fields` (one field at a
time), :mod:`.reading` (bounded files, YAML without aliases or duplicate keys)
and :mod:`.trajectory` (the target's rows).

The file (lengths in mm, forces in N, angles in rad)::

    fabgen: 1
    name: soft-sixthfinger
    checks: {min_wall_mm: 0.8}     # printability limits that build and validate enforce
    printer: {nozzle_mm: 0.4, layer_step_mm: 0.05, bed_mm: [200, 200]}   # see .printer
    module:                        # defaults for every module
      flexure: {length_mm: 13, thickness_mm: 2.5, width_mm: 21, tab_mm: 4}
      link:    {length_mm: 14, height_mm: 16, width_mm: 25}
      tendon:  {offset_mm: 6, diameter_mm: 1.0, clearance_mm: 0.3, chamfer_mm: 0.4}
    assembly: {...}                # fits, pins, labels, mount, tip, tendon: see design/assembly.py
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
        actuation: {max_force_n: 1.0, scale: fit-material, spool_radius_mm: 10, closing_time_s: 1}
        loads: {gravity: {direction: -y}}   # this finger's own loads (.loads)
        target:
          joint_trajectory: first-synergy.csv   # rows f_n, q1..qn; path relative to the design file
          # or fingertip_trajectory: tip.csv    # rows f_n, x_mm, y_mm[, phi_rad], or an inline list
        design_method: fit         # fingertip targets: fit (default) | paper
        match: points              # fit: points (default) | path
        mount: {pos_mm: [0, 0, 0], rpy_deg: [0, 0, 0]}   # in the hand's MuJoCo file (.simulation)
    simulation: {hinges_per_flexure: 8}   # the MuJoCo files
    loads: {gravity: none, masses_g: {}, grasp_samples: [-1]}   # the finger's weight (.loads)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from ..enums import DesignMethod, InfillMapping, Match, Routing, ScaleMode, TendonModel
from ..errors import DesignError
from ..materials import BUILTIN_TABLES, builtin_table, parse_table
from .assembly import AssemblySpec, FitSpec, parse_assembly, refuse_moved
from .consistency import check_finger, check_module
from .fields import choice, count, mapping, name, number, quoted, record, shown
from .printer import PrinterSpec, check_bed, flexure_layers, parse_printer, thickness_field
from .reading import load_yaml, read_text
from .loads import GravitySpec, LoadsSpec, check_loads, check_one_gravity, parse_loads
from .simulation import (MountSpec, SimulationSpec, check_nesting, hinges_for, mount_of,
                         parse_mount, parse_simulation, rpy_rotation)
from .records import (FORMAT_VERSION, LIMITS, REST_TIP_TOLERANCE_MM, ActuationSpec, Design,
                      FingerSpec, FingertipTrajectory, FlexureSpec, FrictionSpec, JointTrajectory,
                      Limits, LinkSpec, MaterialSpec, ModuleSpec, TendonSpec, ToleranceSpec,
                      straight_length_mm)
from .tolerances import check_same_friction, parse_tolerances, split_friction, target_tolerance
from .trajectory import parse_fingertip_trajectory, parse_joint_trajectory, sha256


def _module(raw: Any, base: ModuleSpec, where: str, min_wall_mm: float, fit: FitSpec) -> ModuleSpec:
    raw = mapping(raw, where, ("flexure", "link", "tendon"))
    refuse_moved(raw, where)
    tendon, friction = split_friction(raw.get("tendon"), base.friction, f"{where}.tendon")
    module = ModuleSpec(
        flexure=record(FlexureSpec, base.flexure, raw.get("flexure"), f"{where}.flexure"),
        link=record(LinkSpec, base.link, raw.get("link"), f"{where}.link"),
        tendon=record(TendonSpec, base.tendon, tendon, f"{where}.tendon"),
        friction=friction,
    )
    check_module(module, where, min_wall_mm, fit)
    return module


def _material(raw: Any, base_dir: Path) -> MaterialSpec:
    raw = mapping(raw, "material", ("flexure", "mapping", "infill_step_pct"))
    source = raw.get("flexure", "tpu-table1")
    builtin = ", ".join(BUILTIN_TABLES)
    if not isinstance(source, str) or not source:
        raise DesignError("material.flexure", f"must be a built-in table ({builtin}) or a path, "
                                              f"got {shown(source)}")
    if source in BUILTIN_TABLES:
        table = builtin_table(source)
    else:
        path = base_dir / source
        text = read_text(path, "material.flexure", LIMITS.csv_file_bytes,
                         missing=f"; nor is {quoted(source)} a built-in table ({builtin})")
        table = parse_table(text, path.name, max_rows=LIMITS.table_rows)
    mapping_ = choice(raw.get("mapping", "pchip"), "material.mapping", InfillMapping)
    step = number(raw.get("infill_step_pct", 1), "material.infill_step_pct", 0, 50, low_open=True)
    return MaterialSpec(table=table, mapping=mapping_, infill_step_pct=step)


def _modules(raw: Any, finger_module: ModuleSpec, where: str, min_wall_mm: float, fit: FitSpec):
    """``modules``: a count, or a list of per-module overrides."""
    if isinstance(raw, list):
        overrides = raw
        count(len(raw), f"{where}.modules", 1, LIMITS.modules, "modules")
    elif isinstance(raw, int) and not isinstance(raw, bool):
        overrides = [None] * count(raw, f"{where}.modules", 1, LIMITS.modules, "modules")
    else:
        raise DesignError(f"{where}.modules", f"must be a count or a list of modules, got {shown(raw)}")
    modules = tuple(_module(o, finger_module, f"{where}.modules[{i}]", min_wall_mm, fit)
                    for i, o in enumerate(overrides))
    for i, m in enumerate(modules[1:], start=1):
        for key in ("thickness_mm", "width_mm", "tab_mm"):
            if getattr(m.flexure, key) != getattr(modules[0].flexure, key):
                raise DesignError(f"{where}.modules[{i}].flexure.{key}", (
                    "must be the same in every module of a finger (the links' pockets take one "
                    "flexure section); the flexure length may differ"))
    check_same_friction(modules, where)
    return modules


def _routing(raw: Any, where: str, n: int) -> tuple[Routing, ...]:
    if isinstance(raw, str):
        return (choice(raw, where, Routing),) * n
    if isinstance(raw, list):
        if len(raw) != n:
            raise DesignError(where, f"must list {n} joints, got {len(raw)}")
        return tuple(choice(r, f"{where}[{i}]", Routing) for i, r in enumerate(raw))
    raise DesignError(where, f"must be {', '.join(Routing.values())} or a list of them, got {shown(raw)}")


def _actuation(raw: Any, where: str) -> ActuationSpec:
    raw = mapping(raw, where, ("max_force_n", "scale", "spool_radius_mm", "closing_time_s"))
    scale = choice(raw.get("scale", ScaleMode.FIT_MATERIAL.value), f"{where}.scale", ScaleMode)
    force = raw.get("max_force_n")
    force = None if force is None else number(force, f"{where}.max_force_n", *LIMITS.force_n, unit=" N")
    if scale is ScaleMode.FIXED_FORCE and force is None:
        raise DesignError(f"{where}.max_force_n", f"required with scale: {ScaleMode.FIXED_FORCE}")
    spool = number(raw.get("spool_radius_mm", 10.0), f"{where}.spool_radius_mm", *LIMITS.length_mm,
                   unit=" mm")
    closing = number(raw.get("closing_time_s", 1.0), f"{where}.closing_time_s", 0.0, 3600.0,
                     low_open=True, unit=" s")
    return ActuationSpec(scale=scale, max_force_n=force, spool_radius_mm=spool, closing_time_s=closing)


def _finger(raw: Any, index: int, defaults: ModuleSpec, base_dir: Path,
            min_wall_mm: float, fit: FitSpec, printer: PrinterSpec,
            loads: LoadsSpec = LoadsSpec()) -> FingerSpec:
    where = f"fingers[{index}]"
    raw = mapping(raw, where, ("name", "modules", "module", "routing", "tendon_model",
                               "actuation", "target", "design_method", "match", "mount", "loads"))
    finger_name = name(raw.get("name"), f"{where}.name")
    finger_module = _module(raw.get("module"), defaults, f"{where}.module", min_wall_mm, fit)
    modules = _modules(raw.get("modules"), finger_module, where, min_wall_mm, fit)
    target_raw = mapping(raw.get("target"), f"{where}.target",
                         ("joint_trajectory", "fingertip_trajectory", "tolerance_mm"))
    if len(set(target_raw) - {"tolerance_mm"}) != 1:
        raise DesignError(f"{where}.target", "must give exactly one of joint_trajectory or fingertip_trajectory")
    listed = isinstance(raw.get("modules"), list)
    spec = FingerSpec(
        name=finger_name, field=where, modules=modules, base_link=finger_module.link,
        module_fields=tuple(f"{where}.modules[{i}]" if listed else f"{where}.module"
                            for i in range(len(modules))),
        routing=_routing(raw.get("routing", Routing.AUTO.value), f"{where}.routing", len(modules)),
        tendon_model=choice(raw.get("tendon_model", TendonModel.EXACT.value), f"{where}.tendon_model",
                            TendonModel),
        actuation=_actuation(raw.get("actuation"), f"{where}.actuation"), target=None,
        flexure_layers=flexure_layers(printer, modules[0].flexure.thickness_mm, thickness_field(raw, where)),
        mount=parse_mount(raw.get("mount"), f"{where}.mount"),
        tolerance_mm=target_tolerance(target_raw, f"{where}.target"),
        loads=parse_loads(raw.get("loads"), f"{where}.loads", loads))
    check_bed(printer, spec)
    if "joint_trajectory" in target_raw:
        for key in ("design_method", "match"):
            if key in raw:
                raise DesignError(f"{where}.{key}", "applies to a fingertip_trajectory target only")
        field = f"{where}.target.joint_trajectory"
        source = target_raw["joint_trajectory"]
        if not isinstance(source, str) or not source:
            raise DesignError(field, f"must name a CSV file (f_n, q1..qn), got {shown(source)}")
        text = read_text(base_dir / source, field, LIMITS.csv_file_bytes)
        spec = dataclasses.replace(spec, target=parse_joint_trajectory(text, len(modules), field, source))
        check_loads(spec.loads, f"{where}.loads", len(modules), spec.target.force_n.size)
        return spec
    methods = (DesignMethod.FIT, DesignMethod.PAPER)
    method = choice(raw.get("design_method", DesignMethod.FIT.value), f"{where}.design_method", methods)
    match = choice(raw.get("match", Match.POINTS.value), f"{where}.match", Match)
    if match is Match.PATH and method is DesignMethod.PAPER:
        raise DesignError(f"{where}.match", "path matching applies to design_method: fit only")
    target = parse_fingertip_trajectory(target_raw["fingertip_trajectory"],
                                        f"{where}.target.fingertip_trajectory", base_dir, modules)
    check_loads(spec.loads, f"{where}.loads", len(modules), target.force_n.size)
    return dataclasses.replace(spec, target=target, design_method=method, match=match)


def parse_design(text: str, path: Path) -> Design:
    """Validate the text of a design file; relative paths resolve against ``path``'s folder."""
    raw = load_yaml(text, path.name)
    top = ("fabgen", "name", "checks", "printer", "module", "material", "assembly", "fingers", "simulation",
           "tolerances", "loads")
    if raw is not None and not isinstance(raw, dict):
        raise DesignError("", f"{path.name}: must be a mapping of {', '.join(top)}, got {shown(raw)}")
    raw = mapping(raw, "", top)
    version = raw.get("fabgen")
    if type(version) is not int or version != FORMAT_VERSION:
        raise DesignError("fabgen", f"must be {FORMAT_VERSION} (the design file format version), "
                                    f"got {shown(version)}")
    design_name = name(raw.get("name"), "name")
    checks = mapping(raw.get("checks"), "checks", ("min_wall_mm",))
    min_wall = number(checks.get("min_wall_mm", 0.8), "checks.min_wall_mm", *LIMITS.length_mm, unit=" mm")
    printer = parse_printer(raw.get("printer"))
    assembly = parse_assembly(raw.get("assembly"))
    defaults = _module(raw.get("module"), ModuleSpec(), "module", min_wall, assembly.fit)
    material = _material(raw.get("material"), path.parent)
    fingers_raw = raw.get("fingers")
    if not isinstance(fingers_raw, list):
        raise DesignError("fingers", f"must be a list of fingers, got {shown(fingers_raw)}")
    count(len(fingers_raw), "fingers", 1, LIMITS.fingers, "fingers")
    loads = parse_loads(raw.get("loads"), "loads")
    fingers = tuple(_finger(f, i, defaults, path.parent, min_wall, assembly.fit, printer, loads)
                    for i, f in enumerate(fingers_raw))
    for finger in fingers:
        check_finger(finger, min_wall, assembly)
    seen: set[str] = set()
    for i, finger in enumerate(fingers):
        if finger.name in seen:
            raise DesignError(f"fingers[{i}].name", f"duplicate finger name {finger.name!r}")
        seen.add(finger.name)
    simulation = parse_simulation(raw.get("simulation"))
    check_nesting(fingers, simulation)
    check_one_gravity(fingers, [rpy_rotation(mount_of(fingers, i).rpy_deg) for i in range(len(fingers))])
    return Design(name=design_name, path=path, sha256=sha256(text), material=material,
                  fingers=fingers, min_wall_mm=min_wall, simulation=simulation, assembly=assembly,
                  printer=printer, tolerances=parse_tolerances(raw.get("tolerances")))


def load_design(path: str | Path) -> Design:
    """Read and validate a design file (the only place fabgen reads YAML)."""
    path = Path(path)
    return parse_design(read_text(path, "design", LIMITS.design_file_bytes), path)


__all__ = ["ActuationSpec", "AssemblySpec", "Design", "FORMAT_VERSION", "FingerSpec", "FingertipTrajectory",
           "FlexureSpec", "FrictionSpec", "GravitySpec", "JointTrajectory", "LIMITS", "Limits",
           "LinkSpec", "LoadsSpec",
           "MaterialSpec", "ModuleSpec", "MountSpec", "PrinterSpec", "REST_TIP_TOLERANCE_MM",
           "SimulationSpec", "TendonSpec", "ToleranceSpec", "hinges_for", "mount_of", "load_design",
           "parse_design",
           "parse_fingertip_trajectory", "parse_joint_trajectory", "straight_length_mm"]

"""Checks of the MuJoCo files against the manifest: the same parts, springs, tendon and fingers.

Read as XML (``xml.etree``), without MuJoCo: a build checks them before it
writes, and ``fabgen validate`` on a folder. That MuJoCo loads them and agrees
with the statics is tested in ``tests/test_mjcf.py``.

- ``simulation.file``: ``<finger>/<finger>.xml`` is there and is MJCF;
- ``simulation.parts``: every link of the manifest is a mesh of its STL, and
  every mesh file the XML names is in the build;
- ``simulation.springs``: each flexure is a chain of hinges whose springs in
  series have the manifest's quantised stiffness (N·m/rad = N·mm/rad / 1000),
  all coupled to the first;
- ``simulation.tendon``: the tendon runs through a site for every point of
  every link's route, and its motor's range ends at the design's force;
- ``simulation.hand``: ``<design>.xml`` (when the folder checked holds it)
  has the finger, with a mesh of every link, and the mesh files are in the build.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections import defaultdict
from typing import Mapping

from ..manifest import FingerManifest

#: relative tolerance of a spring's stiffness against the manifest's (the XML prints 12 digits)
STIFFNESS_TOLERANCE = 1e-9
_HINGE = re.compile(r"^(?P<finger>.+)/(?P<flexure>flexure-\d+)/hinge-\d+$")


def _read(path: str, files: Mapping[str, bytes], check: str):
    """``(root, None)`` of an MJCF file, or ``(None, the failed row)``."""
    if path not in files:
        return None, (check, False, "missing", f"{path} (rebuild with this fabgen)", {})
    try:
        root = ET.fromstring(files[path])
    except ET.ParseError as error:
        return None, (check, False, f"not XML: {error}", "MJCF (<mujoco>)", {})
    if root.tag != "mujoco":
        return None, (check, False, f"root element <{root.tag}>, not <mujoco>", "MJCF (<mujoco>)", {})
    return root, None


def _mesh_rows(root, manifest: FingerManifest, folder: str, files: Mapping[str, bytes],
               mesh_prefix: str) -> tuple:
    meshes = {m.get("file") for m in root.iter("mesh")}
    wanted = {f"{mesh_prefix}{p.file}" for p in manifest.link_parts}
    missing = sorted(wanted - meshes)
    absent = sorted(f for f in meshes if f"{folder}{f}" not in files)
    ok = not missing and not absent
    measured = (f"{len(wanted)} links, {len(meshes)} meshes" if ok else
                "; ".join(filter(None, (f"no mesh of {', '.join(missing)}" if missing else "",
                                        f"not in the build: {', '.join(absent)}" if absent else ""))))
    return ("simulation.parts", ok, measured, "a mesh of every link's STL, every file present",
            {"meshes": len(meshes)})


def _spring_rows(root, manifest: FingerManifest) -> tuple:
    hinges: dict[str, list[float]] = defaultdict(list)
    for joint in root.iter("joint"):
        match = _HINGE.match(joint.get("name", ""))
        if match and match["finger"] == manifest.finger and joint.get("stiffness"):
            hinges[match["flexure"]].append(float(joint.get("stiffness")))
    coupled = {c.get("joint1") for c in root.iter("joint") if c.get("joint1")}
    worst, problems = 0.0, []
    for record, part in zip(manifest.joints, manifest.flexure_parts):
        springs = hinges.get(part.stem, [])
        if not springs or min(springs) <= 0:
            problems.append(f"{part.stem}: no hinges")
            continue
        series = 1.0 / sum(1.0 / k for k in springs)
        expected = record.stiffness_quantised_nmm_per_rad / 1000.0
        worst = max(worst, abs(series - expected) / expected)
        uncoupled = [m for m in range(2, len(springs) + 1)
                     if f"{manifest.finger}/{part.stem}/hinge-{m}" not in coupled]
        if uncoupled:
            problems.append(f"{part.stem}: hinge {uncoupled[0]} not coupled")
    ok = not problems and worst <= STIFFNESS_TOLERANCE
    measured = "; ".join(problems) if problems else f"springs in series within {worst:.2g} (relative)"
    return ("simulation.springs", ok, measured,
            f"each flexure's hinges coupled, in series its quantised k within {STIFFNESS_TOLERANCE:g}",
            {"worst_relative_difference": worst})


def _tendon_rows(root, manifest: FingerManifest) -> tuple:
    name = f"{manifest.finger}/tendon"
    tendon = next((t for t in root.iter("spatial") if t.get("name") == name), None)
    sites = 0 if tendon is None else len(tendon.findall("site"))
    wanted = sum(len(p.tendon_route_mm) for p in manifest.link_parts)
    act = manifest.actuation
    force = act.max_force_n if act.max_force_n is not None else act.force_needed_at_last_sample_n
    motor = next((m for m in root.iter("motor") if m.get("tendon") == name), None)
    top = float(motor.get("ctrlrange", "0 nan").split()[-1]) if motor is not None else math.nan
    ok = sites == wanted and motor is not None and motor.get("gear") == "-1" \
        and math.isclose(top, force, rel_tol=1e-9)
    return ("simulation.tendon", ok, f"{sites} sites, a pulling motor up to {top:.6g} N",
            f"{wanted} sites (every link's route), a motor with gear -1 up to {force:.6g} N",
            {"sites": sites, "force_max_n": top})


def finger_simulation_checks(prefix: str, manifest: FingerManifest,
                             files: Mapping[str, bytes]) -> list[tuple]:
    """The rows of one finger's MuJoCo file (item ``<finger>.xml``)."""
    root, failed = _read(f"{prefix}{manifest.finger}.xml", files, "simulation.file")
    if root is None:
        return [failed]
    return [("simulation.file", True, "MJCF", "MJCF (<mujoco>)", {}),
            _mesh_rows(root, manifest, prefix, files, ""),
            _spring_rows(root, manifest), _tendon_rows(root, manifest)]


def hand_simulation_checks(prefix: str, manifest: FingerManifest,
                           files: Mapping[str, bytes]) -> list[tuple]:
    """The row of this finger in the design's hand file, when the folder checked has one."""
    path = f"{manifest.design.name}.xml"
    if not prefix or path not in files:
        return []
    root, failed = _read(path, files, "simulation.hand")
    if root is None:
        return [failed]
    _, ok, measured, _, figures = _mesh_rows(root, manifest, "", files, prefix)
    base = f"{manifest.finger}/link-00-base" in {b.get("name") for b in root.iter("body")}
    return [("simulation.hand", ok and base,
             measured if base else f"no body {manifest.finger}/link-00-base",
             "the finger's bodies, with a mesh of every link's STL, every file present", figures)]

"""A finger's manifest as MuJoCo bodies: links, flexures of N hinges, the tendon and its motor.

Frames. A link's body frame is the part's local frame (x along the finger from
its proximal face, y toward the straight tendon side, z across the width, the
flexure mid-plane at y = 0); the base body's frame is the finger frame of the
manifest (its origin at the base's distal face), so the base part sits at
``x - L_base``. The STLs are stored in print orientation, ``p_stl = R p + t``
(``print_transform``): each mesh geom is placed by the inverse, ``R^T`` at
``-R^T t``, and scaled by 0.001.

Flexures. Flexure ``j`` of length ``l`` and stiffness ``k`` (the quantised
stiffness, what the printed infill gives) is ``N`` hinges of stiffness
``N k`` with rest angle 0: ``N`` springs in series have the flexure's
stiffness, and a uniform bend ``q`` stores ``N (N k)(q/N)**2 / 2 = k q**2 / 2``.
The arc is split into ``N`` equal segments and a hinge sits at the midpoint of
each, so from the proximal face the chain runs ``l/2N``, hinge, ``l/N``, hinge,
..., hinge, ``l/2N`` to the distal face. The TPU plate rides along as boxes:
its proximal tab and first half segment on the proximal link, one segment per
hinge body, the last half segment and the distal tab on the last hinge body
(rigid with the distal link).

Uniform bending. Equality constraints make every hinge of a flexure turn with
its first (:data:`COUPLING_SOLREF`, :data:`COUPLING_SOLIMP`): the flexure
keeps the constant curvature of the paper's eq. (10). Free hinges would not:
a straight tendon's arm about a hinge in the middle of the flexure is shorter
than about one near a face (by the arc's sagitta), so the middle bends less.
Measured on the template, free hinges converge to that beam-like bend, 0.005
rad per joint and 1.3 mm at the fingertip from fabgen's statics even at
N = 32; coupled ones converge to fabgen's statics.

Tendon. A spatial tendon through sites on every link's route
(``tendon_route_mm``: the channel's axis, on the routed side at ``±h``; a
crossing link's proximal site is on one side and its distal site on the
other). Across a flexure it runs straight from one link face to the next, the
chord of eq. (10). The N-hinge polygon is the trapezoidal rule of the arc: its
distal face ends ``l q² / (12 N²)`` short along the chord, to second order in
``q``, so the tendon shortens by that much more than eq. (10) says (1.4 mm at
the template's fingertip at N = 8). Each face site therefore sits
:func:`site_inset_mm` ``= l / (3 N²)`` into the flexure's gap (0.068 mm for
l = 13 mm at N = 8): the two insets shorten the chord by ``2 δ cos(q/2)``,
whose ``δ q² / 4`` cancels the polygon's error. A motor pulls the tendon
(``gear`` -1) with up to the design's ``actuation.max_force_n`` (the force
the finger needs when none was given).

Mass. Every body's mass and centre of mass are the printed finger's, the
manifest's ``loads.bodies`` (:mod:`fabgen.masses`, the statics' own bodies): a
link with the tabs it holds, and each flexure's free length split among the
bodies along it (a hinge body spans from its hinge to the next), given as the
body's ``<inertial>``. A manifest without them falls back to the geoms: links
ABS meshes and flexure boxes TPU at the solid densities of
:data:`DENSITY_KG_M3`, integrated by MuJoCo (``inertia="exact"``). Collision is one box per link (the link's outer block; the flexure
boxes do not collide).

Damping and armature (gravity off, the statics do not depend on either):

- ``timestep`` :data:`TIMESTEP_S`, integrator ``implicitfast`` (joint damping
  is integrated implicitly);
- armature per hinge ``N k dt²``: a hinge of stiffness ``N k`` on at least this
  inertia oscillates at most at ``1/dt``, inside the explicit spring's
  stability limit ``2/dt`` even with the damping removed;
- damping per hinge ``2 N sqrt(k I)``: a flexure bending uniformly has the
  damping ``b/N``, so joint ``j`` alone is critically damped (ζ = 1) with
  ``I`` the inertia about it of everything distal of it at rest (parts as
  boxes of their mass, plus the armature's ``k dt²``). Pulled at full force
  from rest, the template settles to ``|v| < 1e-6`` rad/s in about 6 s of
  simulated time, at the pose of :func:`~.mujoco_statics.equilibrium`
  (``tests/test_mjcf.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design.simulation import rpy_rotation  # noqa: F401 - the mount's rotation, used here
from ..export.mjcf import (IDENTITY, Body, Coupling, Geom, GeomClass, Hinge, Inertial, Mesh, Motor,
                           Site, Tendon)

#: solid densities (ABS: 1.04 g/cm³, Ineos Styrolution Terluran GP-35 and the usual 1.04-1.06 of
#: ABS filament data sheets; TPU 95A: 1.21 g/cm³, Ultimaker/NinjaFlex-class TPU data sheets
#: give 1.19-1.23). The printed parts are lighter by their infill; see the README.
DENSITY_KG_M3 = {"abs": 1040.0, "tpu": 1210.0}
TIMESTEP_S = 1e-3
ZETA = 1.0  # damping ratio of each joint alone
GEOM_CLASSES = (
    GeomClass("fabgen-abs", DENSITY_KG_M3["abs"], (0.85, 0.85, 0.8, 1.0), False, 1),
    GeomClass("fabgen-tpu", DENSITY_KG_M3["tpu"], (0.2, 0.45, 0.8, 1.0), False, 1),
    GeomClass("fabgen-collision", 0.0, (0.8, 0.3, 0.3, 0.3), True, 3),
)
SITE_SIZE_M = 5e-4
#: the couplings' softness: MuJoCo's stiffest (time constant 2 dt, its safe limit; impedance at its
#: maximum 0.9999); measured, a flexure's hinges then differ by about 1e-5 rad at full load
COUPLING_SOLREF = (2 * TIMESTEP_S, 1.0)
COUPLING_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
MM = 1e-3


def _m(values) -> tuple[float, ...]:
    return tuple(float(v) * MM for v in values)


def rotation_quat(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a 3 × 3 rotation (Shepperd's method, w >= 0)."""
    r = np.asarray(rotation, dtype=float)
    trace = np.trace(r)
    candidates = (trace, r[0, 0], r[1, 1], r[2, 2])
    i = int(np.argmax(candidates))
    if i == 0:
        w = math.sqrt(1.0 + trace) / 2
        q = (w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w))
    else:
        a, b, c = (i - 1, i % 3, (i + 1) % 3)
        s = math.sqrt(1.0 + r[a, a] - r[b, b] - r[c, c]) * 2
        v = [0.0, 0.0, 0.0]
        v[a], v[b], v[c] = s / 4, (r[b, a] + r[a, b]) / s, (r[c, a] + r[a, c]) / s
        q = ((r[c, b] - r[b, c]) / s, *v)
    q = np.array(q) * (1 if q[0] >= 0 else -1)
    q = q / np.linalg.norm(q)
    return tuple(0.0 if abs(x) < 1e-15 else float(x) for x in q)


def _mesh_geom(name: str, part, offset_x_mm: float) -> Geom:
    """A link's visual mesh in its body frame: the inverse of its print transform."""
    transform = np.array(part.print_transform)
    r_inv = transform[:3, :3].T
    pos = -r_inv @ transform[:3, 3] + np.array([offset_x_mm, 0.0, 0.0])
    return Geom(name=f"{name}/visual", geom_class="fabgen-abs", pos_m=_m(pos),
                quat=rotation_quat(r_inv), mesh=name)


def _box(name: str, geom_class: str, x0_mm: float, x1_mm: float, height_mm: float,
         width_mm: float) -> Geom:
    return Geom(name=name, geom_class=geom_class, pos_m=_m(((x0_mm + x1_mm) / 2, 0.0, 0.0)),
                half_size_m=_m(((x1_mm - x0_mm) / 2, height_mm / 2, width_mm / 2)))


def _tpu(name: str, flexure, x0_mm: float, x1_mm: float, volume_mm3: float | None = None) -> Geom:
    """A piece of a flexure as a TPU box; ``volume_mm3`` (the part's) narrows every piece alike so
    that the boxes weigh what the plate does (its pin holes and labels removed)."""
    width = flexure.width_mm
    if volume_mm3 is not None:
        width *= volume_mm3 / (flexure.total_length_mm * flexure.thickness_mm * flexure.width_mm)
    return _box(name, "fabgen-tpu", x0_mm, x1_mm, flexure.thickness_mm, width)


def site_inset_mm(flexure_length_mm: float, hinges: int) -> float:
    """How far a face site sits into the flexure's gap: ``l / (3 N²)``, none for one hinge.

    The correction is a series in ``q / N`` (module docstring); a single hinge
    would put the sites ``l / 3`` into the gap, where they meet at 0.7 rad.
    """
    return flexure_length_mm / (3.0 * hinges**2) if hinges > 1 else 0.0


def _stations_mm(manifest) -> tuple[np.ndarray, np.ndarray]:
    """At rest, in the finger frame: where flexure j starts (n,) and where link i starts (n + 1,)."""
    l = np.array([p.shape.length_mm for p in manifest.flexure_parts])
    a = np.array([p.shape.length_mm for p in manifest.link_parts])
    flexure_start = np.concatenate([[0.0], np.cumsum(l + a[1:])[:-1]])
    link_start = np.concatenate([[-a[0]], flexure_start + l])
    return flexure_start, link_start


def joint_inertia_kg_m2(manifest) -> np.ndarray:
    """Per joint, the inertia about its flexure's midpoint of everything distal of it, at rest.

    Parts as uniform boxes of their mass (volume x density), straight finger;
    joint j counts the distal half of its own flexure. An estimate for the
    damping, not the model's inertia (MuJoCo integrates the meshes).
    """
    flexure_start, link_start = _stations_mm(manifest)
    items = []  # (mass kg, centre x mm, own inertia about its centre kg m²)
    for part, x0 in zip(manifest.link_parts, link_start):
        s, m = part.shape, part.volume_mm3 * 1e-9 * DENSITY_KG_M3["abs"]
        items.append((m, x0 + s.length_mm / 2, m * (s.length_mm**2 + s.height_mm**2) * 1e-6 / 12))
    flexures = []
    for part, x0 in zip(manifest.flexure_parts, flexure_start):
        s, m = part.shape, part.volume_mm3 * 1e-9 * DENSITY_KG_M3["tpu"]
        flexures.append((m, x0 + s.length_mm / 2, s.length_mm))
    inertia = []
    for j, (m_j, centre_j, l_j) in enumerate(flexures):
        distal = [it for it, x0 in zip(items, link_start) if x0 > centre_j]
        distal += [(m, c, m * (ll**2) * 1e-6 / 12) for m, c, ll in flexures[j + 1:]]
        distal.append((m_j / 2, centre_j + l_j / 4, m_j / 2 * (l_j / 2) ** 2 * 1e-6 / 12))
        inertia.append(sum(m * ((c - centre_j) * MM) ** 2 + own for m, c, own in distal))
    return np.array(inertia)


def hinge_parameters(manifest, hinges: int) -> tuple[Hinge, ...]:
    """Per joint, one hinge's stiffness ``N k``, damping ``2 N sqrt(k I)`` and armature ``N k dt²``."""
    k = np.array([j.stiffness_quantised_nmm_per_rad for j in manifest.joints]) * MM  # N·m/rad
    armature = hinges * k * TIMESTEP_S**2
    inertia = joint_inertia_kg_m2(manifest) + armature / hinges
    damping = 2.0 * ZETA * hinges * np.sqrt(k * inertia)
    return tuple(Hinge(name="", stiffness_nm_per_rad=float(hinges * k_j), damping_nms_per_rad=float(b),
                       armature_kg_m2=float(arm)) for k_j, b, arm in zip(k, damping, armature))


def _box_inertial(mass_g: float, com_mm, size_mm) -> Inertial:
    """A body's given mass at its centre of mass, with a box's moments (they do not enter the
    statics; the box: the body's extent)."""
    a, b, c = (float(v) for v in size_mm)
    m = mass_g * 1e-3
    diag = (m * (b * b + c * c) / 12e6, m * (a * a + c * c) / 12e6, m * (a * a + b * b) / 12e6)
    return Inertial(mass_kg=m, pos_m=_m(com_mm), diag_inertia_kg_m2=diag)


def _arc_inertial(arc_g: float, share: float, centre_mm: float, flexure) -> Inertial:
    s = flexure.shape
    return _box_inertial(arc_g * share, (centre_mm, 0.0, 0.0),
                         (s.length_mm * share, s.thickness_mm, s.width_mm))


def _hinge_chain(prefix: str, flexure, joint: Hinge, hinges: int, face_x_mm: float,
                 distal: Body, arc_g: float | None = None) -> Body:
    """Bodies of one flexure's hinges, hinge 1 first, the distal link inside the last.

    ``arc_g``: the free length's mass (the manifest's bodies), given as each body's inertial: a
    hinge body spans from its hinge to the next, so it carries ``1/N`` of the arc at its middle
    (the last one half of that, its other half rides on the proximal link)."""
    l, tab, stem = flexure.shape.length_mm, flexure.shape.tab_mm, flexure.stem
    seg = l / hinges
    body = distal
    for m in range(hinges, 0, -1):
        name = f"{prefix}/{stem}/hinge-{m}"
        end = seg / 2 + tab if m == hinges else seg
        inertial = None if arc_g is None else (
            _arc_inertial(arc_g, 0.5 / hinges, seg / 4, flexure) if m == hinges
            else _arc_inertial(arc_g, 1.0 / hinges, seg / 2, flexure))
        body = Body(name=name, pos_m=_m((face_x_mm + seg / 2 if m == 1 else seg, 0.0, 0.0)),
                    hinge=Hinge(name, joint.stiffness_nm_per_rad, joint.damping_nms_per_rad,
                                joint.armature_kg_m2),
                    geoms=(_tpu(f"{name}/tpu", flexure.shape, 0.0, end, flexure.volume_mm3),),
                    children=(body,), inertial=inertial)
    return body


def _link_inertial(manifest, i: int, face_x_mm: float, hinges: int) -> Inertial | None:
    """Link ``i`` with the tabs it holds (the manifest's bodies) and the first half segment of the
    flexure distal of it; None without a loads record (the geoms' solid densities then)."""
    loads = manifest.loads
    if loads is None:
        return None
    bodies, part = loads.bodies, manifest.link_parts[i]
    mass = bodies.link_mass_g[i]
    moment = mass * np.array(bodies.link_com_mm[i], dtype=float)
    if i < len(manifest.flexure_parts):
        half = bodies.arc_mass_g[i] * 0.5 / hinges
        seg = manifest.flexure_parts[i].shape.length_mm / hinges
        mass, moment = mass + half, moment + half * np.array([face_x_mm + seg / 4, 0.0, 0.0])
    s = part.shape
    return _box_inertial(mass, moment / mass, (s.length_mm, s.height_mm, s.width_mm))


def finger_body(manifest, hinges: int, pos_mm=(0.0, 0.0, 0.0), quat=IDENTITY):
    """The finger as one body tree (the base fixed at ``pos_mm``), its tendon sites and fingertip.

    Returns ``(base body, tendon site names proximal to distal, fingertip site name)``.
    """
    prefix = manifest.finger
    links, flexures = manifest.link_parts, manifest.flexure_parts
    params = hinge_parameters(manifest, hinges)
    n = len(flexures)
    child: Body | None = None
    sites_by_link: list[tuple[str, ...]] = []
    for i in range(n, -1, -1):
        part = links[i]
        name, length = f"{prefix}/{part.stem}", part.shape.length_mm
        offset = -length if i == 0 else 0.0
        face = length + offset
        geoms = [_mesh_geom(name, part, offset),
                 _box(f"{name}/collision", "fabgen-collision", offset, face, part.shape.height_mm,
                      part.shape.width_mm)]
        if i < n:
            f = flexures[i]
            geoms.append(_tpu(f"{name}/tpu", f.shape, face - f.shape.tab_mm,
                              face + f.shape.length_mm / (2 * hinges), f.volume_mm3))
        route = np.array(part.tendon_route_mm)
        if i > 0:  # the proximal face site, into flexure i's gap
            route[0, 0] -= site_inset_mm(flexures[i - 1].shape.length_mm, hinges)
        if i < n:  # the distal face site, into flexure i + 1's gap
            route[-1, 0] += site_inset_mm(flexures[i].shape.length_mm, hinges)
        sites = [Site(f"{name}/tendon-{k}", _m((x + offset, y, z)))
                 for k, (x, y, z) in enumerate(route)]
        if i == n:
            sites.append(Site(f"{prefix}/fingertip", _m((face, 0.0, 0.0))))
        sites_by_link.append(tuple(s.name for s in sites if not s.name.endswith("/fingertip")))
        arc = None if manifest.loads is None else manifest.loads.bodies.arc_mass_g[i] if i < n else None
        children = () if child is None else (
            _hinge_chain(prefix, flexures[i], params[i], hinges, face, child, arc),)
        pos = _m(pos_mm) if i == 0 else _m((flexures[i - 1].shape.length_mm / (2 * hinges), 0.0, 0.0))
        child = Body(name=name, pos_m=pos, quat=quat if i == 0 else IDENTITY, geoms=tuple(geoms),
                     sites=tuple(sites), children=children,
                     inertial=_link_inertial(manifest, i, face, hinges))
    tendon_sites = tuple(s for link in reversed(sites_by_link) for s in link)
    return child, tendon_sites, f"{prefix}/fingertip"


@dataclass(frozen=True, eq=False)
class FingerModel:
    """One finger's share of an MJCF model."""

    meshes: tuple[Mesh, ...]
    body: Body  # the base, fixed, with everything distal inside
    tendon: Tendon
    motor: Motor
    fingertip: str  # site name
    couplings: tuple[Coupling, ...]  # every hinge of a flexure turns with its first


def finger_model(manifest, hinges: int, mesh_folder: str, pos_mm=(0.0, 0.0, 0.0),
                 quat=IDENTITY) -> FingerModel:
    """Meshes, the body tree, the tendon, its motor, the fingertip and the flexures' couplings."""
    prefix = manifest.finger
    body, sites, tip = finger_body(manifest, hinges, pos_mm, quat)
    meshes = tuple(Mesh(f"{prefix}/{p.stem}", f"{mesh_folder}{p.file}") for p in manifest.link_parts)
    act = manifest.actuation
    force = act.max_force_n if act.max_force_n is not None else act.force_needed_at_last_sample_n
    tendon = Tendon(f"{prefix}/tendon", sites, manifest.tendon.diameter_mm / 2 * MM)
    couplings = tuple(Coupling(f"{prefix}/{f.stem}/hinge-{m}", f"{prefix}/{f.stem}/hinge-1")
                      for f in manifest.flexure_parts for m in range(2, hinges + 1))
    return FingerModel(meshes=meshes, body=body, tendon=tendon,
                       motor=Motor(f"{prefix}/pull", tendon.name, float(force)), fingertip=tip,
                       couplings=couplings)

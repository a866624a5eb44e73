"""MuJoCo's MJCF: a model of bodies, hinges, a spatial tendon and its motor, as XML bytes.

The records here say what the file holds, in SI units (m, kg, N, N·m/rad, s);
:mod:`fabgen.simulation` makes them from a finger's manifest. :func:`export_mjcf`
writes them as text, so a build needs no ``mujoco`` (MuJoCo loads the file
with ``mujoco.MjModel.from_xml_path``; the tests do).

Choices, with their reasons:

- **Written by hand, iteratively.** A flexure of N hinges nests N + 1 bodies,
  and a long finger nests hundreds; ``xml.etree``'s serialiser and ``indent``
  recurse once per level. The writer below keeps its own stack, quotes attributes
  with :func:`xml.sax.saxutils.quoteattr` and indents by two spaces per level.
- **Deterministic.** Attributes in a fixed order and numbers as ``%.12g`` (a
  millimetre figure divided by 1000 prints as ``0.013``, not
  ``0.013000000000000001``), so the same records give the same bytes.
- **Geom classes** carry what every geom of a kind shares (density, contact
  flags, group, colour), so each geom line says only where it is.
- Meshes are STLs in millimetres, scaled by ``0.001``; their ``inertia`` is
  ``exact`` (the parts are closed solids: MuJoCo integrates their volume).
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w, x, y, z
IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)
MESH_SCALE = 0.001  # mm -> m


@dataclass(frozen=True)
class GeomClass:
    """What every geom of one kind shares."""

    name: str
    density_kg_m3: float
    rgba: tuple[float, float, float, float]
    collides: bool  # contype = conaffinity = 1, else 0 (visual only)
    group: int  # MuJoCo's visibility group: 1 visuals, 3 collision


@dataclass(frozen=True)
class Mesh:
    name: str
    file: str  # relative to the XML file's folder


@dataclass(frozen=True)
class Geom:
    name: str
    geom_class: str
    pos_m: Vec3
    quat: Quat = IDENTITY
    half_size_m: Vec3 | None = None  # a box
    mesh: str | None = None  # or a mesh


@dataclass(frozen=True)
class Site:
    name: str
    pos_m: Vec3


@dataclass(frozen=True)
class Hinge:
    """A hinge about the body's z axis with a spring of rest angle 0 (``springref``)."""

    name: str
    stiffness_nm_per_rad: float
    damping_nms_per_rad: float
    armature_kg_m2: float


@dataclass(frozen=True)
class Inertial:
    """A body's mass, centre of mass (body frame) and principal moments (about axes along the
    body's): given, it replaces what MuJoCo would integrate from the geoms."""

    mass_kg: float
    pos_m: Vec3
    diag_inertia_kg_m2: Vec3


@dataclass(frozen=True)
class Body:
    name: str
    pos_m: Vec3
    quat: Quat = IDENTITY
    hinge: Hinge | None = None
    geoms: tuple[Geom, ...] = ()
    sites: tuple[Site, ...] = ()
    children: tuple["Body", ...] = ()
    inertial: Inertial | None = None


@dataclass(frozen=True)
class Tendon:
    """A spatial tendon: the straight segments through its sites, in order."""

    name: str
    sites: tuple[str, ...]
    width_m: float


@dataclass(frozen=True)
class Coupling:
    """An equality constraint ``q(joint1) = q(joint2)`` between two hinges."""

    joint1: str
    joint2: str


@dataclass(frozen=True)
class Motor:
    """A motor on a tendon that pulls (``gear`` -1) with a force from 0 to ``force_max_n``."""

    name: str
    tendon: str
    force_max_n: float


@dataclass(frozen=True)
class MjcfModel:
    name: str
    comments: tuple[str, ...]  # lines of the comment at the top
    timestep_s: float
    gravity_m_per_s2: Vec3
    geom_classes: tuple[GeomClass, ...]
    site_size_m: float
    meshes: tuple[Mesh, ...]
    bodies: tuple[Body, ...]  # children of the worldbody
    tendons: tuple[Tendon, ...]
    motors: tuple[Motor, ...]
    fingertips: tuple[str, ...]  # sites with a framepos sensor of the same name
    couplings: tuple[Coupling, ...] = ()
    coupling_solref: tuple[float, float] = (0.02, 1.0)  # MuJoCo's defaults
    coupling_solimp: tuple[float, ...] = (0.9, 0.95, 0.001, 0.5, 2.0)


def num(value: float) -> str:
    """A number as MJCF text: 12 significant digits, never ``-0``."""
    text = f"{float(value):.12g}"
    return "0" if text == "-0" else text


def nums(values) -> str:
    return " ".join(num(v) for v in values)


_SPECIAL = frozenset('&<>"\n\r\t')


def _quoted(value: str) -> str:
    """An attribute value in double quotes; escaped only when it holds a character XML reserves
    (:mod:`xml.sax.saxutils` is imported only then: it imports urllib.request and http.client,
    16 ms of every command's start-up, measured)."""
    if not _SPECIAL.intersection(value):
        return f'"{value}"'
    from xml.sax.saxutils import quoteattr

    return quoteattr(value)


class _Writer:
    """Lines of indented XML, opened and closed by the caller in order."""

    def __init__(self) -> None:
        self.lines: list[str] = ['<?xml version="1.0" encoding="utf-8"?>']
        self.depth = 0

    def _tag(self, tag: str, attrs) -> str:
        text = "".join(f" {k}={_quoted(v)}" for k, v in attrs if v is not None)
        return f"{'  ' * self.depth}<{tag}{text}"

    def leaf(self, tag: str, *attrs) -> None:
        self.lines.append(self._tag(tag, attrs) + "/>")

    def open(self, tag: str, *attrs) -> None:
        self.lines.append(self._tag(tag, attrs) + ">")
        self.depth += 1

    def close(self, tag: str) -> None:
        self.depth -= 1
        self.lines.append(f"{'  ' * self.depth}</{tag}>")

    def comment(self, lines) -> None:
        pad = "  " * self.depth
        body = [line.replace("--", "- -") for line in lines]  # a comment holds text as it is
        self.lines += [f"{pad}<!--"] + [f"{pad}  {line}" if line else "" for line in body] + [f"{pad}-->"]


def _defaults(w: _Writer, model: MjcfModel) -> None:
    w.open("default")
    w.leaf("joint", ("type", "hinge"), ("axis", "0 0 1"), ("springref", "0"))
    w.leaf("site", ("size", num(model.site_size_m)), ("group", "4"))
    w.leaf("equality", ("solref", nums(model.coupling_solref)), ("solimp", nums(model.coupling_solimp)))
    for c in model.geom_classes:
        w.open("default", ("class", c.name))
        flag = "1" if c.collides else "0"
        w.leaf("geom", ("density", num(c.density_kg_m3)), ("contype", flag), ("conaffinity", flag),
               ("group", str(c.group)), ("rgba", nums(c.rgba)))
        w.close("default")
    w.close("default")


def _geom(w: _Writer, g: Geom) -> None:
    quat = None if g.quat == IDENTITY else nums(g.quat)
    if g.mesh is not None:
        w.leaf("geom", ("name", g.name), ("class", g.geom_class), ("type", "mesh"), ("mesh", g.mesh),
               ("pos", nums(g.pos_m)), ("quat", quat))
    else:
        w.leaf("geom", ("name", g.name), ("class", g.geom_class), ("type", "box"),
               ("size", nums(g.half_size_m)), ("pos", nums(g.pos_m)), ("quat", quat))


def _body_open(w: _Writer, b: Body) -> None:
    w.open("body", ("name", b.name), ("pos", nums(b.pos_m)),
           ("quat", None if b.quat == IDENTITY else nums(b.quat)))
    if b.inertial is not None:
        i = b.inertial
        w.leaf("inertial", ("pos", nums(i.pos_m)), ("mass", num(i.mass_kg)),
               ("diaginertia", nums(i.diag_inertia_kg_m2)))
    if b.hinge is not None:
        h = b.hinge
        w.leaf("joint", ("name", h.name), ("stiffness", num(h.stiffness_nm_per_rad)),
               ("damping", num(h.damping_nms_per_rad)), ("armature", num(h.armature_kg_m2)))
    for g in b.geoms:
        _geom(w, g)
    for s in b.sites:
        w.leaf("site", ("name", s.name), ("pos", nums(s.pos_m)))


def _bodies(w: _Writer, bodies: tuple[Body, ...]) -> None:
    """Every body and its subtree, depth first, with an explicit stack (no recursion)."""
    stack: list[Body | None] = list(reversed(bodies))
    while stack:
        body = stack.pop()
        if body is None:
            w.close("body")
            continue
        _body_open(w, body)
        stack.append(None)
        stack.extend(reversed(body.children))


def export_mjcf(model: MjcfModel) -> bytes:
    """The model as MJCF text (UTF-8), loadable by ``mujoco.MjModel.from_xml_path``."""
    w = _Writer()
    w.open("mujoco", ("model", model.name))
    w.comment(model.comments)
    w.leaf("compiler", ("angle", "radian"), ("autolimits", "true"))
    w.leaf("option", ("timestep", num(model.timestep_s)), ("gravity", nums(model.gravity_m_per_s2)),
           ("integrator", "implicitfast"))
    _defaults(w, model)
    w.open("asset")
    scale = nums((MESH_SCALE,) * 3)
    for m in model.meshes:
        w.leaf("mesh", ("name", m.name), ("file", m.file), ("scale", scale), ("inertia", "exact"))
    w.close("asset")
    w.open("worldbody")
    _bodies(w, model.bodies)
    w.close("worldbody")
    w.open("tendon")
    for t in model.tendons:
        w.open("spatial", ("name", t.name), ("width", num(t.width_m)))
        for site in t.sites:
            w.leaf("site", ("site", site))
        w.close("spatial")
    w.close("tendon")
    if model.couplings:
        w.open("equality")
        for c in model.couplings:
            w.leaf("joint", ("joint1", c.joint1), ("joint2", c.joint2))
        w.close("equality")
    w.open("actuator")
    for a in model.motors:
        limit = f"0 {num(a.force_max_n)}"
        w.leaf("motor", ("name", a.name), ("tendon", a.tendon), ("gear", "-1"),
               ("ctrlrange", limit), ("forcerange", limit))
    w.close("actuator")
    w.open("sensor")
    for t in model.tendons:
        w.leaf("tendonpos", ("name", f"{t.name}-length"), ("tendon", t.name))
    for site in model.fingertips:
        w.leaf("framepos", ("name", site), ("objtype", "site"), ("objname", site))
    w.close("sensor")
    w.close("mujoco")
    return ("\n".join(w.lines) + "\n").encode("utf-8")

"""What fabgen asks of a slicer for one object or region, and the one translation into each slicer's keys.

A :class:`PrintIntent` says, in fabgen's own terms, every setting the bending
stiffness of a printed flexure depends on; :func:`slicer_settings` writes it
in the keys and value forms of PrusaSlicer 2.5, OrcaSlicer / Bambu Studio and
Cura 4.13. The 3MF writer (per object and per modifier volume), the profiles
(plate and per-flexure) and the CuraEngine test all call it, so the three
cannot drift apart.

Why these settings (measured with PrusaSlicer 2.5 on the 2.5 mm flexure; see
``tests/test_prusaslicer.py``): with only the density written per object, a
typical user profile (0.2 mm layers, 2-3 perimeters, 5 top / 4 bottom solid
layers) printed 9 of 12 layers solid and the 35 % flexure deposited 0.99 of
the 100 % one's bending-weighted material. A per-object density is only
honoured if nothing else fills the plate: the walls, the solid layers and
their minimum thickness, ``solid_infill_below_area`` (a 21 × 13 mm region is
below PrusaSlicer's 70 mm² default on edge), the pattern and angle, infill
combined every N layers, the layer height (which sets the printed
thickness), the line widths (a wider perimeter is more of the section), and
the features that add material on their own (extra perimeters, thin walls,
vertical-shell thickening, infill only where needed, solid infill every N
layers). All of them travel with each object.

Scopes: ``"object"`` is what a slicer accepts per object; ``"volume"`` what
it accepts per modifier volume or part (no layer height); ``"global"`` adds
what is print-wide only (PrusaSlicer's and Orca's first-layer height, Cura's
layer heights).

Cura notes: headless CuraEngine takes every setting's ``default_value``
from ``fdmprinter.def.json`` and never evaluates the ``value`` formulas the
Cura front end uses, so the derived settings are written too:
``infill_line_distance`` (the formula of ``fdmprinter.def.json`` 4.13:
``line_width * 100 / density`` times 2 for grid), ``initial_bottom_layers``,
``wall_thickness``, the shell thicknesses and ``infill_sparse_thickness``.
Cura's per-node ``extruder_nr`` is 0-based; PrusaSlicer's and Orca's
``extruder`` is 1-based.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from fabgen.errors import ExportError

SLICERS = ("prusaslicer", "orcaslicer", "cura")
SCOPES = ("object", "volume", "global")

PATTERNS = {
    "rectilinear": {"prusaslicer": "rectilinear", "orcaslicer": "zig-zag", "cura": "lines"},
    "grid": {"prusaslicer": "grid", "orcaslicer": "grid", "cura": "grid"},
    "gyroid": {"prusaslicer": "gyroid", "orcaslicer": "gyroid", "cura": "gyroid"},
}
"""fabgen's pattern names and each slicer's (Orca calls rectilinear ``zig-zag``)."""

CURA_LINE_DISTANCE_FACTOR = {"lines": 1.0, "grid": 2.0, "gyroid": 1.0}
"""The pattern factor of ``infill_line_distance`` in ``fdmprinter.def.json`` (Cura 4.13)."""


@dataclass(frozen=True)
class PrintIntent:
    """Settings of one object or region in fabgen's terms; None leaves the slicer's own value.

    Attributes:
        infill_pct: Sparse-infill density, 0-100.
        layer_height_mm: Layer height (per object in PrusaSlicer and Orca,
            print-wide in Cura).
        first_layer_height_mm: First-layer height (print-wide in every slicer).
        walls: Perimeters / wall loops.
        top_layers, bottom_layers: Solid layers at the top and bottom.
        min_shell_thickness_mm: Minimum top and bottom shell thickness (0: the
            layer counts alone decide).
        solid_infill_below_area_mm2: Regions smaller than this print solid.
        pattern: ``"rectilinear"``, ``"grid"`` or ``"gyroid"``.
        angle_deg: Infill angle (rectilinear alternates it with +90° each layer).
        infill_every_layers: Sparse infill combined over this many layers.
        line_width_mm: Every extrusion width (walls, infill, solid infill).
        plain: Pin what changes the material by itself: no extra perimeters,
            thin walls, vertical-shell thickening, infill only where needed,
            solid infill every N layers or gap fill; classic (not Arachne)
            walls; the infill anchors and overlap of PrusaSlicer's defaults.
        extruder: 1-based extruder (tool) number.
        infill_mesh: Cura only: this mesh replaces the infill of the meshes it
            overlaps (an infill mesh), with its own settings.
    """

    infill_pct: float | None = None
    layer_height_mm: float | None = None
    first_layer_height_mm: float | None = None
    walls: int | None = None
    top_layers: int | None = None
    bottom_layers: int | None = None
    min_shell_thickness_mm: float | None = None
    solid_infill_below_area_mm2: float | None = None
    pattern: str | None = None
    angle_deg: float | None = None
    infill_every_layers: int | None = None
    line_width_mm: float | None = None
    plain: bool = False
    extruder: int | None = None
    infill_mesh: bool = False

    def __post_init__(self) -> None:
        problems = []
        if self.infill_pct is not None and not (math.isfinite(self.infill_pct) and 0 <= self.infill_pct <= 100):
            problems.append(f"infill {self.infill_pct!r} % is outside 0-100 %")
        for name in ("layer_height_mm", "first_layer_height_mm", "line_width_mm"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                problems.append(f"{name} {value!r} must be positive")
        for name in ("min_shell_thickness_mm", "solid_infill_below_area_mm2", "angle_deg"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value) or (name != "angle_deg" and value is not None
                                                                  and value < 0):
                problems.append(f"{name} {value!r} must be a finite number >= 0")
        for name, low in (("walls", 0), ("top_layers", 0), ("bottom_layers", 0), ("infill_every_layers", 1),
                          ("extruder", 1)):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, int) or isinstance(value, bool) or value < low):
                problems.append(f"{name} {value!r} must be an integer >= {low}")
        if self.pattern is not None and self.pattern not in PATTERNS:
            problems.append(f"pattern {self.pattern!r} is not one of {', '.join(PATTERNS)}")
        if problems:
            raise ExportError("print intent: " + "; ".join(problems))

    def with_(self, **changes) -> "PrintIntent":
        """A copy with some fields changed."""
        return replace(self, **changes)

    def is_empty(self) -> bool:
        return all(getattr(self, f.name) in (None, False) for f in fields(self))


_ANCHORS = {
    "prusaslicer": {"infill_anchor": "600%", "infill_anchor_max": "50", "infill_overlap": "25%"},
    "orcaslicer": {"infill_anchor": "600%", "infill_anchor_max": "50", "infill_wall_overlap": "25%"},
    "cura": {"infill_overlap": "25", "zig_zaggify_infill": "True"},
}
"""How sparse lines end at the wall, pinned to PrusaSlicer 2.5's defaults: measured on the 35 % flexure,
``infill_anchor = 0`` alone cut its free-length sparse infill by 8.6 % (``infill_overlap = 40%``: +0.5 %).
Cura's nearest is connecting the line ends along the wall (``zig_zaggify_infill``): without it CuraEngine
4.13 deposits exactly in proportion to the density, and its 35 %/100 % ratio fell 9 % below
PrusaSlicer's (0.350 against 0.384); with it, within 1 %."""


def _num(value: float) -> str:
    """Shortest text of a number (``0.25``, ``45``, ``0``)."""
    text = f"{float(value):.10g}"
    return "0" if text in ("-0", "0") else text


def format_infill(infill_pct: float, slicer: str) -> str:
    """A density in a slicer's own form: ``"33.6%"`` for PrusaSlicer and Orca, ``"33.6"`` for Cura.

    The one percent formatter of every file fabgen writes. PrusaSlicer reads a
    ``fill_density`` without ``%`` as a legacy fraction (``"40"`` would become
    4000 %), so the sign is never left out there. Raises ExportError outside 0-100 %.
    """
    value = float(infill_pct)
    if not (math.isfinite(value) and 0.0 <= value <= 100.0):
        raise ExportError(f"infill {infill_pct!r} % is outside 0-100 %")
    text = _num(value)
    return text if slicer == "cura" else text + "%"


_ALL, _NOT_VOLUME, _GLOBAL = SCOPES, ("object", "global"), ("global",)

_KEYS = {
    "prusaslicer": (
        ("layer_height_mm", ("layer_height",), _num, _NOT_VOLUME),
        ("first_layer_height_mm", ("first_layer_height",), _num, _GLOBAL),
        ("walls", ("perimeters",), str, _ALL),
        ("top_layers", ("top_solid_layers",), str, _ALL),
        ("bottom_layers", ("bottom_solid_layers",), str, _ALL),
        ("infill_every_layers", ("infill_every_layers",), str, _ALL),
        ("min_shell_thickness_mm", ("top_solid_min_thickness", "bottom_solid_min_thickness"), _num, _ALL),
        ("solid_infill_below_area_mm2", ("solid_infill_below_area",), _num, _ALL),
        ("pattern", ("fill_pattern",), lambda p: PATTERNS[p]["prusaslicer"], _ALL),
        ("angle_deg", ("fill_angle",), _num, _ALL),
        ("line_width_mm", ("extrusion_width",), _num, _NOT_VOLUME),
        ("line_width_mm", ("perimeter_extrusion_width", "external_perimeter_extrusion_width", "infill_extrusion_width",
                           "solid_infill_extrusion_width", "top_infill_extrusion_width"), _num, _ALL),
    ),
    "orcaslicer": (
        ("layer_height_mm", ("layer_height",), _num, _NOT_VOLUME),
        ("first_layer_height_mm", ("initial_layer_print_height",), _num, _GLOBAL),
        ("walls", ("wall_loops",), str, _ALL),
        ("top_layers", ("top_shell_layers",), str, _ALL),
        ("bottom_layers", ("bottom_shell_layers",), str, _ALL),
        ("min_shell_thickness_mm", ("top_shell_thickness", "bottom_shell_thickness"), _num, _ALL),
        ("solid_infill_below_area_mm2", ("minimum_sparse_infill_area",), _num, _ALL),
        ("pattern", ("sparse_infill_pattern",), lambda p: PATTERNS[p]["orcaslicer"], _ALL),
        ("angle_deg", ("infill_direction",), _num, _ALL),
        ("line_width_mm", ("line_width", "outer_wall_line_width", "inner_wall_line_width", "sparse_infill_line_width",
                           "internal_solid_infill_line_width", "top_surface_line_width"), _num, _ALL),
    ),
}
"""PrusaSlicer's and Orca's key(s) for each intent field, the value form, and the scopes that take them."""

_PLAIN = {
    "prusaslicer": ({"extra_perimeters": "0", "thin_walls": "0", "ensure_vertical_shell_thickness": "0",
                     "solid_infill_every_layers": "0", "gap_fill_enabled": "0"},
                    {"infill_only_where_needed": "0", "perimeter_generator": "classic"}),
    "orcaslicer": ({"detect_thin_wall": "0", "ensure_vertical_shell_thickness": "none", "alternate_extra_wall": "0",
                    "extra_perimeters_on_overhangs": "0", "wall_generator": "classic"}, {}),
}
"""What ``plain`` pins, per slicer: settings any scope takes, and object-level ones (PrusaSlicer)."""


def _keyed(intent: PrintIntent, slicer: str, scope: str) -> dict[str, str]:
    """PrusaSlicer's or Orca's settings: the table, then what is not one key per field."""
    out: dict[str, str] = {}
    for name, keys, form, scopes in _KEYS[slicer]:
        value = getattr(intent, name)
        if value is not None and scope in scopes:
            out.update(dict.fromkeys(keys, form(value)))
    if slicer == "orcaslicer" and intent.infill_every_layers is not None:  # Orca combines up to a height
        combine = intent.infill_every_layers > 1 and intent.layer_height_mm is not None
        out["infill_combination"] = "1" if combine else "0"
        if combine:
            out["infill_combination_max_layer_height"] = _num(intent.infill_every_layers * intent.layer_height_mm)
    if intent.plain:
        anywhere, object_level = _PLAIN[slicer]
        out.update({**anywhere, **_ANCHORS[slicer], **(object_level if scope != "volume" else {})})
    if intent.infill_pct is not None:
        out[{"prusaslicer": "fill_density", "orcaslicer": "sparse_infill_density"}[slicer]] = \
            format_infill(intent.infill_pct, slicer)
    if intent.extruder is not None:
        out["extruder"] = str(intent.extruder)
    return out


def cura_line_distance_mm(infill_pct: float, line_width_mm: float, cura_pattern: str) -> float:
    """``infill_line_distance`` as the Cura front end derives it (``fdmprinter.def.json`` 4.13)."""
    if infill_pct <= 0:
        return 0.0
    return line_width_mm * 100.0 / infill_pct * CURA_LINE_DISTANCE_FACTOR[cura_pattern]


def _cura_shells(intent: PrintIntent, out: dict[str, str]) -> None:
    height = intent.layer_height_mm
    for side, layers in (("top", intent.top_layers), ("bottom", intent.bottom_layers)):
        if layers is None:
            continue
        out[f"{side}_layers"] = str(layers)
        if side == "bottom":
            out["initial_bottom_layers"] = str(layers)
        if height is not None:
            thickness = max(layers * height, intent.min_shell_thickness_mm or 0.0)
            out[f"{side}_thickness"] = _num(thickness)
    if "top_thickness" in out and out.get("top_thickness") == out.get("bottom_thickness"):
        out["top_bottom_thickness"] = out["top_thickness"]


def _cura(intent: PrintIntent, scope: str) -> dict[str, str]:
    out: dict[str, str] = {}
    if scope == "global":
        if intent.layer_height_mm is not None:
            out["layer_height"] = _num(intent.layer_height_mm)
        if intent.first_layer_height_mm is not None:
            out["layer_height_0"] = _num(intent.first_layer_height_mm)
    width = intent.line_width_mm
    if intent.walls is not None:
        out["wall_line_count"] = str(intent.walls)
        if width is not None:
            out["wall_thickness"] = _num(intent.walls * width)
    _cura_shells(intent, out)
    if intent.solid_infill_below_area_mm2 is not None:
        out["min_infill_area"] = _num(intent.solid_infill_below_area_mm2)
    pattern = PATTERNS[intent.pattern]["cura"] if intent.pattern is not None else None
    if pattern is not None:
        out["infill_pattern"] = pattern
    if intent.angle_deg is not None and pattern != "gyroid":
        angles = [intent.angle_deg, intent.angle_deg + 90] if pattern in (None, "lines") else [intent.angle_deg]
        out["infill_angles"] = "[" + ",".join(_num(a % 360) for a in angles) + "]"
    if intent.infill_every_layers is not None and intent.layer_height_mm is not None:
        out["infill_sparse_thickness"] = _num(intent.infill_every_layers * intent.layer_height_mm)
    if width is not None:
        out.update({key: _num(width) for key in ("line_width", "wall_line_width", "wall_line_width_0",
                                                  "wall_line_width_x", "infill_line_width", "skin_line_width")})
    if intent.plain:
        out.update({"skin_edge_support_layers": "0", "roofing_layer_count": "0", "infill_wall_line_count": "0",
                    "fill_outline_gaps": "False", "infill_support_enabled": "False", **_ANCHORS["cura"]})
    if intent.infill_pct is not None:
        out["infill_sparse_density"] = format_infill(intent.infill_pct, "cura")
        if width is not None:
            out["infill_line_distance"] = _num(cura_line_distance_mm(intent.infill_pct, width, pattern or "lines"))
    if intent.infill_mesh:  # Cura's advice: an infill mesh prints no walls and no skins of its own
        out.update({"infill_mesh": "True", "infill_mesh_order": "1", "wall_line_count": "0", "wall_thickness": "0",
                    "top_layers": "0", "bottom_layers": "0", "initial_bottom_layers": "0", **_ANCHORS["cura"]})
    if intent.extruder is not None:
        out["extruder_nr"] = str(intent.extruder - 1)
    return out


_WRITERS = {"prusaslicer": lambda i, s: _keyed(i, "prusaslicer", s),
            "orcaslicer": lambda i, s: _keyed(i, "orcaslicer", s), "cura": _cura}


def slicer_settings(intent: PrintIntent, slicer: str, scope: str = "object") -> dict[str, str]:
    """``intent`` in ``slicer``'s own keys and value forms (a new dict; unset fields are left out).

    Args:
        intent: What to ask for.
        slicer: ``"prusaslicer"``, ``"orcaslicer"`` or ``"cura"``.
        scope: ``"object"`` (per-object metadata), ``"volume"`` (a modifier
            volume or part: no layer heights) or ``"global"`` (a profile or a
            plate's print configuration: adds the first-layer height, and
            Cura's layer heights).

    Raises:
        ExportError: unknown slicer or scope.
    """
    if slicer not in _WRITERS:
        raise ExportError(f"unknown slicer {slicer!r}, expected one of {', '.join(SLICERS)}")
    if scope not in SCOPES:
        raise ExportError(f"unknown settings scope {scope!r}, expected one of {', '.join(SCOPES)}")
    return _WRITERS[slicer](intent, scope)


FLEXURE_LINE_WIDTH_FACTOR = 1.125
"""Extrusion width of every flexure line, as a multiple of the nozzle (0.45 mm for 0.4 mm)."""


def flexure_intent(infill_pct: float | None, layer_height_mm: float, *, nozzle_mm: float = 0.4,
                   extruder: int | None = None) -> PrintIntent:
    """The thin-flexure settings the k(infill) table is applied with (see the module docstring).

    One wall, no solid layers and no minimum shell, no solid small regions,
    rectilinear at 45° every layer, one line width, nothing that adds
    material by itself, first layer as thick as the others (so the plate is
    ``thickness / layer_height`` equal layers).
    """
    return PrintIntent(infill_pct=infill_pct, layer_height_mm=layer_height_mm, first_layer_height_mm=layer_height_mm,
                       walls=1, top_layers=0, bottom_layers=0, min_shell_thickness_mm=0.0,
                       solid_infill_below_area_mm2=0.0, pattern="rectilinear", angle_deg=45.0, infill_every_layers=1,
                       line_width_mm=round(FLEXURE_LINE_WIDTH_FACTOR * nozzle_mm, 6), plain=True, extruder=extruder)


def tab_intent(*, nozzle_mm: float = 0.4, extruder: int | None = None) -> PrintIntent:
    """A tab modifier: the flexure's region inside a link pocket prints 100 % (it grips, it does not bend).

    Only the density changes: in PrusaSlicer and Orca the tab keeps the
    object's one wall (a modifier's perimeters would be the region's own);
    for Cura it is an infill mesh, which prints no walls or skins of its own.
    """
    return PrintIntent(infill_pct=100.0, pattern="rectilinear",
                       line_width_mm=round(FLEXURE_LINE_WIDTH_FACTOR * nozzle_mm, 6), extruder=extruder,
                       infill_mesh=True)

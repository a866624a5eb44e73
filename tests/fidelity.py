"""Test helper: plates made from a real build's parts, and what a slicer deposits in each flexure.

The parts come from ``fabgen.pipeline.build`` (the STLs, in print
orientation, and the manifest's ``print_transform`` and ``shape``); the
plates are laid out and written with fabgen's export API, so the tests need
nothing of the fabrication stage beyond its files.

Figures per flexure (:class:`FlexureFigures`), from the G-code's extruding
moves, split along the flexure's length by where they lie:

- ``layers``: layers the object prints, and the top of the last one;
- ``perimeter``, ``solid``, ``sparse``: filament (mm) of each kind in the
  free length ``l`` (between the tabs), the part that bends;
- ``proxy``: the bending proxy, filament in the free length weighted by the
  squared distance of its layer's middle from the flexure's mid-plane
  (``Σ e (z_mid - t/2)²``, mm³), which grows like the section's second
  moment of area;
- ``solid_layers``: layers with any solid-infill extrusion in the free length;
- ``tab_sparse``: infill filament in the two tabs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabgen.export.plate import layout_plate, tab_modifiers
from fabgen.export.print_intent import flexure_intent, tab_intent
from fabgen.export.stl import read_stl

FILAMENT_AREA_MM2 = np.pi * (1.75 / 2) ** 2


@dataclass(frozen=True)
class Part:
    name: str
    role: str
    vertices_mm: np.ndarray  # local (design) frame
    faces: np.ndarray
    shape: dict
    infill_pct: float | None


def built_parts(folder: Path) -> list[Part]:
    """The parts of one finger's build folder, back in their design frame (from the STL and ``print_transform``)."""
    manifest = json.loads((folder / "manifest.json").read_text())
    parts = []
    for row in manifest["parts"]:
        vertices, faces = read_stl((folder / row["file"]).read_bytes())
        transform = np.array(row["print_transform"], dtype=float)
        local = (vertices - transform[:3, 3]) @ transform[:3, :3]
        parts.append(Part(Path(row["file"]).stem, row["role"], local, faces, row["shape"], row["infill_pct"]))
    return parts


def write_tpu_plate(work: Path, parts: list[Part], layer_height_mm: float):
    """The TPU plate (:func:`flexure_plate`) and fabgen's PrusaSlicer plate profile, written into ``work``."""
    from fabgen.export.slicer_profile import export_prusa_ini, plate_print_config, profile_template, profile_values
    from fabgen.export.threemf import export_3mf

    items = flexure_plate(parts, layer_height_mm)
    plate = work / "sixth-tpu.3mf"
    plate.write_bytes(export_3mf(items, plate_name="sixth-tpu",
                                 print_config=plate_print_config("tpu", layer_height_mm=layer_height_mm)))
    profile = work / "prusaslicer-tpu-plate.ini"
    profile.write_bytes(export_prusa_ini(profile_template("prusaslicer", "tpu"), profile_values(
        "prusaslicer", "tpu", name=profile.stem, layer_height_mm=layer_height_mm)))
    return items, plate, profile


def write_ini(path: Path, settings: dict[str, str]) -> Path:
    """A PrusaSlicer ``.ini`` of ``key = value`` lines."""
    path.write_text("".join(f"{key} = {value}\n" for key, value in settings.items()))
    return path


def tabs_of(part: Part, extruder: int | None = None):
    shape = part.shape
    return tab_modifiers(shape["length_mm"], shape["tab_mm"], shape["thickness_mm"], shape["width_mm"],
                         tab_intent(extruder=extruder))


def flexure_plate(parts: list[Part], layer_height_mm: float, *, tabs: bool = True, plate_name: str = "sixth-tpu"):
    """The TPU plate: every flexure flat, with its whole intent and (``tabs``) its solid tab modifiers."""
    flexures = [p for p in parts if p.role == "flexure"]
    return layout_plate([(p.name, p.vertices_mm, p.faces) for p in flexures], "flat-flexure",
                        intent={p.name: flexure_intent(p.infill_pct, layer_height_mm) for p in flexures},
                        modifiers={p.name: tabs_of(p) for p in flexures} if tabs else None, plate_name=plate_name)


@dataclass(frozen=True)
class FlexureFigures:
    name: str
    infill_pct: float
    layers: int
    top_mm: float
    perimeter: float
    solid: float
    sparse: float
    proxy: float
    solid_layers: int
    sparse_layers: int
    tab_sparse: float


def flexure_figures(path, item, part: Part, features: dict[str, tuple[str, ...]], label: str | None = None,
                    origin=None, axis=None) -> FlexureFigures:
    """What ``path`` (a :class:`gcode.Toolpath`) deposits in one flexure placed as ``item``."""
    shape = part.shape
    tab, length, thickness = shape["tab_mm"], shape["length_mm"], shape["thickness_mm"]
    rotation = np.asarray(item.transform)[:3, :3]
    origin = np.asarray(item.transform)[:2, 3] if origin is None else np.asarray(origin, dtype=float)
    axis = rotation[:2, 0] if axis is None else np.asarray(axis, dtype=float)  # local x on the bed
    name = label or item.name
    mine = path.mask(name)
    free = (tab, tab + length)

    def kind(which: str, x_range=free) -> np.ndarray:
        return path.clipped_e(path.mask(name, features[which]), x_range, origin, axis)

    middle = path.z - path.height / 2
    everything = path.clipped_e(mine, free, origin, axis)
    solid = kind("solid")
    sparse = kind("sparse")
    layers = np.unique(np.round(path.z[mine], 6))
    solid_layers = sum(1 for z in layers if solid[np.isclose(path.z, z)].sum() > 1e-9)
    sparse_layers = sum(1 for z in layers if sparse[np.isclose(path.z, z)].sum() > 1e-9)
    tabs = kind("sparse", (-1.0, tab)).sum() + kind("sparse", (tab + length, 2 * tab + length + 1.0)).sum()
    return FlexureFigures(
        name=item.name, infill_pct=float(part.infill_pct), layers=len(layers), top_mm=float(layers.max()),
        perimeter=float(kind("perimeter").sum()), solid=float(solid.sum()), sparse=float(sparse.sum()),
        proxy=float((everything * (middle - thickness / 2) ** 2).sum()), solid_layers=solid_layers,
        sparse_layers=sparse_layers, tab_sparse=float(tabs))


def solid_fill_filament_mm(part: Part, wall_mm: float) -> float:
    """Filament that fills both tabs' interior solid: the tab less its end wall, the width less two walls."""
    shape = part.shape
    area = (shape["tab_mm"] - wall_mm) * (shape["width_mm"] - 2 * wall_mm)
    return 2 * area * shape["thickness_mm"] / FILAMENT_AREA_MM2


def free_fill_filament_mm(part: Part, wall_mm: float) -> float:
    """Filament that would fill the free length's interior solid (the width less two walls)."""
    shape = part.shape
    return shape["length_mm"] * (shape["width_mm"] - 2 * wall_mm) * shape["thickness_mm"] / FILAMENT_AREA_MM2


def table(rows: list[FlexureFigures], title: str) -> str:
    """The figures as a plain text table (for the test output and the closing note)."""
    lines = [title, f"{'flexure':<12}{'infill%':>8}{'layers':>7}{'top mm':>7}{'perim':>8}{'solid':>8}"
                    f"{'sparse':>9}{'proxy':>9}{'solid L':>8}{'tabs':>8}"]
    lines += [f"{r.name:<12}{r.infill_pct:>8.1f}{r.layers:>7d}{r.top_mm:>7.2f}{r.perimeter:>8.2f}{r.solid:>8.2f}"
              f"{r.sparse:>9.2f}{r.proxy:>9.2f}{r.solid_layers:>8d}{r.tab_sparse:>8.2f}" for r in rows]
    return "\n".join(lines)

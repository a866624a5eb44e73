"""Checks of a 3MF plate: its objects are the parts' meshes, carry their infill, and lie apart on the bed."""

from __future__ import annotations

from typing import Iterator

import numpy as np

from ..enums import PrintMaterial, Slicer
from ..manifest import PlateRecord
from .model import DIMENSION_TOLERANCE_FRAC, FingerPart, bounds_error, relative_error


def _percent(text: str | None, slicer: str) -> float | None:
    """An infill value as a slicer reads it: PrusaSlicer and Orca need the '%' sign."""
    if text is None:
        return None
    text = text.strip()
    if slicer != Slicer.CURA:
        if not text.endswith("%"):
            return None  # PrusaSlicer would read a bare number as a fraction
        text = text[:-1]
    try:
        return float(text)
    except ValueError:
        return None


def plate_checks(plate: PlateRecord, data: bytes, parts: dict[str, FingerPart],
                  infill_by_name: dict[str, float]) -> Iterator[tuple]:
    from ..export.threemf import read_3mf
    from ..geometry.measure import transform_points
    from ..geometry.mesh import mesh_volume

    objects = read_3mf(data)
    listed = {o.name for o in plate.objects}
    names = {o.name for o in objects}
    mismatch = []
    worst_volume = worst_bounds = 0.0
    for obj in objects:
        part = parts.get(obj.name)
        if part is None:
            mismatch.append(f"{obj.name}: no such part")
            continue
        if not len(obj.faces):
            mismatch.append(f"{obj.name}: no triangles")
            continue
        volume = mesh_volume(obj.vertices_mm, obj.faces)
        want = mesh_volume(part.vertices, part.faces)
        lo, hi = obj.vertices_mm.min(axis=0), obj.vertices_mm.max(axis=0)
        bounds = np.stack([part.vertices.min(axis=0), part.vertices.max(axis=0)])
        volume_error = relative_error(volume, want)
        bound_error = bounds_error(np.stack([lo, hi]), bounds)
        worst_volume, worst_bounds = max(worst_volume, volume_error), max(worst_bounds, bound_error)
        if volume_error > 1e-6 or bound_error > DIMENSION_TOLERANCE_FRAC:
            mismatch.append(f"{obj.name}: volume {volume:.6g} vs {want:.6g} mm³")
    if names != listed:
        mismatch.append(f"objects {sorted(names)} but the manifest lists {sorted(listed)}")
    yield ("plate.objects", not mismatch,
           "; ".join(mismatch) if mismatch else f"{len(objects)} objects match their STLs",
           "every object's mesh equals its part's (volume 1e-6, bounds 1e-3 rel)",
           {"worst_volume_error_frac": worst_volume, "worst_bounds_error_frac": worst_bounds})
    if plate.material is PrintMaterial.TPU:
        wrong = []
        for obj in objects:
            want = infill_by_name.get(obj.name)
            for slicer, text in obj.infill.items():
                value = _percent(text, slicer)
                if value is None or want is None or abs(value - want) > 1e-9:
                    wrong.append(f"{obj.name} {slicer} {text!r}")
        yield ("plate.infill", not wrong,
               "disagree: " + ", ".join(wrong) if wrong
               else "PrusaSlicer, Orca and Cura infill equal the manifest's for every object",
               "each object's infill = its joint's infill_pct (with '%' for PrusaSlicer and Orca)",
               {"disagreements": len(wrong)})
    bed = np.array(plate.bed_mm)
    boxes = []
    for obj in (o for o in objects if len(o.vertices_mm)):
        placed = transform_points(obj.vertices_mm, obj.transform)
        boxes.append((obj.name, placed.min(axis=0), placed.max(axis=0)))
    problems = [f"{n} outside the {bed[0]:g} x {bed[1]:g} mm bed" for n, lo, hi in boxes
                if np.any(lo[:2] < -1e-9) or np.any(hi[:2] > bed + 1e-9)]
    problems += [f"{n} not on the bed (z from {lo[2]:.3g})" for n, lo, hi in boxes if abs(lo[2]) > 1e-6]
    if boxes:  # every pair at once: footprints overlap when each starts before the other ends
        lo = np.array([b[1][:2] for b in boxes])
        hi = np.array([b[2][:2] for b in boxes])
        apart = np.any(lo[:, None, :] >= hi[None, :, :], axis=2) | np.any(lo[None, :, :] >= hi[:, None, :], axis=2)
        for i, j in zip(*np.nonzero(np.triu(~apart, k=1))):
            problems.append(f"{boxes[i][0]} overlaps {boxes[j][0]}")
    yield ("plate.layout", not problems, "; ".join(problems) if problems else
           f"{len(boxes)} objects apart, on the bed", "no overlaps, inside the bed, resting on z = 0",
           {"problems": len(problems)})

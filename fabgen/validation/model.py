"""A finger as validate sees it: the manifest's records and each part's mesh read back from its STL."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Mapping

import numpy as np

from ..errors import FabgenError, ValidationInputError
from ..manifest import FingerManifest, PartRecord

#: largest relative difference of bounds and volume from the manifest's
DIMENSION_TOLERANCE_FRAC = 1e-3
#: how far a measured fit clearance may be from the design's (mesh tolerance), mm
FIT_TOLERANCE_MM = 0.01
#: material volume below which two solids count as not touching (float32 round-off), mm³
CONTACT_VOLUME_MM3 = 1e-3


def relative_error(measured: float, wanted: float) -> float:
    """``|measured / wanted - 1|``; infinite when ``wanted`` is 0 and ``measured`` is not (a tampered record)."""
    measured, wanted = float(measured), float(wanted)
    if wanted == 0:
        return 0.0 if measured == 0 else math.inf
    return abs(measured / wanted - 1)


def bounds_error(measured: np.ndarray, wanted: np.ndarray) -> float:
    """Largest difference of two (2, 3) bounds, relative to the wanted bounds' largest extent."""
    scale = float(np.max(wanted[1] - wanted[0]))
    return relative_error(float(np.max(np.abs(measured - wanted))) + scale, scale)


def mm_text(value: float) -> str:
    return "none" if not math.isfinite(value) else f"{value:.4g} mm"


@dataclass(frozen=True, eq=False)
class FingerPart:
    """One part: what the manifest says about it and its mesh, back in the part's local frame."""

    record: PartRecord
    vertices: np.ndarray
    faces: np.ndarray

    @property
    def stem(self) -> str:
        return self.record.stem

    @property
    def shape(self):
        return self.record.shape

    @cached_property
    def solid(self):
        """The mesh as a manifold3d solid, made once per part (check its status before use)."""
        from ..geometry.measure import to_manifold

        return to_manifold(self.vertices, self.faces)

    @cached_property
    def hull_xy(self) -> np.ndarray:
        """Convex hull of the part's outline in the bending plane (for the motion check)."""
        from ..geometry.contact import outline_hull_xy

        return outline_hull_xy(self.vertices)


def load_finger(prefix: str, files: Mapping[str, bytes], manifest: FingerManifest) -> dict[str, FingerPart]:
    """A finger's parts' meshes (in their local frames), by file stem."""
    from ..export.stl import read_stl

    parts = {}
    for record in manifest.parts:
        path = f"{prefix}{record.file}"
        if path not in files:
            raise ValidationInputError(f"{path}: listed in the manifest but missing")
        try:
            vertices, faces = read_stl(files[path])
        except FabgenError as error:
            raise ValidationInputError(f"{path}: {error}") from None
        transform = np.array(record.print_transform)  # STLs are stored in print orientation
        parts[record.stem] = FingerPart(record, (vertices - transform[:3, 3]) @ transform[:3, :3], faces)
    return parts

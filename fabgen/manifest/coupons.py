"""The coupon manifest (``coupons.json``): what ``fabgen calibrate coupons`` made, for ``calibrate fit``.

Its own record type beside the finger's :class:`~fabgen.manifest.FingerManifest`,
with its own version key ``fabgen_coupons``, read through the same generic
codec (:mod:`fabgen.manifest.codec`): one :class:`~fabgen.errors.ManifestError`
line naming the file and the field for anything that cannot be read.

Conventions the fit relies on (the README's "Calibrate your printer"):

- lengths along a lever (``hole_distances_mm``, ``lever_com_mm``, ``tab_com_mm``)
  are measured from the lever's face, which is where the flexure's free
  length ends, not from the tab's end inside the pocket;
- ``*_across_mm`` is the offset perpendicular to the lever, toward the side the
  weights pull away from (up, with the coupon straight);
- masses come from the meshes' volumes and the stated densities
  (``abs_density_g_per_cm3``, ``tpu_density_g_per_cm3``); the levers are
  printed solid (100 % infill per object) so that this holds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal, Mapping

from fabgen.enums import PrintMaterial, Slicer
from fabgen.errors import ManifestError
from fabgen.geometry.shapes import FlexureShape
from fabgen.manifest.codec import _Bad, _got, _no_constants, _record, to_json
from fabgen.manifest.records import DesignRecord, PlateRecord, Vec3

COUPONS_VERSION = 1
"""Version of ``coupons.json``'s layout, written as ``fabgen_coupons``."""

Direction = Literal["load", "unload"]
Channel = Literal["drum", "straight", "switched"]


@dataclass(frozen=True)
class CouponPrinting:
    """How the coupons' flexures are printed: what a table measured on them is valid for."""

    printer: str
    nozzle_mm: float
    layer_height_mm: float
    pattern: str
    walls: int
    flexure_settings: Mapping[Slicer, Mapping[str, str]]


@dataclass(frozen=True)
class LoadStep:
    """One planned reading: the mass to hang (g), loading or unloading, and the angle expected."""

    mass_g: float
    direction: Direction
    expected_angle_deg: float


@dataclass(frozen=True)
class CouponParts:
    """The STL files of one stiffness coupon."""

    flexure: str
    clamp: str
    lever: str


@dataclass(frozen=True)
class StiffnessCoupon:
    """One stiffness coupon: its flexure, where masses hang, its lever's own weight, its markers."""

    id: str
    infill_pct: float
    repeat: int
    flexure: FlexureShape
    parts: CouponParts
    hole_distances_mm: tuple[float, ...]  # along the lever from its face, nearest first
    hole_across_mm: tuple[float, ...]  # each hole's offset across the lever (the head's is below)
    lever_mass_g: float
    lever_com_mm: float
    lever_com_across_mm: float
    tab_mass_g: float  # the flexure's tab inside the lever's pocket (solid TPU)
    tab_com_mm: float
    free_length_mass_g: float  # the free length, estimated at its infill
    markers: tuple[int, int]  # ArUco ids on the clamp's and the lever's pad
    expected_stiffness_nmm_per_rad: float  # what the design's table predicts (for the plan)
    arm_mm: float  # the hole the plan hangs the masses from
    steps: tuple[LoadStep, ...]

    def across_mm(self, arm_mm: float) -> float:
        """The offset across the lever of the hole at ``arm_mm`` (0 when no hole is within 0.5 mm)."""
        gaps = [abs(d - arm_mm) for d in self.hole_distances_mm]
        nearest = gaps.index(min(gaps))
        return self.hole_across_mm[nearest] if gaps[nearest] <= 0.5 else 0.0


@dataclass(frozen=True)
class FrictionElement:
    """One place of the friction block where the tendon slides."""

    channel: Channel
    turning_deg: float  # the tendon's own turning inside the element (the switched channel's bends)
    wraps_deg: tuple[float, ...]  # the wraps to set up outside it, one reading each
    drum_radius_mm: float | None


@dataclass(frozen=True)
class FrictionCoupon:
    part: str
    tendon_diameter_mm: float
    channel_diameter_mm: float
    masses_g: tuple[float, ...]  # suggested hanging masses
    elements: tuple[FrictionElement, ...]


@dataclass(frozen=True)
class CouponPartRecord:
    file: str
    material: PrintMaterial
    infill_pct: float | None  # a per-object infill in the plates; None: the plate's
    volume_mm3: float
    mass_g: float  # at the stated density, solid
    bounds_mm: tuple[Vec3, Vec3]


@dataclass(frozen=True)
class CouponManifest:
    """Everything ``fabgen calibrate coupons`` says about the coupons it made (``coupons.json``)."""

    design: DesignRecord
    printing: CouponPrinting
    abs_density_g_per_cm3: float
    tpu_density_g_per_cm3: float
    planning_table: str  # the table whose k the plan expects
    working_range_rad: float  # the design's largest joint angle
    marker_dictionary: str
    marker_mm: float
    stiffness: tuple[StiffnessCoupon, ...]
    friction: FrictionCoupon
    parts: tuple[CouponPartRecord, ...]
    plates: tuple[PlateRecord, ...]
    profiles: tuple[str, ...]
    warnings: tuple[str, ...]

    def coupon(self, coupon_id: str) -> "StiffnessCoupon | None":
        return next((c for c in self.stiffness if c.id == coupon_id), None)

    def element(self, channel: str) -> FrictionElement | None:
        return next((e for e in self.friction.elements if e.channel == channel), None)


def coupon_manifest_json(manifest: CouponManifest) -> dict:
    """The document of ``coupons.json`` (bytes: :func:`fabgen.export.jsondoc.export_json`)."""
    return {"fabgen_coupons": COUPONS_VERSION, **to_json(manifest)}


def _consistent(m: CouponManifest) -> None:
    ids = [c.id for c in m.stiffness]
    for i, coupon in enumerate(m.stiffness):
        if ids.index(coupon.id) != i:
            raise _Bad(f"stiffness[{i}].id", f"{coupon.id!r} appears twice")
        if not coupon.hole_distances_mm or len(coupon.hole_across_mm) != len(coupon.hole_distances_mm):
            raise _Bad(f"stiffness[{i}].hole_across_mm", "must list one offset per hole (and a hole at least)")


def read_coupon_manifest(data: bytes, name: str = "coupons.json") -> CouponManifest:
    """The records of a ``coupons.json``; :class:`ManifestError` names ``name`` and the bad field."""
    try:
        document = json.loads(data.decode("utf-8"), parse_constant=_no_constants)
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        raise ManifestError(f"{name}: not a fabgen coupon manifest ({error})") from None
    if not isinstance(document, dict) or "fabgen_coupons" not in document:
        raise ManifestError(f"{name}: not a fabgen coupon manifest (no fabgen_coupons version); "
                            "give the folder fabgen calibrate coupons wrote")
    version = document["fabgen_coupons"]
    if version != COUPONS_VERSION or isinstance(version, bool):
        raise ManifestError(f"{name}: fabgen_coupons: this fabgen reads version {COUPONS_VERSION}, "
                            f"got {_got(version)}; make the coupons again with fabgen calibrate coupons")
    body = {key: value for key, value in document.items() if key != "fabgen_coupons"}
    try:
        manifest = _record(CouponManifest, body, "")
        _consistent(manifest)
    except _Bad as bad:
        raise ManifestError(f"{name}: {bad.path}: {bad.reason}") from None
    return manifest

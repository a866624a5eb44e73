"""The manifest's frozen records: one finger, its joints, parts, plates and predicted motion.

Arrays are nested tuples of floats (immutable, comparable with ``==``, and what
JSON holds); :func:`frozen` makes them from numpy arrays. A per-sample value
that does not exist (a joint that did not move) is ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import Literal, Mapping, Union

import numpy as np

from fabgen.enums import (ChannelKind, DesignMethod, InfillMapping, Match, PartRole, PrintMaterial,
                          ScaleMode, Side, Slicer, TendonModel, Termination)
from fabgen.geometry.shapes import FlexureShape, LinkShape
from fabgen.manifest.loads import LoadsRecord

Floats = tuple[float, ...]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Row4 = tuple[float, float, float, float]
Matrix4 = tuple[Row4, Row4, Row4, Row4]  # acts on column vectors: out = M @ [x, y, z, 1]
Shape = Union[LinkShape, FlexureShape]

FRAME = ("origin on the flexure mid-plane at the distal face of the base link; "
         "x along the straight finger, y toward the side straight routing curls it")


# ---------------------------------------------------------------- records

@dataclass(frozen=True)
class DesignRecord:
    """The design file a finger was built from, pinned by SHA-256 (and its target file's)."""

    name: str
    file: str
    sha256: str
    target_file: str
    target_sha256: str  # "" for inline rows, which the design's hash covers


@dataclass(frozen=True)
class TableProvenance:
    """Which print settings the k(infill) table was measured with ("unknown" for Table I), and what to do."""

    table: str
    source: str
    measured_with_print_settings: str  # "unknown" when the table does not say
    printed_with: str  # where the settings fabgen prints with are recorded
    note: str
    calibration: str  # how to make a table for one's own printer


@dataclass(frozen=True)
class MaterialRecord:
    table: str
    mapping: InfillMapping
    infill_step_pct: float
    table_print_settings: str  # what the table says it was printed with
    table_provenance: TableProvenance
    table_sha256: str = ""  # of the table's text (a built-in table's package data too)
    table_method: str = ""  # how its k was measured (a calibrated table's method column), "" if not stated


@dataclass(frozen=True)
class PrinterRecord:
    """The design's printer and the flexure layers chosen for it (every plate's first layer is as thick)."""

    nozzle_mm: float
    layer_step_mm: float
    bed_mm: Vec2
    layer_height_mm: float  # the flexures' layer height, and the first layer's
    flexure_layers: int  # thickness = flexure_layers x layer_height_mm


@dataclass(frozen=True)
class ActuationRecord:
    """The user's actuation (Remark 1) and the tendon force the designed finger needs."""

    scale: ScaleMode  # design's actuation.scale
    max_force_n: float | None  # design's actuation.max_force_n; None when not given
    scale_factor: float  # stiffness and force = factor x the target's (Remark 1)
    force_needed_at_last_sample_n: float  # tendon force at the last, fullest target sample


@dataclass(frozen=True)
class ChecksRecord:
    min_wall_mm: float


@dataclass(frozen=True)
class StiffnessSpread:
    """Remark 2: how much one joint's per-sample stiffness varies (at the finger's scale).

    The file's own copy of :class:`fabgen.mechanics.stiffness.JointSpread`, scaled by
    Remark 1's factor: the manifest does not import mechanics, so a change there
    cannot change the file's layout without a version bump here.
    """

    min_nmm_per_rad: float
    max_nmm_per_rad: float
    cv: float  # standard deviation / |mean|
    samples_used: int
    samples_left_out: int


@dataclass(frozen=True)
class PlateRef:
    """Where a joint's flexure is on the TPU plate."""

    file: str
    object_id: int
    object: str


@dataclass(frozen=True)
class JointRecord:
    index: int  # 1-based, proximal to distal
    routing: Side
    stiffness_nmm_per_rad: float  # designed (consistent form of eq. 9)
    stiffness_eq9_nmm_per_rad: float  # eq. (9) as printed
    stiffness_eq9_difference_pct: float
    stiffness_quantised_nmm_per_rad: float  # what the printed infill gives
    infill_exact_pct: float
    infill_pct: float  # to print
    young_modulus_mpa: float | None  # None: the table has no such column (a calibrated table)
    lateral_stiffness_nmm_per_rad: float | None
    torsional_stiffness_nmm_per_rad: float | None
    stiffness_spread: StiffnessSpread
    max_angle_rad: float
    flexure_part: str
    link_part: str
    plate: PlateRef
    print_settings: Mapping[Slicer, Mapping[str, str]]  # the plate's settings the flexure prints with
    play_rad: float  # angular play the fit leaves the joint (both pockets), PlayRecord's model
    infill_rounded_pct: float  # infill_exact_pct rounded to the step (plain rounding)


@dataclass(frozen=True)
class LengthTerm:
    """One term of a sum of lengths, named."""

    name: str
    length_mm: float


@dataclass(frozen=True)
class TendonRecord:
    travel_mm: float  # pulled at the last sample: sum of eq. (10)
    rest_length_mm: float  # inside the straight finger, base face to anchor
    diameter_mm: float
    channel_diameter_mm: float
    material: str  # the line, as the design names it
    termination: Termination
    cut_length_mm: float  # to cut: the sum of cut_length_terms
    cut_length_terms: tuple[LengthTerm, ...]
    friction_mu: float  # capstan coefficient in the channels (module.tendon.friction.mu)


@dataclass(frozen=True)
class PlayRecord:
    """Angular play of the joints from the fit, and how far it lets the fingertip move (worst case)."""

    model: str  # in words
    per_joint_rad: Floats  # at the design's fit
    tip_at_rest_mm: float
    tip_at_full_force_mm: float
    pin_limit_per_joint_rad: Floats | None  # the most the pins allow, however loose the slot prints
    pin_limit_tip_at_rest_mm: float | None
    pin_limit_tip_at_full_force_mm: float | None


@dataclass(frozen=True)
class BomItem:
    """One line of the bill of materials."""

    item: str  # a part's file stem, or what to buy
    kind: Literal["printed", "pin", "screw", "nut", "tendon", "sleeve"]
    quantity: int
    description: str
    material: str
    plate: str | None  # printed parts: the 3MF plate that holds it (None: print its STL)
    infill_pct: float | None  # printed flexures
    print_time_s: float | None  # None: not known until sliced
    length_mm: float | None  # pins, screws, the tendon


@dataclass(frozen=True)
class AssemblyStep:
    """One numbered step of the assembly sheet; ``drawing`` names the drawing that goes with it."""

    number: int
    title: str
    text: str
    parts: tuple[str, ...]  # the part stems it uses
    drawing: Literal["coupon", "flexures", "pins", "routing", "mount", "threading", "ruler"]


@dataclass(frozen=True)
class RulerPoint:
    force_n: float  # tendon force
    mass_g: float  # the mass that hangs that force
    fingertip_mm: Vec2  # where the fingertip should be (finger frame)
    tolerance_mm: float  # how far off it may be, across the band
    band_mm: tuple[Vec2, ...]  # the tips with every flexure 10 % softer to 10 % stiffer (along the path)


@dataclass(frozen=True)
class RulerCheck:
    """A check a maker does with a ruler: hang a mass on the tendon, measure the fingertip."""

    setup: str  # how to hold the finger, in words
    points: tuple[RulerPoint, ...]


@dataclass(frozen=True)
class PartRecord:
    """One printed part: its file, what it is, its measures and the shape it was built from."""

    file: str  # "parts/<stem>.stl", relative to the finger's folder
    role: PartRole
    module: int  # 0 for the base, the joint index for a flexure
    material: PrintMaterial
    infill_pct: float | None  # flexures; None for links
    volume_mm3: float
    bounds_mm: tuple[Vec3, Vec3]  # in the part's local frame
    triangles: int
    shape: Shape
    print_transform: Matrix4  # local frame -> the STL's print orientation
    tendon_route_mm: tuple[Vec3, ...] | None  # links: the tendon's axis at rest, local frame
    print_orientation: Literal["flat-flexure", "link-upright", "link-side"]
    channel_turning_rad: float | None  # links: beta, the total turning of the channel's axis (the capstan's angle)

    @property
    def stem(self) -> str:
        return PurePosixPath(self.file).stem

    @property
    def channel(self) -> ChannelKind | None:
        return self.shape.channel_kind if isinstance(self.shape, LinkShape) else None


SlicerSettings = Mapping[Slicer, Mapping[str, str]]  # per slicer, its keys and values as written
PlateLayout = Literal["prusaslicer", "components"]
PlateMaterial = Literal["TPU", "ABS", "TPU+ABS"]


@dataclass(frozen=True)
class PlateModifier:
    """A settings region of a plate object (a flexure's tab), with what each slicer prints inside it."""

    name: str
    settings: SlicerSettings  # the plate's slicers


@dataclass(frozen=True)
class PlateObject:
    id: int
    name: str
    infill_pct: float | None
    transform: Matrix4  # placement on the bed
    extruder: int | None  # 1-based; None: the slicer's default
    settings: SlicerSettings  # the object's own settings for the plate's slicers
    modifiers: tuple[PlateModifier, ...]


@dataclass(frozen=True)
class PlateRecord:
    file: str
    material: PlateMaterial
    bed_mm: Vec2
    orientation: Literal["flat-flexure", "link-upright", "mixed"]  # mixed: see each part's print_orientation
    layout: PlateLayout  # prusaslicer: <name>.3mf; components: <name>-orca.3mf (Orca, Bambu Studio, Cura)
    slicers: tuple[Slicer, ...]  # the slicers the file is for
    objects: tuple[PlateObject, ...]


@dataclass(frozen=True)
class PredictionRecord:
    """Forward statics at the target's (scaled) forces, per sample, in the finger frame."""

    frame: str
    force_n: Floats
    target_fingertip_mm: tuple[Vec2, ...]
    fingertip_mm: tuple[Vec2, ...]  # the printed (quantised) finger
    error_mm: Floats
    designed_fingertip_mm: tuple[Vec2, ...]  # before quantisation
    designed_error_mm: Floats
    joint_angles_rad: tuple[Floats, ...]  # samples x joints, printed finger
    per_sample_stiffness_nmm_per_rad: tuple[tuple[float | None, ...], ...]  # (samples - 1) x joints
    extending_fingertip_mm: tuple[Vec2 | None, ...]  # the printed finger letting the tendon out
    extending_error_mm: tuple[float | None, ...]  # None where that branch leaves the model's range


@dataclass(frozen=True)
class ErrorMetrics:
    rms_error_mm: float
    max_error_mm: float
    end_error_mm: float


@dataclass(frozen=True)
class MetricsRecord:
    """Fingertip error: continuous design, plain rounding, the printed lattice point, extending."""

    before_quantisation: ErrorMetrics  # the continuous (designed) stiffness
    after_quantisation: ErrorMetrics  # the printed finger: the chosen lattice point
    plain_rounding: ErrorMetrics  # the designed infill rounded joint by joint
    extending: ErrorMetrics | None  # the printed finger letting the tendon out (friction)


@dataclass(frozen=True)
class IKRecord:
    """The paper's method: how well its inverse kinematics met each sample."""

    residual_mm: Floats
    max_residual_mm: float


@dataclass(frozen=True)
class FitRecord:
    """The constant-stiffness fit: what the path determines (joint numbers are 1-based)."""

    match: Match
    sensitivity_mm_per_log_k: Floats
    sensitivity_normalised: Floats
    identifiability_mm_per_log_k: Floats
    poorly_determined_joints: tuple[int, ...]
    routing_changed_from_papers_method: tuple[int, ...]
    ratio_span_at_material_limit: bool
    warning: str | None
    runner_up_routing: tuple[Side, ...] | None  # the best design with another routing
    runner_up_rms_error_mm: float | None
    routing_warning: str | None  # the runner-up tracks within 2x: the path does not fix the routing
    routings_searched: int  # distinct routings fitted inside the material's bounds


@dataclass(frozen=True)
class EllipseRecord:
    """The 95 % ellipse of the printed fingertip at one target sample, over the tolerances."""

    centre_mm: Vec2
    semi_axes_mm: Vec2  # major, minor
    angle_rad: float  # of the major axis from x


@dataclass(frozen=True)
class ToleranceSourceRecord:
    """One fabrication error the tolerance analysis samples, and what it alone does to the tip."""

    name: str
    spread: str  # what is sampled, in words and numbers
    rms_spread_mm: float  # RMS over samples and target samples of the tip's distance to nominal
    share: float  # of the sum of the sources' squared spreads


@dataclass(frozen=True)
class ToleranceRecord:
    """``fabgen tolerance`` as the build ran it: the printed finger under fabrication errors."""

    samples: int
    seed: int
    rms_spread_mm: float  # all sources together
    outside_range: int  # samples whose finger left the statics' range at some force
    sources: tuple[ToleranceSourceRecord, ...]  # largest spread first: the sensitivity ranking
    ellipses: tuple[EllipseRecord, ...]  # per target sample


@dataclass(frozen=True)
class DesignMethodRecord:
    method: DesignMethod
    ik: IKRecord | None = None  # paper's method
    fit: FitRecord | None = None  # fit


@dataclass(frozen=True)
class FingerManifest:
    """Everything ``fabgen build`` says about one finger (``manifest.json``)."""

    design: DesignRecord
    finger: str
    modules: int
    tendon_model: TendonModel
    material: MaterialRecord
    actuation: ActuationRecord
    checks: ChecksRecord
    printer: PrinterRecord
    joints: tuple[JointRecord, ...]
    tendon: TendonRecord
    prediction: PredictionRecord
    metrics: MetricsRecord
    design_method: DesignMethodRecord
    play: PlayRecord
    bom: tuple[BomItem, ...]
    assembly: tuple[AssemblyStep, ...]
    ruler_check: RulerCheck
    parts: tuple[PartRecord, ...]
    plates: tuple[PlateRecord, ...]
    profiles: tuple[str, ...]
    warnings: tuple[str, ...]
    tolerance: ToleranceRecord | None = None  # the build's tolerance analysis
    loads: LoadsRecord | None = None  # masses, weight, grasp, actuator (manifest/loads.py)

    @property
    def sides(self) -> tuple[Side, ...]:
        """Each joint's routing side, proximal to distal."""
        return tuple(j.routing for j in self.joints)

    @property
    def link_parts(self) -> tuple[PartRecord, ...]:
        """The base, every link and the tip, by module (0 to n)."""
        return tuple(sorted((p for p in self.parts if p.role not in (PartRole.FLEXURE, PartRole.COUPON)),
                            key=lambda p: p.module))

    @property
    def flexure_parts(self) -> tuple[PartRecord, ...]:
        """Every joint's flexure, by joint (1 to n)."""
        return tuple(sorted((p for p in self.parts if p.role is PartRole.FLEXURE),
                            key=lambda p: p.module))


def frozen(array, missing_as_none: bool = False):
    """A number or numpy array as a float or nested tuples of floats (NaN as None if asked)."""
    def freeze(value):
        if isinstance(value, list):
            return tuple(freeze(v) for v in value)
        return None if missing_as_none and not math.isfinite(value) else value

    return freeze(np.asarray(array, dtype=float).tolist())


def coupon_parts(manifest: FingerManifest) -> tuple[PartRecord, ...]:
    """The fit-test pair (pocket block first), or () when the design asked for none."""
    return tuple(sorted((p for p in manifest.parts if p.role is PartRole.COUPON),
                        key=lambda p: not isinstance(p.shape, LinkShape)))

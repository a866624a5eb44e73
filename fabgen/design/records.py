"""The frozen records a design file is read into, and the caps on what it may ask for."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..enums import DesignMethod, InfillMapping, Match, Routing, ScaleMode, TendonModel
from ..materials import MaterialTable
from .assembly import AssemblySpec
from ..materials.process import WholeLayers
from .loads import LoadsSpec
from .printer import PrinterSpec
from .simulation import MountSpec, SimulationSpec

FORMAT_VERSION = 1
#: how far the first fingertip sample may be from the straight finger's tip, mm
REST_TIP_TOLERANCE_MM = 0.01


@dataclass(frozen=True)
class Limits:
    """What a design may ask for (the README's "Limits" section states the same numbers).

    Every cap bounds memory and time on hostile input and keeps the arithmetic
    far from overflow; each is far beyond any finger one can print.
    """

    design_file_bytes: int = 256 * 1024  # the YAML; templates are < 2 kB
    csv_file_bytes: int = 1024 * 1024  # a trajectory or material table
    yaml_depth: int = 32  # nested mappings and lists (a design needs 7)
    int_digits: int = 1000  # of a YAML integer (Python converts at most 4300)
    name_chars: int = 64  # names become folder and file names (file systems allow 255 bytes)
    fingers: int = 16
    modules: int = 100  # per finger
    samples: int = 1000  # rows of a trajectory
    table_rows: int = 1000  # rows of a material table
    length_mm: tuple[float, float] = (0.01, 500.0)  # every length
    clearance_mm: tuple[float, float] = (0.0, 500.0)  # clearances and chamfers may be 0
    force_n: tuple[float, float] = (1e-6, 1e4)  # actuation.max_force_n
    sample_force: tuple[float, float] = (0.0, 1e6)  # f_n of a trajectory (its shape is what counts)
    joint_angle_rad: float = math.pi  # |q| of a joint trajectory
    friction_mu: float = 1.0  # module.tendon.friction.mu and tolerances.mu_range
    tolerance_samples: int = 100_000  # tolerances.samples and fabgen tolerance --samples
    quoted_chars: int = 60  # of a bad value in a message
    nozzle_mm: tuple[float, float] = (0.1, 2.0)  # printer.nozzle_mm
    layer_step_mm: tuple[float, float] = (0.001, 1.0)  # printer.layer_step_mm: at most 1000 allowed heights
    bed_mm: tuple[float, float] = (10.0, 2000.0)  # printer.bed_mm, each side


LIMITS = Limits()


@dataclass(frozen=True)
class FlexureSpec:
    """TPU flexure: free bending length, thickness, width, and the tab in each link pocket."""

    length_mm: float = 13.0
    thickness_mm: float = 2.5
    width_mm: float = 21.0
    tab_mm: float = 4.0


@dataclass(frozen=True)
class LinkSpec:
    """ABS link: length (between the flexures it joins), height (bending direction), width."""

    length_mm: float = 14.0
    height_mm: float = 16.0
    width_mm: float = 25.0


@dataclass(frozen=True)
class TendonSpec:
    """Tendon: offset ``h`` from the flexure mid-plane (eq. 10), diameter, channel clearance."""

    offset_mm: float = 6.0
    diameter_mm: float = 1.0
    clearance_mm: float = 0.3
    chamfer_mm: float = 0.4

    @property
    def channel_diameter_mm(self) -> float:
        return self.diameter_mm + self.clearance_mm


#: fields that may be 0 (every other length must be positive)
NON_NEGATIVE = frozenset({"clearance_mm", "chamfer_mm"})


@dataclass(frozen=True)
class FrictionSpec:
    """``module.tendon.friction``: the capstan coefficient of the tendon in its channels."""

    mu: float = 0.0


@dataclass(frozen=True)
class ModuleSpec:
    flexure: FlexureSpec = FlexureSpec()
    link: LinkSpec = LinkSpec()
    tendon: TendonSpec = TendonSpec()
    friction: FrictionSpec = FrictionSpec()  # read from module.tendon.friction (design/tolerances.py)


@dataclass(frozen=True)
class ToleranceSpec:
    """``tolerances:``: the fabrication errors ``fabgen tolerance`` samples (README, Tolerances)."""

    infill_sd_pct: float = 1.0  # achieved infill against the request, percentage points
    thickness_sd_mm: float = 0.05  # flexure thickness
    joint_play_rad: float | None = None  # per pocket, +-; None: from the pockets' geometry
    mu_range: tuple[float, float] = (0.04, 0.13)  # the tendon's friction coefficient, uniform
    samples: int = 200  # the build's own run
    seed: int = 0


@dataclass(frozen=True)
class MaterialSpec:
    table: MaterialTable
    mapping: InfillMapping = InfillMapping.PCHIP
    infill_step_pct: float = 1.0


@dataclass(frozen=True)
class ActuationSpec:
    scale: ScaleMode = ScaleMode.FIT_MATERIAL
    max_force_n: float | None = None
    spool_radius_mm: float = 10.0  # the actuator's spool: torque and rotation (design/loads.py)
    closing_time_s: float = 1.0  # how fast it closes the finger: the power it needs


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Target samples: tendon force (N,) and joint angles (N × n); sample 0 is the rest pose."""

    source: str
    force_n: np.ndarray
    angle_rad: np.ndarray
    sha256: str = ""  # of the file's text, so a manifest pins the exact target


@dataclass(frozen=True, eq=False)
class FingertipTrajectory:
    """Target fingertip samples: force (N,), position (N × 2) in the finger frame, optional heading.

    The frame: origin on the flexure mid-plane at the distal face of the base
    link, x along the straight finger, y toward the side straight routing curls
    it; the fingertip is the distal end of the tip link. Sample 0 is the rest
    pose: the straight finger's tip, heading 0.
    """

    source: str
    force_n: np.ndarray
    xy_mm: np.ndarray
    phi_rad: np.ndarray | None
    sha256: str = ""  # of the file's text ("" for inline rows, which the design's hash covers)


@dataclass(frozen=True, eq=False)
class FingerSpec:
    name: str
    field: str  # e.g. "fingers[0]", for messages
    modules: tuple[ModuleSpec, ...]
    base_link: LinkSpec
    routing: tuple[Routing, ...]
    tendon_model: TendonModel
    actuation: ActuationSpec
    target: JointTrajectory | FingertipTrajectory
    design_method: DesignMethod = DesignMethod.FIT  # fingertip targets: fit or paper
    match: Match = Match.POINTS  # fit: at the target's forces, or the path's shape only
    flexure_layers: WholeLayers | None = None  # the flexure thickness in whole layers of the printer's
    mount: MountSpec | None = None  # in the hand file; None: beside the previous finger
    module_fields: tuple[str, ...] = ()  # per module, where it is set: "fingers[0].modules[2]" or ".module"
    tolerance_mm: float | None = None  # target.tolerance_mm: the printed finger's RMS error allowed
    loads: LoadsSpec = LoadsSpec()  # gravity, measured masses, grasp samples (design/loads.py)

    @property
    def friction_mu(self) -> float:
        """The tendon's friction coefficient (the same in every module, checked on load)."""
        return self.modules[0].friction.mu

    @property
    def n_joints(self) -> int:
        return len(self.modules)

    @property
    def rest_fingertip_mm(self) -> tuple[float, float]:
        """Tip of the straight finger: every flexure and link length end to end."""
        return (straight_length_mm(self.modules), 0.0)


def straight_length_mm(modules) -> float:
    """The straight finger's length from the origin (distal face of the base link) to the tip.

    No pose of the finger reaches farther: a bent flexure's chord is shorter
    than its arc.
    """
    return float(sum(m.flexure.length_mm + m.link.length_mm for m in modules))


@dataclass(frozen=True, eq=False)
class Design:
    name: str
    path: Path
    sha256: str
    material: MaterialSpec
    fingers: tuple[FingerSpec, ...]
    min_wall_mm: float = 0.8  # printability: thinnest wall a part may have
    assembly: AssemblySpec = AssemblySpec()  # how the parts go together (design/assembly.py)
    printer: PrinterSpec = PrinterSpec()  # nozzle, z step and bed
    simulation: SimulationSpec = SimulationSpec()  # the MuJoCo files
    tolerances: ToleranceSpec = ToleranceSpec()

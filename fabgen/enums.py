"""The closed vocabularies of fabgen, one enum each (leaf module, imports nothing of fabgen).

Text-valued enums subclass ``str``: a member compares equal to its value
(``TendonModel.EXACT == "exact"``), serialises to JSON as its value and reads
back with ``TendonModel("exact")``. ``str()`` of a member is its value.

Two words that used to mean two things are now apart:

- :class:`Side` is where the tendon runs at a *joint* (``STRAIGHT`` = +1, on the
  side it curls toward; ``SWITCHED`` = -1, mirrored: ``J(q) = s T(s q)``,
  Remark 3). :class:`Routing` is what a design *asks* for a joint (``auto``
  lets the stiffness sign decide).
- :class:`ChannelKind` is the shape of a *link's* channel: ``STRAIGHT`` when
  the tendon leaves on the side it entered, ``CROSSING`` when it crosses the
  mid-plane (the link between a straight and a switched joint).
"""

from __future__ import annotations

from enum import Enum, IntEnum


class TextEnum(str, Enum):
    """An enum whose members are their text values."""

    def __str__(self) -> str:
        return str(self.value)

    @classmethod
    def values(cls) -> tuple[str, ...]:
        return tuple(member.value for member in cls)


class Side(IntEnum):
    """Side of a joint's tendon: +1 straight, -1 switched (the mirror model ``J(q) = s T(s q)``)."""

    STRAIGHT = 1
    SWITCHED = -1

    @property
    def label(self) -> str:
        """``"straight"`` or ``"switched"``."""
        return self.name.lower()

    @classmethod
    def from_label(cls, label: str) -> "Side":
        return cls[label.upper()]

    def __str__(self) -> str:
        return self.label


class Routing(TextEnum):
    """A design's routing request for one joint."""

    AUTO = "auto"
    STRAIGHT = "straight"
    SWITCHED = "switched"

    @property
    def side(self) -> Side | None:
        """The forced side, or None for ``auto`` (the stiffness sign decides, Remark 3)."""
        return None if self is Routing.AUTO else Side.from_label(self.value)


class ChannelKind(TextEnum):
    """Shape of a link's tendon channel."""

    STRAIGHT = "straight"  # leaves on the side it entered
    CROSSING = "crossing"  # crosses the mid-plane: between a straight and a switched joint


class TendonModel(TextEnum):
    """Tendon length model: ``exact`` eqs. (10)-(11), ``linear`` eq. (12) (``T = h``)."""

    EXACT = "exact"
    LINEAR = "linear"


class Branch(TextEnum):
    """Which way the tendon slides in its channels (the capstan friction's sign)."""

    FLEXING = "flexing"  # pulled: friction lowers the tension toward the tip
    EXTENDING = "extending"  # let out: friction raises it


class ScaleMode(TextEnum):
    """How Remark 1's free scale is fixed."""

    FIT_MATERIAL = "fit-material"  # stiffest joint at the top of the material's range
    FIXED_FORCE = "fixed-force"  # the force profile scaled to actuation.max_force_n


class InfillMapping(TextEnum):
    """Stiffness <-> infill on the material table."""

    PCHIP = "pchip"
    LINEAR = "linear"
    PROPORTIONAL = "proportional"


class Match(TextEnum):
    """What the fit compares for a fingertip target."""

    POINTS = "points"  # the fingertip at the target's forces
    PATH = "path"  # the distance to the target path (shape only)


class DesignMethod(TextEnum):
    """How the stiffness was designed."""

    JOINT_TRAJECTORY = "joint-trajectory"  # eq. (9) on a joint target
    FIT = "fit"  # constant-stiffness fit of a fingertip target
    PAPER = "paper"  # the paper's IK + eq. (9) mean on a fingertip target


class Slicer(TextEnum):
    """Slicers whose per-object settings fabgen writes."""

    PRUSASLICER = "prusaslicer"
    ORCASLICER = "orcaslicer"
    CURA = "cura"


class PartRole(TextEnum):
    """What a printed part is in the finger."""

    BASE = "base"
    FLEXURE = "flexure"
    LINK = "link"
    TIP = "tip"
    COUPON = "coupon"  # the fit-test pair: a pocket block and a short flexure


class Termination(TextEnum):
    """How the tendon is held at the tip."""

    KNOT = "knot"  # a stopper knot in a counterbore on the tip's distal face
    CRIMP = "crimp"  # a crimped sleeve in a counterbore of the sleeve's size


class PrintMaterial(TextEnum):
    """The filament a part is printed in."""

    TPU = "TPU"
    ABS = "ABS"


__all__ = ["Branch", "ChannelKind", "DesignMethod", "InfillMapping", "Match", "PartRole", "PrintMaterial",
           "Routing", "ScaleMode", "Side", "Slicer", "TendonModel", "Termination", "TextEnum"]

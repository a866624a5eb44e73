"""Units and shared tolerances (leaf module).

Inside the library lengths are in mm, forces in N, stiffness in N·mm/rad and
angles in rad. Names carry the unit (``length_mm``, ``angle_rad``). Angles
are converted to degrees only at the boundary with manifold3d and for display.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEG_PER_RAD = 180.0 / math.pi
STANDARD_GRAVITY_M_PER_S2 = 9.80665
"""Standard gravity: a mass of 1 g weighs 9.80665e-3 N (a hung mass, a weighed coupon)."""


def rad_to_deg(angle_rad: float) -> float:
    return angle_rad * DEG_PER_RAD


def deg_to_rad(angle_deg: float) -> float:
    return angle_deg / DEG_PER_RAD


@dataclass(frozen=True)
class Tolerances:
    """Numerical tolerances, in one frozen record."""

    #: a joint whose angle changes by less than this in a sample is not divided by (eq. 9)
    still_joint_rad: float = 1e-9
    #: Newton iteration of the joint equilibrium stops below this residual angle
    equilibrium_rad: float = 1e-13
    #: below this |q| eqs. (10)-(11) are evaluated by their Taylor series
    series_rad: float = 0.1


TOLERANCES = Tolerances()

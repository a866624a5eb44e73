"""The paper's design from a fingertip trajectory (Sec. II-A, Sec. III-B).

Inverse kinematics per sample of the target fingertip path (damped least
squares seeded from the previous sample, :func:`.ik.solve_ik`), then eq. (9)
per sample and the mean per joint, routing from the sign (Remark 3), as
:func:`.stiffness.design_stiffness` does for a joint trajectory. It is exact
only if the path is one constant stiffness can produce *and* the inverse
kinematics of the redundant chain picks the joint motion the finger really
makes; the mean of eq. (9) over samples where a joint barely moves is
dominated by outliers (Remark 2). The fit (:mod:`.fit`) asks the forward
model instead.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..enums import Routing
from .chain import Chain
from .ik import IKResult, solve_ik
from .path import FingertipTarget
from .stiffness import StiffnessDesign, design_stiffness


def paper_method(
    chain: Chain,
    target_xy_mm,
    force_n,
    phi_rad=None,
    routing: Sequence[Routing | str] | None = None,
) -> tuple[IKResult, StiffnessDesign]:
    """Inverse kinematics, then eq. (9) and Remark 3; the stiffness is in the target's force units.

    ``phi_rad`` asks the inverse kinematics for the fingertip heading too;
    ``routing`` per joint as for :func:`.stiffness.design_stiffness`.
    """
    target = FingertipTarget.of(target_xy_mm, force_n, phi_rad=phi_rad, minimum_samples=2)
    ik = solve_ik(chain, target.xy_mm, phi_rad=target.phi_rad)
    return ik, design_stiffness(chain, ik.angle_rad, target.force_n, routing)

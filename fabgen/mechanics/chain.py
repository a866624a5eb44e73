"""The planar finger chain: one record, one set of kinematics (Sec. II, eqs. 10-11).

A finger of ``n`` modules. Flexure ``i`` is a circular arc of length ``l_i``
turning by the joint angle ``q_i``; link ``i`` is rigid, of length ``a_i``; the
tendon runs at the offset ``h_i`` from the flexure's mid-plane (eq. 10). Frame:
origin on the flexure mid-plane at the distal face of the base link, x along
the straight finger, y toward the side to which straight routing curls it. The
fingertip is the distal end of the tip link; its heading is ``phi = sum_i q_i``.

The arc turning by ``q`` from heading ``theta`` moves its end by
``R(theta) c(q)``, with the chord (:func:`arc_chord_mm`)::

    c(q)  = l (sin q / q, (1 - cos q) / q)
    c'(q) = l ((q cos q - sin q) / q**2, (q sin q - 1 + cos q) / q**2)

Fingertip Jacobian. Let ``theta_j = q_1 + ... + q_j`` and ``E_j`` the distal
end of arc ``j``; everything distal of ``E_j`` turns rigidly with ``q_j``, so::

    d p / d q_j = R(theta_(j-1)) c'(q_j) + perp(p - E_j),   perp(x, y) = (-y, x)
    d phi / d q_j = 1

``c`` and ``c'`` are 0/0 at ``q = 0``: ``c`` is written with ``sinc``, which is
exact there, and ``c'`` uses its Taylor series below ``|q| < TOLERANCES.series_rad``.

The chain also carries what the statics need beyond the kinematics: the range in
which the model holds (:attr:`Chain.angle_limit_rad`: eq. 10's geometry needs the
flexure's radius ``l / q`` above ``h``, and the links first touch at
``touch_angle_rad``), and the tendon's friction in its channels (the capstan
model of :mod:`.friction`: ``friction_mu`` and each link's channel turning when
it crosses the mid-plane, ``crossing_turn_rad``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..enums import TendonModel
from ..errors import SolveError
from ..units import TOLERANCES
from .tendon import routed_delta_length_mm, routed_jacobian_mm, routed_jacobian_slope_mm

if TYPE_CHECKING:
    from .gravity import Gravity

# Taylor coefficients of c'(q) / l: odd powers of q for x, even powers for y.
_DX_COEFFS = (-1.0 / 3.0, 1.0 / 30.0, -1.0 / 840.0, 1.0 / 45360.0, -1.0 / 3991680.0)
_DY_COEFFS = (0.5, -1.0 / 8.0, 1.0 / 144.0, -1.0 / 5760.0, 1.0 / 403200.0)


def arc_chord_mm(angle_rad, length_mm) -> tuple[np.ndarray, np.ndarray]:
    """Local displacement of an arc of length ``l`` turning by ``q``: (l sin q / q, l (1 - cos q) / q).

    Exact at ``q = 0`` (``sinc``): ``(1 - cos q) / q = (q / 2) sinc(q / 2)**2``.
    """
    q = np.asarray(angle_rad, dtype=float)
    sinc_q = np.sinc(q / np.pi)  # sin(q)/q
    half = np.sinc(q / (2.0 * np.pi))  # sin(q/2)/(q/2)
    return length_mm * sinc_q, length_mm * 0.5 * q * half**2


def arc_chord_slope_mm(angle_rad, length_mm) -> tuple[np.ndarray, np.ndarray]:
    """``c'(q)`` of :func:`arc_chord_mm`, (x, y), by its Taylor series near ``q = 0``."""
    q = np.asarray(angle_rad, dtype=float)
    small = np.abs(q) < TOLERANCES.series_rad
    safe = np.where(small, 1.0, q)
    s, c = np.sin(safe), np.cos(safe)
    dx = (safe * c - s) / safe**2
    dy = (safe * s - 1.0 + c) / safe**2
    q2 = q * q
    series_x = np.zeros_like(q)
    series_y = np.zeros_like(q)
    for cx, cy in zip(reversed(_DX_COEFFS), reversed(_DY_COEFFS)):  # Horner in q**2
        series_x = series_x * q2 + cx
        series_y = series_y * q2 + cy
    return (length_mm * np.where(small, series_x * q, dx),
            length_mm * np.where(small, series_y, dy))


def flexure_pose(proximal_length_mm: float, flexure_length_mm: float, angle_rad) -> np.ndarray:
    """Planar pose(s) (..., 3, 3) of the distal link in the proximal link's frame (x from its
    proximal face): the flexure an arc of the angle from the proximal link's distal face."""
    q = np.asarray(angle_rad, dtype=float)
    dx, dy = arc_chord_mm(q, flexure_length_mm)
    c, s = np.cos(q), np.sin(q)
    pose = np.zeros(q.shape + (3, 3))
    pose[..., 0, 0], pose[..., 0, 1], pose[..., 1, 0], pose[..., 1, 1] = c, -s, s, c
    pose[..., 0, 2], pose[..., 1, 2], pose[..., 2, 2] = proximal_length_mm + dx, dy, 1.0
    return pose


def _joint_count(values, n_joints: int | None) -> int:
    sizes = {np.asarray(v).size for v in values if np.ndim(v) > 0}
    if n_joints is not None:
        sizes.add(int(n_joints))
    if len(sizes) != 1:
        raise SolveError("", "the number of joints is ambiguous: give n_joints or per-joint "
                         f"arrays of one length (got lengths {sorted(sizes)})")
    return sizes.pop()


def _read_only(value, name: str, n: int, minimum: float, strict: bool,
               finite: bool = True) -> np.ndarray:
    array = np.array(np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0
                     else np.asarray(value, dtype=float))
    if array.shape != (n,):
        raise SolveError("", f"{name} has {array.size} values for {n} joints")
    if np.any(np.isnan(array)) or (finite and not np.all(np.isfinite(array))):
        raise SolveError("", f"{name} has non-finite values")
    low = array <= minimum if strict else array < minimum
    if np.any(low):
        joint = int(np.argmax(low)) + 1
        raise SolveError("", f"{name} must be {'>' if strict else '>='} {minimum:g}, "
                         f"got {array[joint - 1]:g}", joint=joint)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Chain:
    """Planar finger chain: flexure i is a circular arc of length l_i turning by q_i, link i rigid.

    ``touch_angle_rad`` (per joint, the links being symmetric about the mid-plane:
    the same for both directions; ``inf`` when unknown) and ``friction_mu`` with
    ``crossing_turn_rad`` (per link 0 to n - 1, the turning of its channel's centre
    line were it to cross the mid-plane; the base never crosses) default to a
    frictionless chain whose links never touch.
    """

    flexure_length_mm: np.ndarray  # (n,) read-only
    offset_mm: np.ndarray  # (n,) tendon offset h_i of eq. (10)
    link_length_mm: np.ndarray  # (n,)
    model: TendonModel = TendonModel.EXACT
    touch_angle_rad: np.ndarray | None = None  # (n,) where links i - 1 and i first touch
    friction_mu: float = 0.0  # capstan friction of the tendon in its channels (:mod:`.friction`)
    crossing_turn_rad: np.ndarray | None = None  # (n,) link j's channel turning if it crosses
    gravity: "Gravity | None" = None  # the finger's own weight (:mod:`.gravity`); None: weightless

    def __post_init__(self) -> None:
        n = np.asarray(self.flexure_length_mm).size
        if self.touch_angle_rad is None:
            object.__setattr__(self, "touch_angle_rad", np.full(n, np.inf))
        if self.crossing_turn_rad is None:
            object.__setattr__(self, "crossing_turn_rad", np.zeros(n))
        for name, minimum, strict in (("flexure_length_mm", 0.0, True), ("offset_mm", 0.0, False),
                                      ("link_length_mm", 0.0, False)):
            object.__setattr__(self, name, _read_only(getattr(self, name), name, n, minimum, strict))
        for name, minimum, strict, finite in (("touch_angle_rad", 0.0, True, False),
                                              ("crossing_turn_rad", 0.0, False, True)):
            object.__setattr__(self, name, _read_only(getattr(self, name), name, n, minimum, strict,
                                                      finite))
        if n < 1:
            raise SolveError("", "a finger needs at least one joint")
        mu = self.friction_mu
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not 0 <= mu < np.inf:
            raise SolveError("", f"friction coefficient must be a finite number >= 0, got {mu!r}")
        object.__setattr__(self, "friction_mu", float(mu))
        try:
            object.__setattr__(self, "model", TendonModel(self.model))
        except ValueError:
            raise SolveError("", f"tendon model must be one of {', '.join(TendonModel.values())}, "
                             f"got {self.model!r}") from None

    @classmethod
    def of(cls, flexure_length_mm, offset_mm, link_length_mm, model=TendonModel.EXACT,
           n_joints: int | None = None, touch_angle_rad=None, friction_mu: float = 0.0,
           crossing_turn_rad=None) -> "Chain":
        """The chain; scalars broadcast to the length of the array arguments (or ``n_joints``)."""
        values = (flexure_length_mm, offset_mm, link_length_mm)
        n = _joint_count(values, n_joints)
        l, h, link = (v if np.ndim(v) else np.full(n, float(v)) for v in values)
        extra = [None if v is None else v if np.ndim(v) else np.full(n, float(v))
                 for v in (touch_angle_rad, crossing_turn_rad)]
        return cls(l, h, link, model, extra[0], friction_mu, extra[1])

    def replaced(self, **changes) -> "Chain":
        """The same chain with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)

    @property
    def radius_limit_rad(self) -> np.ndarray:
        """Per joint, ``l / h``: bent further, the tendon on the concave side would sit beyond
        the arc's centre and eq. 10's geometry no longer holds (inf without an offset)."""
        with np.errstate(divide="ignore"):
            return np.where(self.offset_mm > 0, self.flexure_length_mm / self.offset_mm, np.inf)

    @property
    def angle_limit_rad(self) -> np.ndarray:
        """Per joint, the largest ``|q|`` the model holds for (:mod:`.statics`): the smaller of
        :attr:`radius_limit_rad` and the angle at which the links first touch."""
        return np.minimum(self.radius_limit_rad, self.touch_angle_rad)

    def turning_before_rad(self, sides) -> np.ndarray:
        """Per joint i, the total turning of the channels in links 0 to i - 1 (1-based joints).

        Link j (1 <= j <= n - 1) crosses the mid-plane when joints j and j + 1 have
        different routing; it then turns the tendon by ``crossing_turn_rad[j]``,
        otherwise not at all. The base (link 0) never crosses.
        """
        s = np.asarray(sides, dtype=float).reshape(-1)
        crossing = np.concatenate([[False], s[:-1] != s[1:]])
        return np.cumsum(np.where(crossing, self.crossing_turn_rad, 0.0))

    @property
    def n_joints(self) -> int:
        return int(self.flexure_length_mm.size)

    @property
    def length_mm(self) -> float:
        """Straight finger: ``sum(l + a)``; the rest fingertip is ``(length_mm, 0)``."""
        return float(np.sum(self.flexure_length_mm + self.link_length_mm))

    def angles(self, angle_rad) -> np.ndarray:
        """``angle_rad`` as samples × joints, checked against the chain."""
        q = np.atleast_2d(np.asarray(angle_rad, dtype=float))
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise SolveError("", f"joint angles of shape {np.shape(angle_rad)} for a chain of "
                             f"{self.n_joints} joints")
        return q

    def poses_mm(self, angle_rad) -> tuple[np.ndarray, np.ndarray]:
        """Points (S, 2n+1, 2): the origin, then per module the end of its flexure and of its
        link (the last point is the fingertip); and their headings (S, 2n+1)."""
        q = self.angles(angle_rad)
        samples, n = q.shape
        theta = np.cumsum(q, axis=1)  # heading after each joint; before joint i: theta_(i-1)
        ct, st = np.cos(theta), np.sin(theta)
        cb = np.concatenate([np.ones((samples, 1)), ct[:, :-1]], axis=1)
        sb = np.concatenate([np.zeros((samples, 1)), st[:, :-1]], axis=1)
        dx, dy = arc_chord_mm(q, self.flexure_length_mm)
        points = np.zeros((samples, 2 * n + 1, 2))
        for axis, (arc, bar) in enumerate(((cb * dx - sb * dy, ct), (sb * dx + cb * dy, st))):
            steps = np.empty((samples, 2 * n))
            steps[:, 0::2], steps[:, 1::2] = arc, self.link_length_mm * bar
            points[:, 1:, axis] = np.cumsum(steps, axis=1)  # in chain order: arc 1, link 1, ...
        heading = np.zeros((samples, 2 * n + 1))
        heading[:, 1::2] = theta
        heading[:, 2::2] = theta
        return points, heading

    def tip_pose_mm(self, angle_rad) -> tuple[np.ndarray, np.ndarray]:
        """Fingertip (S, 2) and its heading ``phi = sum q`` (S,)."""
        points, heading = self.poses_mm(angle_rad)
        return points[:, -1], heading[:, -1]

    def tip_jacobian_mm(self, angle_rad) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fingertip (S, 2), ``d tip / d q`` (S, 2, n, mm/rad) and heading (S,).

        ``d p / d q_j = R(theta_(j-1)) c'(q_j) + perp(p - E_j)`` (module docstring).
        """
        q = self.angles(angle_rad)
        points, heading = self.poses_mm(q)
        tip = points[:, -1]
        dx, dy = arc_chord_slope_mm(q, self.flexure_length_mm)
        before = heading[:, 0:-1:2]
        cb, sb = np.cos(before), np.sin(before)
        lever = tip[:, None, :] - points[:, 1::2]
        jx = cb * dx - sb * dy - lever[..., 1]
        jy = sb * dx + cb * dy + lever[..., 0]
        return tip, np.stack([jx, jy], axis=1), heading[:, -1]

    # ---------------------------------------------------------------- the tendon, eqs. (10)-(11)

    def tendon_shortening_mm(self, angle_rad, sides) -> np.ndarray:
        """Per joint, the tendon's length change ``dl(s_i q_i)`` (S, n), eq. (10) or (12)."""
        return routed_delta_length_mm(self.angles(angle_rad), _sides(sides),
                                      self.flexure_length_mm, self.offset_mm, self.model)

    def tendon_jacobian_mm(self, angle_rad, sides) -> np.ndarray:
        """Per joint, ``J_i(q_i) = s_i T(s_i q_i)`` (S, n), eq. (11) or (12), mm/rad."""
        return routed_jacobian_mm(self.angles(angle_rad), _sides(sides),
                                  self.flexure_length_mm, self.offset_mm, self.model)

    def tendon_slope_mm(self, angle_rad, sides) -> np.ndarray:
        """Per joint, ``dJ_i/dq_i = T'(s_i q_i)`` (S, n), mm/rad²."""
        return routed_jacobian_slope_mm(self.angles(angle_rad), _sides(sides),
                                        self.flexure_length_mm, self.offset_mm, self.model)


def _sides(sides) -> np.ndarray:
    return np.asarray(sides, dtype=float)[None, :]

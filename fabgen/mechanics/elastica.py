"""Large-angle bending of a calibration coupon: a clamped flexure carrying a rigid lever (the elastica).

The coupon (``fabgen calibrate coupons``): the flexure's free length ``l`` is
clamped at ``s = 0`` with its tangent horizontal; at ``s = l`` it enters a rigid
lever from which weights hang. Its bending stiffness is ``EI = k l``, where
``k`` is the joint stiffness of the paper's constant-curvature module (a
moment ``M`` bends it by ``q = M / k``, the model of eqs. (9)-(12)).

**Why not ``q = m g d / k``.** The moment of a hanging weight varies along the
flexure (it is ``F (d + l - x(s))`` at ``s``), and at large angles every arm
shrinks as the lever tilts: with ``l = 13`` mm and ``d = 40`` mm the moment at
mid-length is 16 % more than ``F d`` before any tilt, and at 1 rad the arms
are ``cos 1 = 0.54`` of what they were.

**The model.** ``phi(s)`` is the downward tangent angle, ``phi(0) = 0``. Loads
``F_j`` (N, downward) hang from points ``(a_j, b_j)`` of the lever's frame:
``a`` along the lever from its face (the end of the free length), ``b`` across
it, toward the side the weights pull away from (up, when the coupon is
straight). With ``P = sum F_j`` and the lever's moment at the flexure's end
``M_L = sum F_j (a_j cos phi_L + b_j sin phi_L)``, equilibrium of the part
beyond ``s`` is::

    EI phi'(s) = M(s) = M_L + P (x_L - x(s)),    so    EI phi'' = -P cos phi.

Multiplying by ``phi'`` gives the first integral
``EI phi'^2 / 2 + P sin phi = M_L^2 / (2 EI) + P sin phi_L``, and the length::

    l = integral_0^phi_L  EI dphi / sqrt(M_L^2 + 2 EI P (sin phi_L - sin phi)).       (E)

(E) holds while ``phi' > 0`` on the whole flexure: when ``M_L >= 0`` (then
``M(s) >= M_L``) and ``0 < phi_L < pi/2``. The coupon's loads ensure it: every
hole is on or above the lever's axis. Where ``M_L < 0`` the functions here
give NaN. With the substitution
``phi = phi_L (1 - v^2)`` the integrand is smooth on ``[0, 1]`` even for a
pure tip force (``M_L = 0``, the classical elastica), so a fixed Gauss-Legendre
rule of :data:`NODES` points evaluates it to round-off; the tests check it
against the elliptic-integral solution of the tip-loaded cantilever, the
exact arc of a pure moment, and an independent energy minimisation of the
whole coupon.

:func:`stiffness_for_angle` inverts (E) for ``EI`` at a measured angle (it
increases with ``EI``: false position in a bracket that always holds);
:func:`angle_for_stiffness` solves (E) for ``phi_L`` at a given stiffness (the
first sign change on a grid, then false position). Both are vectorised over
readings. Hand-written rather than ``scipy.integrate`` and ``brentq``: a fit
evaluates thousands of readings per second this way, one numpy expression
each, where a ``solve_ivp`` shooting per reading costs about 1 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..units import STANDARD_GRAVITY_M_PER_S2


NODES = 64
"""Gauss-Legendre points of the length integral (E)."""

ROOT_TOLERANCE = 1e-14
"""Roots of (E) stop when the length is met to this fraction of ``l``."""

MAX_ANGLE_RAD = 0.5 * np.pi
"""The model holds for tip angles below this (the lever still points outward)."""

_V, _W = np.polynomial.legendre.leggauss(NODES)
_V, _W = 0.5 * (_V + 1.0), 0.5 * _W  # on [0, 1]


def weight_n(mass_g) -> np.ndarray:
    """The weight (N) of a mass in grams."""
    return np.asarray(mass_g, dtype=float) * STANDARD_GRAVITY_M_PER_S2 * 1e-3


@dataclass(frozen=True, eq=False)
class LeverLoads:
    """Downward point loads fixed in the lever's frame, per reading.

    Attributes:
        force_n: (R, J) weights, N (0 where a reading has fewer loads).
        along_mm: (R, J) ``a``: along the lever from its face (the end of the free length).
        across_mm: (R, J) ``b``: across the lever, positive on the side away from the pull.
    """

    force_n: np.ndarray
    along_mm: np.ndarray
    across_mm: np.ndarray

    @classmethod
    def of(cls, force_n, along_mm, across_mm=0.0) -> "LeverLoads":
        force = np.atleast_2d(np.asarray(force_n, dtype=float))
        along = np.broadcast_to(np.asarray(along_mm, dtype=float), force.shape)
        across = np.broadcast_to(np.asarray(across_mm, dtype=float), force.shape)
        return cls(force, np.array(along), np.array(across))

    @property
    def total_n(self) -> np.ndarray:
        """``P``: the downward force the flexure carries, per reading (R,)."""
        return self.force_n.sum(axis=1)

    def moment_nmm(self, phi_rad) -> np.ndarray:
        """``M_L``: the loads' moment about the flexure's end with the lever at ``phi_rad`` (R, ...).

        ``phi_rad`` is (R,) or (R, K); the result has its shape.
        """
        phi = np.asarray(phi_rad, dtype=float)
        extra = (slice(None),) + (None,) * (phi.ndim - 1) + (slice(None),)
        f, a, b = (x[extra] for x in (self.force_n, self.along_mm, self.across_mm))
        return np.sum(f * (a * np.cos(phi)[..., None] + b * np.sin(phi)[..., None]), axis=-1)


def length_needed_mm(ei_nmm2, phi_rad, total_n, moment_nmm) -> np.ndarray:
    """The free length (E) that a flexure of bending stiffness ``ei_nmm2`` needs to reach ``phi_rad``.

    All arguments broadcast together; ``moment_nmm`` is ``M_L`` at ``phi_rad``.
    """
    ei, phi, p, m = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                          for x in (ei_nmm2, phi_rad, total_n, moment_nmm)))
    v = _V.reshape((1,) * ei.ndim + (-1,))
    drop = np.sin(phi[..., None]) - np.sin(phi[..., None] * (1.0 - v * v))
    root = np.sqrt(m[..., None] ** 2 + 2.0 * ei[..., None] * p[..., None] * drop)
    with np.errstate(divide="ignore", invalid="ignore"):
        integrand = np.where(root > 0, 2.0 * phi[..., None] * v * ei[..., None] / root, 0.0)
    return np.where(m >= 0, integrand @ _W, np.nan)  # M_L < 0: phi' changes sign, outside (E)


def _illinois(residual, low, high, f_low, f_high, iterations: int, tolerance: float) -> np.ndarray:
    """Vectorised false position with the Illinois rule, in brackets with ``f_low < 0 <= f_high``.

    Superlinear (order about 1.44) where bisection halves: 12 to 20 steps
    reach round-off from a grid cell, against 50 for bisection.
    """
    side = np.zeros(np.shape(low), dtype=int)
    for _ in range(iterations):
        width = f_high - f_low
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(width > 0, high - f_high * (high - low) / width, 0.5 * (low + high))
        x = np.clip(x, low, high)
        fx = residual(x)
        below = fx < 0
        f_high = np.where(below & (side == -1), 0.5 * f_high, f_high)
        f_low = np.where(~below & (side == 1), 0.5 * f_low, f_low)
        low, f_low = np.where(below, x, low), np.where(below, fx, f_low)
        high, f_high = np.where(below, high, x), np.where(below, f_high, fx)
        side = np.where(below, -1, 1)
        if np.all(np.abs(fx) <= tolerance):
            break
    return np.where(np.abs(f_low) < np.abs(f_high), low, high)


def stiffness_for_angle(phi_rad, loads: LeverLoads, length_mm: float,
                        iterations: int = 40) -> np.ndarray:
    """Joint stiffness ``k = EI / l`` (N·mm/rad) that bends the coupon to ``phi_rad`` under ``loads``.

    (E) increases with ``EI``; the moment along the flexure is between ``M_L`` and
    ``M_L + P l``, so ``EI`` lies between ``M_L l / phi`` and ``(M_L + P l) l / phi``
    (equal for a pure moment, the arc). False position in that bracket, in ``log EI``.
    """
    phi = np.asarray(phi_rad, dtype=float)
    if np.any(~(phi > 0) | ~(phi < MAX_ANGLE_RAD)):
        raise ValueError("every tip angle must be in (0, pi/2)")
    p = loads.total_n
    m = loads.moment_nmm(phi)
    low = np.log(np.maximum(m, 1e-300) * length_mm / phi)
    high = np.log((m + p * length_mm) * length_mm / phi) + 1e-9

    def residual(log_ei):
        return length_needed_mm(np.exp(log_ei), phi, p, m) - length_mm

    ends = residual(low), residual(high)
    return np.exp(_illinois(residual, low, high, *ends, iterations, ROOT_TOLERANCE * length_mm)) / length_mm


def angle_for_stiffness(stiffness_nmm_per_rad, loads: LeverLoads, length_mm: float,
                        grid: int = 24, iterations: int = 30) -> np.ndarray:
    """Tip angle (rad) of the coupon with joint stiffness ``k`` (per reading, broadcast) under ``loads``.

    The smallest root of ``length_needed(phi) = l`` in ``(0, pi/2)``: the first
    sign change on a grid, refined by false position. NaN where the coupon
    would bend past ``pi/2`` (outside the model).
    """
    p = loads.total_n
    ei = np.broadcast_to(np.asarray(stiffness_nmm_per_rad, dtype=float) * length_mm, p.shape)

    def residual(phi):
        return length_needed_mm(ei, phi, p, loads.moment_nmm(phi)) - length_mm

    nodes = np.linspace(0.0, MAX_ANGLE_RAD, grid + 1)[1:] - 1e-9
    phis = np.broadcast_to(nodes, p.shape + (grid,))
    on_grid = length_needed_mm(ei[:, None], phis, p[:, None], loads.moment_nmm(phis)) - length_mm
    long_enough = on_grid >= 0
    found = long_enough.any(axis=1)
    first = np.argmax(long_enough, axis=1)
    rows = np.arange(p.size)
    high, f_high = nodes[first], on_grid[rows, first]
    low = np.where(first > 0, nodes[np.maximum(first - 1, 0)], 0.0)
    f_low = np.where(first > 0, on_grid[rows, np.maximum(first - 1, 0)], -length_mm)
    root = _illinois(residual, low, high, f_low, f_high, iterations, ROOT_TOLERANCE * length_mm)
    return np.where(found, root, np.nan)


def small_angle_angle_rad(stiffness_nmm_per_rad, loads: LeverLoads, length_mm: float) -> np.ndarray:
    """First-order beam theory: ``q = sum F (a + l/2) / k``, the moment at mid-length, lever straight.

    Exact to first order in the angle; a fit's starting point and the
    comparison that shows what the large-angle model corrects.
    """
    moment = np.sum(loads.force_n * (loads.along_mm + 0.5 * length_mm), axis=1)
    return moment / np.asarray(stiffness_nmm_per_rad, dtype=float)

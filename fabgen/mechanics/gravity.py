"""The finger's own weight: potential energy, generalised forces and their derivatives, and the sag
out of the bending plane.

Bodies. Link ``j`` (``j = 0`` the base, fixed; ``1..n`` the moving links) is rigid
with the flexure tabs held in its pockets: one body of mass ``m_j`` (g) whose centre
of mass is ``r_j`` in the link's frame (x from its proximal face, y toward the
straight tendon side, z across the width; :class:`FingerMasses`). Flexure ``i``'s
free length carries ``mu_i`` (g), spread evenly along its arc (:mod:`.chain`: length
``l_i``, turning by ``q_i``).

Potential energy. Write points of the bending plane as complex numbers ``x + i y``.
An arc of length ``l`` turning by ``q`` has its end at ``l E1(iq)`` and its centroid
at ``l E2(iq)``, with ``E1(x) = (e^x - 1) / x`` and ``E2(x) = (e^x - 1 - x) / x²``
(:func:`_series_pair`). Everything distal of the frame ``F_(k-1)`` at the distal face
of link ``k - 1`` (heading ``theta_(k-1) = q_1 + ... + q_(k-1)``) has, in that frame,
the mass moment ``B_k(q_k) + e^(i q_k) Z_(k+1)``::

    B_k(q) = mu_k l_k E2(iq) + (m_k + M_(k+1)) l_k E1(iq) + e^(iq) (m_k r_k + M_(k+1) a_k)

``M_(k+1)`` the mass of segments ``k+1..n`` (their links and arcs), ``a_k`` link ``k``'s
length. Unrolled, the finger's whole mass moment is ``Z = m_0 r_0 +
sum_k e^(i theta_(k-1)) B_k(q_k)`` (the base's centre of mass ``r_0`` in the
finger frame) and, with gravity ``G = g_x + i g_y`` in the base
frame (m/s²), the potential energy is ``V = -Re(conj(G) Z) / 1000`` in N·mm (g · mm ·
m/s² = 1e-3 N·mm).

Generalised forces and their derivatives, exact: with the tail ``T_i = sum_(k>i)
e^(i theta_(k-1)) B_k``,

    dZ / dq_i = e^(i theta_(i-1)) B_i'(q_i) + i T_i
    d²Z / dq_i dq_j = i dZ / dq_j                     (i < j)
    d²Z / dq_i² = e^(i theta_(i-1)) B_i''(q_i) - T_i

so ``Q_i = -dV/dq_i = Re(conj(G) dZ/dq_i) / 1000`` (N·mm) and ``H = dQ/dq`` (N·mm/rad),
symmetric, at the cost of one pass over the joints.

Out of the plane. Gravity's component ``g_z`` across the width bends each flexure
sideways and twists it. Joint ``i`` is taken as a hinge at its flexure's mid-arc
point ``P_i`` (tangent ``t_i``, in-plane normal ``n_i``): the weight of everything
distal of it (links ``i..n``, arcs ``i+1..n`` and the distal half of arc ``i``)
loads it with the moment ``M = g_z sum m (d_y, -d_x) / 1000`` (``d`` from ``P_i``),
whose part along ``t_i`` twists it by ``M.t / k_t`` and across it bends it sideways by
``M.n / k_l`` (the table's torsional and lateral stiffness). Small rotations add, so
the fingertip moves out of the plane by ``sum_i (w_i x (p_tip - P_i))_z``,
``w_i = (M.t / k_t) t_i + (M.n / k_l) n_i`` (:func:`out_of_plane`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: below this |q| the functions E1, E2 and their derivatives are summed as series (the closed
#: forms lose about 1e-13 to cancellation there), with this many terms (the first left out is
#: below 1e-19 of the sum)
SERIES_RAD, _TERMS = 0.5, 16
#: g · mm · m/s² in N·mm
TO_NMM = 1e-3
#: Horner coefficients of E_m^(d)(x) = sum_(n>=d) n!/(n-d)! x^(n-d) / (n+m)!, highest first
_COEFFS = {(m, d): np.array([math.factorial(n) / math.factorial(n - d) / math.factorial(n + m)
                             for n in range(_TERMS + d - 1, d - 1, -1)])
           for m in (1, 2) for d in range(3)}


def _closed(x: np.ndarray) -> tuple[np.ndarray, ...]:
    e = np.exp(x)
    return ((e - 1) / x, (x * e - e + 1) / x**2, (x**2 * e - 2 * x * e + 2 * e - 2) / x**3,
            (e - 1 - x) / x**2, (x * e - 2 * e + x + 2) / x**3,
            (x**2 * e - 4 * x * e + 6 * e - 2 * x - 6) / x**4)


def _series_pair(q: np.ndarray) -> tuple[np.ndarray, ...]:
    """``E_m(iq)`` and its first two derivatives in ``q`` for ``m = 1, 2``: six complex arrays
    (E1, E1', E1'', E2, E2', E2''), by their series where ``|q| <`` :data:`SERIES_RAD`."""
    q = np.asarray(q, dtype=float)
    small = np.abs(q) < SERIES_RAD
    x = 1j * q
    every = bool(np.all(small))
    out = [None] * 6 if every else list(_closed(np.where(small, 1.0, x)))
    if np.any(small):
        xs = x if every else x[small]
        for index, (m, d) in enumerate((m, d) for m in (1, 2) for d in range(3)):
            total = np.zeros(np.shape(xs), dtype=complex)
            for c in _COEFFS[m, d]:
                total = total * xs + c
            if every:
                out[index] = total
            else:
                out[index][small] = total
    return tuple(o * (1j**d) for o, d in zip(out, (0, 1, 2, 0, 1, 2)))  # d/dq = i d/dx


@dataclass(frozen=True, eq=False)
class FingerMasses:
    """The finger's rigid bodies and flexure arcs (module docstring).

    ``link_mass_g`` (n + 1,) and ``link_com_mm`` (n + 1, 3): link ``j`` with the tabs it
    holds, its centre of mass in its own frame (the base's, fixed, in the finger frame);
    ``arc_mass_g`` (n,): each flexure's free length, spread along its arc.
    """

    link_mass_g: np.ndarray
    link_com_mm: np.ndarray
    arc_mass_g: np.ndarray

    def __post_init__(self) -> None:
        for name in ("link_mass_g", "link_com_mm", "arc_mass_g"):
            value = np.array(getattr(self, name), dtype=float)
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        n = self.arc_mass_g.size
        if self.link_mass_g.shape != (n + 1,) or self.link_com_mm.shape != (n + 1, 3):
            raise ValueError(f"masses of {self.link_mass_g.shape} links and {n} arcs do not make a finger")
        if np.any(self.link_mass_g < 0) or np.any(self.arc_mass_g < 0):
            raise ValueError("masses must be >= 0")

    @property
    def total_g(self) -> float:
        return float(np.sum(self.link_mass_g) + np.sum(self.arc_mass_g))

    @property
    def moving_g(self) -> float:
        """Everything but the base."""
        return self.total_g - float(self.link_mass_g[0])


@dataclass(frozen=True, eq=False)
class Gravity:
    """Gravity in the finger's base frame (m/s², x along the straight finger, y toward the
    straight tendon side, z across the width) and the masses it acts on."""

    acceleration_m_per_s2: np.ndarray  # (3,)
    masses: FingerMasses

    def __post_init__(self) -> None:
        value = np.array(self.acceleration_m_per_s2, dtype=float).reshape(3)
        value.flags.writeable = False
        object.__setattr__(self, "acceleration_m_per_s2", value)

    @property
    def in_plane(self) -> complex:
        g = self.acceleration_m_per_s2
        return complex(g[0], g[1])

    @property
    def across_m_per_s2(self) -> float:
        return float(self.acceleration_m_per_s2[2])

    def scaled(self, factor: float) -> "Gravity":
        return Gravity(self.acceleration_m_per_s2 * factor, self.masses)


def _segments(chain, masses: FingerMasses, q: np.ndarray):
    """``B_k``, ``B_k'``, ``B_k''`` (..., n) and the heading before each joint (..., n)."""
    l, a = chain.flexure_length_mm, chain.link_length_mm
    m = masses.link_mass_g[1:]
    r = masses.link_com_mm[1:, 0] + 1j * masses.link_com_mm[1:, 1]
    mu = masses.arc_mass_g
    segment = m + mu
    beyond = np.concatenate([np.cumsum(segment[::-1])[::-1][1:], [0.0]])  # M_(k+1)
    e1, d1, dd1, e2, d2, dd2 = _series_pair(q)
    rot = np.exp(1j * q)
    lever = m * r + beyond * a
    b = mu * l * e2 + (m + beyond) * l * e1 + rot * lever
    db = mu * l * d2 + (m + beyond) * l * d1 + 1j * rot * lever
    ddb = mu * l * dd2 + (m + beyond) * l * dd1 - rot * lever
    theta = np.cumsum(q, axis=-1) - q
    return b, db, ddb, theta


def mass_moment(chain, masses: FingerMasses, angle_rad) -> np.ndarray:
    """The finger's mass moment ``Z`` (g·mm, complex) at joint angles (..., n)."""
    q = np.asarray(angle_rad, dtype=float)
    b, _, _, theta = _segments(chain, masses, q)
    base = masses.link_mass_g[0] * (masses.link_com_mm[0, 0] + 1j * masses.link_com_mm[0, 1])
    return base + np.sum(np.exp(1j * theta) * b, axis=-1)


def potential_nmm(chain, gravity: Gravity, angle_rad) -> np.ndarray:
    """``V`` (N·mm) at joint angles (..., n)."""
    z = mass_moment(chain, gravity.masses, angle_rad)
    return -TO_NMM * np.real(np.conj(gravity.in_plane) * z)


def generalised_force(chain, gravity: Gravity, angle_rad, hessian: bool = True):
    """``Q = -dV/dq`` (..., n) in N·mm and, with ``hessian``, ``H = dQ/dq`` (..., n, n) in N·mm/rad."""
    q = np.asarray(angle_rad, dtype=float)
    b, db, ddb, theta = _segments(chain, gravity.masses, q)
    turn = np.exp(1j * theta)
    parts = turn * b
    tail = np.cumsum(parts[..., ::-1], axis=-1)[..., ::-1] - parts  # sum over k > i
    dz = turn * db + 1j * tail
    g = np.conj(gravity.in_plane)
    force = TO_NMM * np.real(g * dz)
    if not hessian:
        return force, None
    n = q.shape[-1]
    column = TO_NMM * np.real(g * 1j * dz)  # H_ij for i < j is column[j]
    upper = np.triu(np.ones((n, n)), 1)
    h = upper * column[..., None, :]
    h = h + np.swapaxes(h, -1, -2)
    diagonal = TO_NMM * np.real(g * (turn * ddb - tail))
    idx = np.arange(n)
    h[..., idx, idx] = diagonal
    return force, h


# ---------------------------------------------------------------- out of the bending plane


@dataclass(frozen=True, eq=False)
class OutOfPlane:
    """Per sample and joint, the lateral and torsional deflection (rad), and the fingertip's sag (mm)."""

    lateral_rad: np.ndarray  # (S, n)
    torsion_rad: np.ndarray  # (S, n)
    tip_sag_mm: np.ndarray  # (S,) along +z
    moment_nmm: np.ndarray  # (S, n, 2): the in-plane moment vector at each joint


def _bodies_mm(chain, masses: FingerMasses, q: np.ndarray):
    """Positions (S, K, 2) and masses (K,) of the distal point masses of every joint, the mid-arc
    points (S, n, 2), their tangents' headings (S, n) and the fingertip (S, 2).

    Bodies: the links 1..n at their centres of mass; each arc as its two halves, each at its
    centroid (the distal half counts for its own joint). ``K = 3 n``; ``owner[k]`` is the
    joint whose distal side body k starts on.
    """
    points, heading = chain.poses_mm(q)  # (S, 2n+1, 2): origin, end of flexure 1, end of link 1...
    s, n = q.shape
    l = chain.flexure_length_mm
    start = points[:, 0:-1:2]  # (S, n) start of each flexure
    before = heading[:, 0:-1:2]
    half = 0.5 * q
    e1h, _, _, e2h, _, _ = _series_pair(half)
    start_c = start[..., 0] + 1j * start[..., 1]
    mid = start_c + np.exp(1j * before) * 0.5 * l * e1h
    proximal_half = start_c + np.exp(1j * before) * 0.5 * l * e2h
    distal_half = mid + np.exp(1j * (before + half)) * 0.5 * l * e2h
    link_frame = points[:, 1::2]  # end of flexure j = proximal face of link j
    after = heading[:, 1::2]
    com = masses.link_com_mm[1:, 0] + 1j * masses.link_com_mm[1:, 1]
    link_c = link_frame[..., 0] + 1j * link_frame[..., 1] + np.exp(1j * after) * com
    tip = points[:, -1, 0] + 1j * points[:, -1, 1]
    return link_c, proximal_half, distal_half, mid, before + half, tip


def out_of_plane(chain, gravity: Gravity, angle_rad, lateral_nmm_per_rad,
                 torsional_nmm_per_rad) -> OutOfPlane:
    """Each joint's lateral and torsional deflection under ``g_z`` and the fingertip's sag
    (module docstring), at joint angles (S, n)."""
    q = chain.angles(angle_rad)
    masses = gravity.masses
    link_c, prox, dist, mid, tangent, tip = _bodies_mm(chain, masses, q)
    half_mass = 0.5 * masses.arc_mass_g
    n = chain.n_joints
    gz = gravity.across_m_per_s2
    moment = np.zeros(q.shape + (2,))
    for i in range(n):  # distal of joint i: links i.., arc halves: distal of i, both of i+1..
        d = [(link_c[:, i:], masses.link_mass_g[1 + i:]), (dist[:, i:], half_mass[i:]),
             (prox[:, i + 1:], half_mass[i + 1:])]
        mx = sum(np.sum(w * (np.real(p) - np.real(mid[:, i, None])), axis=1) for p, w in d)
        my = sum(np.sum(w * (np.imag(p) - np.imag(mid[:, i, None])), axis=1) for p, w in d)
        moment[:, i, 0], moment[:, i, 1] = TO_NMM * gz * my, -TO_NMM * gz * mx
    t = np.stack([np.cos(tangent), np.sin(tangent)], axis=-1)
    normal = np.stack([-np.sin(tangent), np.cos(tangent)], axis=-1)
    torsion = np.sum(moment * t, axis=-1) / np.asarray(torsional_nmm_per_rad, dtype=float)
    lateral = np.sum(moment * normal, axis=-1) / np.asarray(lateral_nmm_per_rad, dtype=float)
    w = torsion[..., None] * t + lateral[..., None] * normal
    arm = tip[:, None] - mid
    sag = np.sum(w[..., 0] * np.imag(arm) - w[..., 1] * np.real(arm), axis=1)
    return OutOfPlane(lateral_rad=lateral, torsion_rad=torsion, tip_sag_mm=sag, moment_nmm=moment)

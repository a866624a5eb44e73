"""Forward statics of a single-tendon finger, inside the model's range, with tendon friction.

With one tendon each joint balances its own span's tension (eq. 6 with
``tau_a = T^T f``, eq. 3, and ``tau_p = -k q``)::

    k_i u_i = f_i T(u_i),    u_i = s_i q_i,    J_i(q) = s_i T(s_i q)

where ``f_i`` is the tension of joint i's free span: the actuator's force
``f0`` without friction, the capstan model of :mod:`.friction` with it (joint i
then depends on joints 1..i, and the joints are solved in order). In ``u`` the
equation does not depend on the routing: ``F(u) = k u - f_i T(u)`` has
``F(0) = -f_i h < 0``, so ``u > 0`` and ``|q_i| = u_i``.

**The model's range.** A root is returned only where the model holds: below
the joint's :attr:`~.chain.Chain.angle_limit_rad`, the smaller of ``l / h``
(eq. 10's geometry: the tendon on the concave side stays outside the arc's
centre while the radius ``l / q`` exceeds ``h``) and the angle at which the
links first touch (box links of heights ``H_a, H_b``:
:func:`fabgen.geometry.contact.first_touch_angle_rad`, ``2 l / H`` for equal
boxes), and never more than half a turn. ``F(limit) <= 0`` means the
equilibrium lies past the limit: it is reported, naming the joint, the force
and the limit, never returned as a number.

**The root.** ``T`` is concave on ``0 <= u <= min(l / h, pi)`` for every
ratio ``l / h`` (tested; its first inflection, at ``l / h -> inf``, is at
``u = 3.144``), so ``F`` is convex there and its root in ``(0, limit)`` is unique: a Newton iteration
from the linear model's guess ``u = f h / k`` inside the bracket
``[0, limit]``, falling back to bisection whenever a step would leave the
bracket (the bracket shrinks at every step). It converges to
:attr:`~fabgen.units.Tolerances.equilibrium_rad`. A root with ``F'(u) <= 0``
would snap (tendon stiffening exceeds the joint stiffness) and is reported too.

Everything is vectorised: stiffness ``(..., n)`` (a batch of designs) against
forces ``(S,)`` or ``(..., S)`` gives angles ``(..., S, n)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..enums import Branch, Side
from ..errors import SolveError
from ..units import TOLERANCES
from .chain import Chain
from .friction import friction_sign
from .tendon import jacobian_and_slope_mm

#: status of an equilibrium: found, or why not
OK, PAST_RADIUS, PAST_CONTACT, PAST_TURN, UNSTABLE, NOT_CONVERGED = range(6)
#: no equilibrium may turn a joint by more than half a turn (rad)
HALF_TURN_RAD = np.pi


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """Joint angles at each force, the span tensions, stability margins and a status per joint.

    Where ``status`` is not :data:`OK` the angle, tension and margin are NaN.
    """

    angle_rad: np.ndarray  # (..., S, n): q = s u
    tension_n: np.ndarray  # (..., S, n): tension of each joint's free span
    margin: np.ndarray  # (..., S, n): 1 - (f_i / k_i)(T' + sigma T / 2), the diagonal of A
    status: np.ndarray  # (..., S, n) int: OK, PAST_RADIUS, ...
    sigma: float  # -mu flexing, +mu extending
    coupling: np.ndarray | None = None  # (..., S, n, n): the whole derivative A when the finger
    # has weight (:mod:`.weighted`); None: A is lower triangular (:mod:`.friction`)

    @property
    def ok(self) -> np.ndarray:
        return self.status == OK


def limits_rad(chain: Chain) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the largest bend the statics return (the chain's :attr:`~.chain.Chain.angle_limit_rad`,
    and at most half a turn) and which limit it is."""
    limit = np.minimum(chain.angle_limit_rad, HALF_TURN_RAD)
    kind = np.where(limit == chain.radius_limit_rad, PAST_RADIUS,
                    np.where(limit == chain.touch_angle_rad, PAST_CONTACT, PAST_TURN))
    return limit, kind


def _first_guess(k, pull, l, h):
    """The root of ``k u = f (h (1 - u^2 / 8) + l u / 12)``: eq. (11) to second order, so that
    Newton's iteration needs one step fewer than from the linear model's ``f h / k``."""
    a, b = pull * h / 8.0, k - pull * l / 12.0
    root = np.sqrt(b * b + 4.0 * a * pull * h)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, 2.0 * pull * h / np.where(b + root > 0, b + root, np.inf), 0.0)


def _joint_roots(k, pull, l, h, model, limit, sigma, max_iter):
    """Roots of ``k u = pull exp(sigma u / 2) T(u)`` in ``[0, limit]`` (broadcast arrays).

    Returns ``u``, the margin ``1 - pull e^(sigma u/2) (T' + sigma T / 2) / k`` and
    status (OK, -1 past the limit, UNSTABLE or NOT_CONVERGED).
    """
    frictionless = np.ndim(sigma) == 0 and sigma == 0.0

    def force_and_slope(u):
        grow = pull if frictionless else pull * np.exp(0.5 * sigma * u)
        t, dt = jacobian_and_slope_mm(u, l, h, model)
        return k * u - grow * t, k - grow * (dt + 0.5 * sigma * t)

    top, _ = force_and_slope(limit)
    low = np.zeros(np.broadcast(k, pull, limit).shape)
    high = np.broadcast_to(limit, low.shape).copy()
    past = top <= 0.0
    u = np.clip(_first_guess(k, pull, l, h), 0.0, high)
    converged = False
    for _ in range(max_iter):
        value, slope = force_and_slope(u)
        above = value > 0.0
        high = np.where(above, u, high)
        low = np.where(above, low, u)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = u - value / slope
        # F is convex (module docstring): from the right of the root Newton's steps stay right of
        # it, so a step past the bracket restarts from the bracket's right end; bisect only
        # where the slope says the iteration cannot be trusted
        new = np.where(slope > 0.0, np.clip(newton, low, high), 0.5 * (low + high))
        new = np.where(value == 0.0, u, new)
        step = np.where(past, 0.0, np.abs(new - u))
        u = new
        if np.max(step, initial=0.0) < TOLERANCES.equilibrium_rad:
            converged = True
            break
    margin = slope / k  # at the last iterate but one: the step since is below 1e-13 rad
    status = np.where(past, -1, np.where(margin <= 0.0, UNSTABLE, OK if converged else NOT_CONVERGED))
    if not converged:
        status = np.where((status == NOT_CONVERGED) & (step < TOLERANCES.equilibrium_rad), OK, status)
    return u, margin, status


def equilibrium(chain: Chain, stiffness_nmm_per_rad, sides, force_n,
                branch: Branch | str = Branch.FLEXING, max_iter: int = 60,
                friction_mu=None) -> Equilibrium:
    """Forward statics of designs ``stiffness_nmm_per_rad`` (..., n) at ``force_n`` (S,) or (..., S).

    ``sides`` per joint (:class:`~fabgen.enums.Side`), (n,) or (..., n). ``friction_mu``
    replaces the chain's coefficient, one per design (...,) (the tolerance analysis).
    """
    k = np.asarray(stiffness_nmm_per_rad, dtype=float)
    s = np.asarray(sides, dtype=float)
    n = chain.n_joints
    if k.shape[-1:] != (n,) or s.shape[-1:] != (n,):
        raise SolveError("", f"{k.shape[-1] if k.ndim else 1} stiffness values and "
                         f"{s.shape[-1] if s.ndim else 1} sides for a chain of {n} joints")
    f = np.asarray(force_n, dtype=float)[..., :, None]
    kk = np.abs(k)[..., None, :]
    if friction_mu is None:
        sigma = friction_sign(chain.friction_mu, branch)
    else:
        sigma = (1.0 if Branch(branch) is Branch.EXTENDING else -1.0) * np.asarray(
            friction_mu, dtype=float)[..., None]  # against the samples axis
    limit, kind = limits_rad(chain)
    l, h, model = chain.flexure_length_mm, chain.offset_mm, chain.model
    if np.ndim(sigma) == 0 and sigma == 0.0:
        pull = np.broadcast_to(f, np.broadcast(f, kk).shape)
        u, margin, status = _joint_roots(kk, pull, l, h, model, limit, 0.0, max_iter)
        tension = pull
    else:
        before = (chain.turning_before_rad(s) if s.ndim == 1 else np.stack(
            [chain.turning_before_rad(row) for row in s.reshape(-1, n)]).reshape(s.shape)[..., None, :])
        shape = np.broadcast(f, kk).shape
        columns: list[tuple] = []  # per joint, contiguous: u, margin, status, tension
        wrapped = np.zeros(shape[:-1])
        for i in range(n):
            pull = f[..., 0] * np.exp(sigma * (wrapped + before[..., i]))
            ui, mi, si = _joint_roots(kk[..., i], pull, l[i], h[i], model, limit[i], sigma, max_iter)
            columns.append((ui, mi, si, pull * np.exp(0.5 * sigma * ui)))
            wrapped = wrapped + ui
        u, margin, status, tension = (np.stack(np.broadcast_arrays(*parts), axis=-1)
                                      for parts in zip(*columns))
    status = np.where(status == -1, kind, status)
    coupling = None
    if chain.gravity is not None and chain.gravity.in_plane != 0:
        u, margin, status, tension, coupling = _weighted(chain, kk, s, f, u, status, sigma)
    bad = np.any(status != OK, axis=-1, keepdims=True) if coupling is not None else status != OK
    nan = np.where(bad, np.nan, 1.0)
    return Equilibrium(angle_rad=np.sign(s)[..., None, :] * u * nan,
                       tension_n=np.broadcast_to(tension, u.shape) * nan, margin=margin * nan,
                       status=status, sigma=sigma, coupling=coupling)


def _weighted(chain: Chain, kk, s, f, u, status, sigma):
    """The finger with weight: every joint at once from the weightless pose (:mod:`.weighted`);
    the whole pose fails where one joint does."""
    from .weighted import coupled_equilibrium

    n = chain.n_joints
    before = (chain.turning_before_rad(s) if s.ndim == 1 else np.stack(
        [chain.turning_before_rad(row) for row in s.reshape(-1, n)]).reshape(s.shape)[..., None, :])
    sig = np.asarray(sigma, dtype=float)  # a number, or per design (..., 1) against the samples
    start = np.where(status == OK, u, np.nan)
    return coupled_equilibrium(chain, kk, np.sign(s)[..., None, :], f[..., 0], start, sig, before)


_REASONS = {
    PAST_RADIUS: "the equilibrium would bend the flexure past {limit:.4g} rad, where its radius "
                 "l/q falls below the tendon offset h and eq. (10) no longer holds",
    PAST_CONTACT: "the equilibrium would bend the joint past {limit:.4g} rad, where its links touch",
    PAST_TURN: "the equilibrium would turn the joint by more than half a turn",
    UNSTABLE: "no stable equilibrium (tendon stiffening exceeds the joint stiffness)",
    NOT_CONVERGED: "the equilibrium did not converge",
}


def raise_first_problem(chain: Chain, eq: Equilibrium, force_n, branch: Branch | str) -> None:
    """A :class:`SolveError` naming the first joint (then force) whose equilibrium was not found."""
    status = eq.status.reshape(-1, *eq.status.shape[-2:])
    bad = status != OK
    if not np.any(bad):
        return
    joint = int(np.argmax(np.any(bad, axis=(0, 1))))
    design = int(np.argmax(np.any(bad[..., joint], axis=1)))
    sample = int(np.argmax(bad[design, :, joint]))
    force = np.broadcast_to(np.asarray(force_n, dtype=float), eq.status.shape[:-1]).reshape(
        -1, status.shape[1])[design, sample]
    limit = limits_rad(chain)[0][joint]
    branch_text = "" if Branch(branch) is Branch.FLEXING else " while extending"
    reason = _REASONS[int(status[design, sample, joint])].format(limit=limit)
    raise SolveError("", f"at a tendon force of {force:.4g} N{branch_text}: {reason}", joint=joint + 1)


def solve_joint_angles_rad(chain: Chain, stiffness_nmm_per_rad, sides, force_n,
                           branch: Branch | str = Branch.FLEXING, max_iter: int = 60) -> np.ndarray:
    """Joint angles (samples × joints, or (..., S, n) for a batch) that balance ``force_n``.

    ``sides`` per joint: +1 straight, -1 switched (:class:`~fabgen.enums.Side`).
    Raises :class:`SolveError` naming the first joint (and force) whose equilibrium
    would leave the model's range or snap (module docstring).
    """
    eq = equilibrium(chain, stiffness_nmm_per_rad, sides, force_n, branch, max_iter)
    raise_first_problem(chain, eq, force_n, branch)
    return eq.angle_rad


__all__ = ["Equilibrium", "OK", "PAST_CONTACT", "PAST_RADIUS", "PAST_TURN", "Side", "UNSTABLE",
           "equilibrium", "limits_rad", "raise_first_problem", "solve_joint_angles_rad"]

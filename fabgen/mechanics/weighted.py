"""Forward statics of a finger that has weight: all joints at once, inside the model's range.

With gravity every joint's equilibrium gains the generalised force of the weight
(:mod:`.gravity`), virtual work: ``k_i q_i = f_i J_i(q_i) + Q_i(q)``, and ``Q_i``
depends on every joint, so the joints are solved together. In ``u = s q`` (the
mirror model of :mod:`.statics`) and divided by ``k_i``::

    Psi_i(u) = u_i - (f_i T(u_i) + s_i Q_i(q)) / k_i = 0

with ``f_i`` the span tensions of :mod:`.friction` (``|q_j|`` where the capstan
counts turning). Its derivative ``A = dPsi/du`` is the frictionless statics'
diagonal margin ``1 - (f_i / k_i)(T' + sigma sign(u_i) T / 2)``, friction's lower
triangle ``-sigma sign(u_j) f_i T_i / k_i`` (``j < i``) and the weight's full
``-s_i s_j H_ij / k_i`` (``H = dQ/dq``, :func:`.gravity.generalised_force`).

The solve: Newton's method on all joints of every design at once, sample by sample, from
the weightless pose (:func:`.statics.equilibrium`; a joint that has none there
starts straight), each step clipped into the model's range and halved until the
residual falls. The range: ``u`` up to :func:`.statics.limits_rad` (eq. 10's
radius, the links' contact, half a turn) toward the tendon and down to the
contact angle (or half a turn) away from it, where eq. 10's radius no longer
binds (the tendon is on the convex side). Where Newton's steps stall (a pose far
from the weightless one), the weight is applied in :data:`CONTINUATION` steps,
each solve started from the last.

Samples are solved in order, each from the previous sample's pose (the first from
its weightless pose): the finger under its weight can have more than one
equilibrium at a force (hanging, or curled over the top), and the one a tendon
pulled on quasi-statically reaches is the one continued from the last; where that
start finds none, the sample's weightless pose is tried. An equilibrium that would pass a limit is
reported as such, like the weightless statics'; one whose derivative ``A`` has an
eigenvalue with a real part <= 0 is unstable (without friction ``k A`` is the
total potential energy's Hessian: the pose is then no minimum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..units import TOLERANCES
from .friction import signed_span_tensions_n
from .gravity import generalised_force, potential_nmm
from .statics import HALF_TURN_RAD, NOT_CONVERGED, OK, PAST_CONTACT, PAST_TURN, UNSTABLE, limits_rad
from .tendon import delta_length_mm, jacobian_and_slope_mm

#: Newton iterations per solve; halvings of a step that does not lower the residual
MAX_ITER, HALVINGS = 60, 12
#: no Newton step turns a joint by more than this (rad)
MAX_STEP_RAD = 0.5
#: fractions of the weight applied in turn where Newton's method from the weightless pose stalls
CONTINUATION = (0.125, 0.25, 0.5, 0.75, 1.0)
#: Newton stops when no joint moved by more than this in a step (rad)
CONVERGED_RAD = 1e-12
#: a Newton step this small is taken whatever the residual does (it is round-off)
SMALL_STEP_RAD = 1e-9
#: an equilibrium is found when its residual (rad, Psi) is below this
FOUND = 1e-9


def _range(chain):
    """Per joint ``u``'s bounds and which limit each is (:mod:`.statics` status codes)."""
    high, kind_high = limits_rad(chain)
    low = -np.minimum(chain.touch_angle_rad, HALF_TURN_RAD)
    kind_low = np.where(chain.touch_angle_rad < HALF_TURN_RAD, PAST_CONTACT, PAST_TURN)
    return low, high, kind_low, kind_high


@dataclass(frozen=True, eq=False)
class _Rows:
    """The problems flattened to rows: stiffness, sides, before-turning (R, n), force and
    friction sign (R,)."""

    k: np.ndarray
    sides: np.ndarray
    before: np.ndarray
    force_n: np.ndarray
    sigma: np.ndarray

    def take(self, rows: np.ndarray) -> "_Rows":
        return _Rows(self.k[rows], self.sides[rows], self.before[rows], self.force_n[rows],
                     self.sigma[rows])


def residual(chain, gravity, p: _Rows, u, derivative: bool = True):
    """``Psi`` (R, n), ``A = dPsi/du`` (R, n, n) and the span tensions (R, n) of rows ``p``."""
    n = chain.n_joints
    s, k = p.sides, p.k
    q = s * u
    tension = signed_span_tensions_n(p.force_n, u, p.before, p.sigma)
    t, dt = jacobian_and_slope_mm(u, chain.flexure_length_mm, chain.offset_mm, chain.model)
    force, h = generalised_force(chain, gravity, q, hessian=derivative)
    psi = u - (tension * t + s * force) / k
    if not derivative:
        return psi, None, tension
    sigma = p.sigma[:, None]
    sign = np.where(u < 0, -1.0, 1.0)
    matrix = -(s[:, :, None] * s[:, None, :] * h) / k[:, :, None]
    lower = np.tril(np.ones((n, n)), -1)
    matrix = matrix - lower * ((sigma * sign)[:, None, :] * (tension * t / k)[:, :, None])
    idx = np.arange(n)
    matrix[:, idx, idx] += 1.0 - tension / k * (dt + 0.5 * sigma * sign * t)
    return psi, matrix, tension


def energy_nmm(chain, gravity, p: _Rows, u) -> np.ndarray:
    """The total potential energy of frictionless rows (R,): springs, the tendon at its force
    and the weight, ``sum k u² / 2 - f sum dl(u) + V`` (its gradient is ``k Psi``)."""
    stretch = delta_length_mm(u, chain.flexure_length_mm, chain.offset_mm, chain.model)
    return (np.sum(0.5 * p.k * u * u - p.force_n[:, None] * stretch, axis=-1)
            + potential_nmm(chain, gravity, p.sides * u))


def _direction(p: _Rows, u, psi, matrix, low, high, frictionless: bool):
    """The step: a projected Newton step on the energy, its Hessian ``k A`` shifted to be positive
    definite (frictionless), or Newton's step on ``Psi`` (with friction: there is no energy)."""
    if not frictionless:
        with np.errstate(all="ignore"):
            step = -np.linalg.solve(matrix, psi[..., None])[..., 0]
        return np.where(np.isfinite(step), step, -psi)
    g = p.k * psi
    hessian = p.k[:, :, None] * matrix
    hessian = 0.5 * (hessian + np.swapaxes(hessian, -1, -2))
    held = ((u >= high) & (g < 0)) | ((u <= low) & (g > 0))  # pressed against a bound
    free = ~held
    n = u.shape[-1]
    eye = np.eye(n)
    hessian = np.where(free[:, :, None] & free[:, None, :], hessian, 0.0) + eye * held[:, None, :]
    least = np.linalg.eigvalsh(hessian)[:, 0]
    floor = 1e-9 * np.max(np.abs(np.einsum("rii->ri", hessian)), axis=-1) + 1e-12
    shift = np.where(least < floor, floor - least, 0.0)
    return -np.linalg.solve(hessian + shift[:, None, None] * eye, (g * free)[..., None])[..., 0]


def _newton(chain, gravity, p: _Rows, u, low, high):
    """Damped Newton from ``u`` (R, n); returns ``u``, ``Psi``, ``A`` and the tensions.

    Frictionless rows descend the energy (:func:`energy_nmm`, Armijo's rule), so each step
    goes downhill and the pose found is a minimum; rows with friction lower ``|Psi|²``."""
    frictionless = bool(np.all(p.sigma == 0.0))

    def merit(sub, v, value):
        return energy_nmm(chain, gravity, sub, v) if frictionless else np.sum(value * value, axis=-1)

    psi, matrix, tension = residual(chain, gravity, p, u)
    norm = merit(p, u, psi)
    active = np.sum(psi * psi, axis=-1) > TOLERANCES.equilibrium_rad**2
    for _ in range(MAX_ITER):
        rows = np.flatnonzero(active)
        if not rows.size:
            break
        base, sub = u[rows], p.take(rows)
        step = _direction(sub, base, psi[rows], matrix[rows], low, high, frictionless)
        step *= np.minimum(1.0, MAX_STEP_RAD / np.maximum(np.max(np.abs(step), axis=-1),
                                                          1e-300))[:, None]
        slope = np.sum(p.k[rows] * psi[rows] * step, axis=-1) if frictionless else 0.0
        new_u, new_norm = base.copy(), norm[rows].copy()
        factor, pending = np.ones(rows.size), np.arange(rows.size)
        for _ in range(HALVINGS):
            candidate = np.clip(base[pending] + factor[pending, None] * step[pending], low, high)
            part = sub.take(pending)
            cpsi, _, _ = residual(chain, gravity, part, candidate, False)
            cnorm = merit(part, candidate, cpsi)
            wanted = norm[rows[pending]] + (1e-4 * factor[pending] * slope[pending]
                                            if frictionless else 0.0)
            tiny = np.max(np.abs(factor[pending, None] * step[pending]), axis=-1) < SMALL_STEP_RAD
            better = (cnorm < wanted) | tiny  # a round-off step is taken whatever it does
            new_u[pending[better]], new_norm[pending[better]] = candidate[better], cnorm[better]
            pending = pending[~better]
            if not pending.size:
                break
            factor[pending] *= 0.5
        moved = np.max(np.abs(new_u - base), axis=-1)
        done = moved < CONVERGED_RAD
        done[pending] = True  # no halving helps: at a bound, or at round-off
        u[rows], norm[rows] = new_u, new_norm
        psi[rows], matrix[rows], tension[rows] = residual(chain, gravity, sub, new_u)
        done |= np.sum(psi[rows] * psi[rows], axis=-1) <= TOLERANCES.equilibrium_rad**2
        active[rows[done]] = False
    return u, psi, matrix, tension


def coupled_equilibrium(chain, k, sides, force_n, u0, sigma, before):
    """Roots of ``Psi`` (module docstring) from the weightless ``u0`` (..., S, n), where it has one.

    Returns ``u``, margin (the diagonal of ``A``), status, tensions and ``A``, all (..., S, n[, n]).
    """
    gravity = chain.gravity
    low, high, kind_low, kind_high = _range(chain)
    shape = np.broadcast(u0, k).shape
    n = shape[-1]
    flat = lambda a, tail: np.broadcast_to(a, shape[:-1] + tail).reshape((-1,) + tail)  # noqa: E731
    p = _Rows(k=flat(k, (n,)), sides=flat(sides, (n,)), before=flat(before, (n,)),
              force_n=flat(force_n, ()), sigma=flat(sigma, ()) if np.ndim(sigma) else
              np.full(int(np.prod(shape[:-1])), float(sigma)))
    start = np.clip(np.where(np.isfinite(u0), u0, 0.0), low, high)
    start = np.broadcast_to(start, shape).reshape(-1, n).copy()
    u, psi = start.copy(), np.zeros_like(start)
    matrix, tension = np.zeros(start.shape + (n,)), np.zeros_like(start)
    found = (u, psi, matrix, tension)
    samples = shape[-2] if len(shape) > 1 else 1
    for s in range(samples):  # along the samples: the tendon pulled on from the last pose
        rows = np.arange(s, u.shape[0], samples)
        first = start[rows].copy()
        if s:
            ok = _balanced(u[rows - 1], psi[rows - 1], low, high)
            first[ok] = u[rows - 1][ok]
        _solve_rows(chain, gravity, p, rows, first, found, low, high)
        retry = rows[~_balanced(u[rows], psi[rows], low, high)] if s else rows[:0]
        if retry.size:  # from the weightless pose instead
            _solve_rows(chain, gravity, p, retry, start[retry].copy(), found, low, high, True)
    lost = np.flatnonzero(~_balanced(u, psi, low, high))
    if lost.size:  # the weight in steps, each solve from the last
        sub, uc = p.take(lost), start[lost]
        for fraction in CONTINUATION:
            uc, psic, matc, tenc = _newton(chain, gravity.scaled(fraction), sub, uc, low, high)
        better = _balanced(uc, psic, low, high)
        keep = lost[better]
        u[keep], psi[keep], matrix[keep], tension[keep] = (uc[better], psic[better],
                                                           matc[better], tenc[better])
    out = _classified(u, psi, matrix, low, high, kind_low, kind_high)
    unflat = lambda a: a.reshape(shape + a.shape[2:])  # noqa: E731
    return unflat(u), unflat(out[0]), unflat(out[1]), unflat(tension), unflat(matrix)


def _solve_rows(chain, gravity, p: _Rows, rows, first, found, low, high, only_better=False) -> None:
    """:func:`_newton` on ``rows`` from ``first``, frictionless rows apart (they descend the
    energy), into ``found`` (u, Psi, A, tensions) in place; ``only_better``: only where it
    balances."""
    u, psi, matrix, tension = found
    for part in (p.sigma[rows] == 0.0, p.sigma[rows] != 0.0):
        sub = rows[part]
        if not sub.size:
            continue
        got = _newton(chain, gravity, p.take(sub), first[part].copy(), low, high)
        keep = _balanced(got[0], got[1], low, high) if only_better else np.ones(sub.size, bool)
        u[sub[keep]], psi[sub[keep]], matrix[sub[keep]], tension[sub[keep]] = (g[keep] for g in got)


def _balanced(u, psi, low, high) -> np.ndarray:
    """Rows (R,) whose every joint balances strictly inside its range."""
    inside = (u < high * (1 - 1e-12)) & (u > low * (1 - 1e-12))
    return np.all((np.abs(psi) < FOUND) & inside, axis=-1)


def _classified(u, psi, matrix, low, high, kind_low, kind_high):
    """The margin (A's diagonal) and each joint's status (:mod:`.statics`' codes)."""
    at_high = (u >= high * (1 - 1e-12)) & (psi < 0)
    at_low = (u <= low * (1 - 1e-12)) & (psi > 0)
    # the joints not held by a limit balance: a row that fails does so at its limit, named so
    residual_ok = np.max(np.where(at_high | at_low, 0.0, np.abs(psi)), axis=-1) < FOUND
    with np.errstate(all="ignore"):
        eigen = np.linalg.eigvals(np.where(np.isfinite(matrix), matrix, 0.0))
    stable = np.min(np.real(eigen), axis=-1) > 0
    status = np.full(u.shape, OK, dtype=int)
    status = np.where(residual_ok[:, None] & ~stable[:, None], UNSTABLE, status)
    status = np.where(~residual_ok[:, None], NOT_CONVERGED, status)
    status = np.where(at_low, kind_low, status)
    status = np.where(at_high, kind_high, status)
    idx = np.arange(u.shape[-1])
    return matrix[:, idx, idx], status

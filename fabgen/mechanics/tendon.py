"""Tendon length change across one flexure joint, eqs. (10)-(12) of the paper.

The flexure of free length ``l`` bends as a circular arc of angle ``q``; the
tendon runs at distance ``h`` from the flexure's mid-plane, on the concave side
for ``q > 0``, straight between the two link faces (a chord). Eq. (10)::

    dl(q) = l - 2 r sin(q/2) (r - h) / r,   r = l / q
          = 2 h sin(q/2) + l g(q),          g(q) = 1 - 2 sin(q/2) / q

and its derivative, eq. (11) (the paper's ``l_i`` there is the flexure length ``l``)::

    T(q) = d dl / dq = h cos(q/2) + l g'(q),  g'(q) = 2 sin(q/2)/q**2 - cos(q/2)/q

Both are 0/0 at ``q = 0``; ``g`` and its derivatives are evaluated with their
Taylor series below ``|q| < TOLERANCES.series_rad`` so the functions are smooth
and exact through zero and for negative ``q``.

Eq. (12) is the linear model ``dl = h q``, ``T = h``. Its claim that ``T ≈ h``
within 9 % for ``0 <= q < 0.8 rad`` (``h = 6``, ``l = 15``) holds (worst 8.5 %
relative to ``T``), but only for ``q >= 0``: bent away from the tendon
(``q < 0``, which is what a joint with the wrong routing does) ``T`` falls
below ``h`` and the error reaches 24 % at ``q = -0.8``.

A *switched* joint has its tendon on the other side: it is the mirror image of
a straight one, ``J(q) = s T(s q)`` with ``s = +1`` straight, ``-1`` switched,
and its length change is ``dl(s q)``. ``model`` is a :class:`~fabgen.enums.TendonModel`
(or its text).
"""

from __future__ import annotations

import numpy as np

from ..enums import TendonModel
from ..units import TOLERANCES

# Taylor coefficients of g(q) = 1 - 2 sin(q/2)/q = sum_n c_n q^(2n), n >= 1,
# c_n = -(-1)^n / (4^n (2n+1)!).
_N_TERMS = 8
_G_COEFFS = tuple(
    -((-1.0) ** n) / (4.0**n * float(np.prod(np.arange(1, 2 * n + 2, dtype=float))))
    for n in range(1, _N_TERMS + 1)
)


# g, g' and g'' as polynomials in q² (Horner's rule): g = q² P0(q²), g' = q P1(q²), g'' = P2(q²)
_SERIES = (
    tuple(_G_COEFFS),
    tuple(2 * n * c for n, c in enumerate(_G_COEFFS, start=1)),
    tuple(2 * n * (2 * n - 1) * c for n, c in enumerate(_G_COEFFS, start=1)),
)


def _g_series(q: np.ndarray, derivative: int) -> np.ndarray:
    """Series of g, g' or g'' (``derivative`` = 0, 1, 2) for small ``|q|``."""
    q2 = q * q
    out = np.zeros_like(q)
    for c in reversed(_SERIES[derivative]):
        out = out * q2 + c
    return out * (q2, q, 1.0)[derivative]


def _g_closed(q: np.ndarray, derivative: int) -> np.ndarray:
    s, c = np.sin(q / 2.0), np.cos(q / 2.0)
    if derivative == 0:
        return 1.0 - 2.0 * s / q
    if derivative == 1:
        return 2.0 * s / q**2 - c / q
    return 2.0 * c / q**2 - 4.0 * s / q**3 + s / (2.0 * q)


def _g(q: np.ndarray, derivative: int) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    small = np.abs(q) < TOLERANCES.series_rad
    if not np.any(small):
        return _g_closed(q, derivative)
    if q.ndim == 0:
        return _g_series(q, derivative)
    out = _g_closed(np.where(small, 1.0, q), derivative)
    out[small] = _g_series(q[small], derivative)  # only where the closed form is 0/0-prone
    return out


def delta_length_mm(
    angle_rad, length_mm: float, offset_mm: float, model: TendonModel = TendonModel.EXACT
) -> np.ndarray:
    """Tendon shortening across one straight-routed joint, eq. (10) (``exact``) or (12)."""
    q = np.asarray(angle_rad, dtype=float)
    if model == TendonModel.LINEAR:
        return offset_mm * q
    return 2.0 * offset_mm * np.sin(q / 2.0) + length_mm * _g(q, 0)


def jacobian_mm(
    angle_rad, length_mm: float, offset_mm: float, model: TendonModel = TendonModel.EXACT
) -> np.ndarray:
    """Tendon Jacobian ``T = d dl / dq`` of one straight joint, eq. (11) or (12), in mm/rad."""
    q = np.asarray(angle_rad, dtype=float)
    if model == TendonModel.LINEAR:
        return np.full_like(q, offset_mm)
    return offset_mm * np.cos(q / 2.0) + length_mm * _g(q, 1)


def jacobian_slope_mm(
    angle_rad, length_mm: float, offset_mm: float, model: TendonModel = TendonModel.EXACT
) -> np.ndarray:
    """``dT/dq`` of one straight joint (derivative of eq. 11), in mm/rad²."""
    q = np.asarray(angle_rad, dtype=float)
    if model == TendonModel.LINEAR:
        return np.zeros_like(q)
    return -0.5 * offset_mm * np.sin(q / 2.0) + length_mm * _g(q, 2)


def jacobian_and_slope_mm(angle_rad, length_mm, offset_mm,
                          model: TendonModel = TendonModel.EXACT) -> tuple[np.ndarray, np.ndarray]:
    """``T`` and ``dT/dq`` of one straight joint together (eq. 11 and its derivative).

    The same values as :func:`jacobian_mm` and :func:`jacobian_slope_mm`, from one
    sine and cosine: the statics' Newton iteration needs both at every step.
    """
    q = np.asarray(angle_rad, dtype=float)
    if model == TendonModel.LINEAR:
        return np.full_like(q, offset_mm) + 0.0 * q, np.zeros_like(q)
    small = np.abs(q) < TOLERANCES.series_rad
    few = bool(np.any(small)) and q.ndim > 0
    safe = np.where(small, 1.0, q) if few else q
    ss, cs = np.sin(0.5 * safe), np.cos(0.5 * safe)
    s, c = ss, cs
    if few:  # the series only where the closed form is 0/0-prone (every rest sample is)
        s, c = ss.copy(), cs.copy()
        s[small], c[small] = np.sin(0.5 * q[small]), np.cos(0.5 * q[small])
    inv = 1.0 / safe
    g1 = (2.0 * ss * inv - cs) * inv
    g2 = (2.0 * cs * inv - 4.0 * ss * inv * inv + 0.5 * ss) * inv
    if few:
        g1[small], g2[small] = _g_series(q[small], 1), _g_series(q[small], 2)
    elif q.ndim == 0 and small:
        g1, g2 = _g_series(q, 1), _g_series(q, 2)
    return offset_mm * c + length_mm * g1, -0.5 * offset_mm * s + length_mm * g2


def routed_delta_length_mm(angle_rad, side, length_mm, offset_mm,
                           model: TendonModel = TendonModel.EXACT):
    """Length change of a joint routed on ``side`` (+1 straight, -1 switched): ``dl(s q)``."""
    s = np.asarray(side, dtype=float)
    return delta_length_mm(s * np.asarray(angle_rad, dtype=float), length_mm, offset_mm, model)


def routed_jacobian_mm(angle_rad, side, length_mm, offset_mm,
                       model: TendonModel = TendonModel.EXACT):
    """Jacobian of a joint routed on ``side``: ``J(q) = s T(s q)``."""
    s = np.asarray(side, dtype=float)
    return s * jacobian_mm(s * np.asarray(angle_rad, dtype=float), length_mm, offset_mm, model)


def routed_jacobian_slope_mm(angle_rad, side, length_mm, offset_mm,
                             model: TendonModel = TendonModel.EXACT):
    """``dJ/dq = T'(s q)`` for a joint routed on ``side`` (``s**2 = 1``)."""
    s = np.asarray(side, dtype=float)
    return jacobian_slope_mm(s * np.asarray(angle_rad, dtype=float), length_mm, offset_mm, model)

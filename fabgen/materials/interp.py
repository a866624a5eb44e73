"""Monotone interpolation on a calibration table (pure numpy).

:func:`pchip` is the shape-preserving piecewise cubic Hermite interpolant of
Fritsch and Carlson, with the same derivative rule as SciPy's
``PchipInterpolator`` (tested against it to 1e-12). It is written out so that a
build does not pay SciPy's import. Measured (2-core machine, fastest of 11
fresh processes each): ``python -c "import numpy"`` 0.15 s, ``import numpy,
scipy.interpolate`` 0.58 s: 0.42 s more, on a template build whose target is
0.45 s in all. Building and evaluating the interpolant on Table I costs 51 µs
here, 233 µs with SciPy's. :func:`invert_monotone` inverts any increasing
interpolant by bisection.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def _pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    h = np.diff(x)
    delta = np.diff(y) / h
    d = np.zeros_like(y)
    if x.size == 2:
        d[:] = delta[0]
        return d
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    same_sign = (np.sign(delta[:-1]) * np.sign(delta[1:])) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same_sign, harmonic, 0.0)
    d[0] = _edge_slope(h[0], h[1], delta[0], delta[1])
    d[-1] = _edge_slope(h[-1], h[-2], delta[-1], delta[-2])
    return d


def _edge_slope(h0: float, h1: float, m0: float, m1: float) -> float:
    d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3.0 * m0):
        return 3.0 * m0
    return float(d)


def pchip(x_table, y_table) -> Callable[[np.ndarray], np.ndarray]:
    """Monotone cubic interpolant through ``(x_table, y_table)``; ``x`` clipped to the table."""
    x = np.asarray(x_table, dtype=float)
    y = np.asarray(y_table, dtype=float)
    d = _pchip_slopes(x, y)

    def evaluate(x_new) -> np.ndarray:
        xn = np.clip(np.asarray(x_new, dtype=float), x[0], x[-1])
        i = np.clip(np.searchsorted(x, xn, side="right") - 1, 0, x.size - 2)
        h = x[i + 1] - x[i]
        t = (xn - x[i]) / h
        h00 = (1 + 2 * t) * (1 - t) ** 2
        h10 = t * (1 - t) ** 2
        h01 = t**2 * (3 - 2 * t)
        h11 = t**2 * (t - 1)
        return h00 * y[i] + h10 * h * d[i] + h01 * y[i + 1] + h11 * h * d[i + 1]

    return evaluate


def linear(x_table, y_table) -> Callable[[np.ndarray], np.ndarray]:
    """Piecewise-linear interpolant through the table rows."""
    x = np.asarray(x_table, dtype=float)
    y = np.asarray(y_table, dtype=float)
    return lambda x_new: np.interp(np.asarray(x_new, dtype=float), x, y)


def invert_monotone(func: Callable[[np.ndarray], np.ndarray], y_target, lo: float, hi: float,
                    iterations: int = 80) -> np.ndarray:
    """``x`` in ``[lo, hi]`` with ``func(x) = y_target`` for an increasing ``func`` (bisection)."""
    y = np.asarray(y_target, dtype=float)
    a = np.full_like(y, lo)
    b = np.full_like(y, hi)
    for _ in range(iterations):
        m = 0.5 * (a + b)
        below = func(m) < y
        a = np.where(below, m, a)
        b = np.where(below, b, m)
    return 0.5 * (a + b)

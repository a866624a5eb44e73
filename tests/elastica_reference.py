"""An independent solution of the coupon: the energy minimum of a discretised flexure and a rigid lever.

Nothing here shares code with :mod:`fabgen.mechanics.elastica`: the free
length is ``n`` rigid segments joined by torsional springs ``EI / ds`` placed at
``s = (j - 1/2) ds`` (half segments at both ends, so the error falls as
``1/n^2``); the lever is rigid; the weights' potential is ``F y``. Newton's
method on the gradient, with the banded Hessian. :func:`tip_angle_rad`
extrapolates ``n`` = 400 and 800 (Richardson) to about 1e-9 rad.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_banded


def discrete_tip_angle_rad(ei_nmm2: float, length_mm: float, force_n, along_mm, across_mm, n: int) -> float:
    ds = length_mm / n
    lengths = np.r_[np.full(n - 1, ds), ds / 2]  # the segment after each spring (the first half is clamped)
    f, a, b = (np.asarray(x, dtype=float) for x in (force_n, along_mm, across_mm))
    total, c = f.sum(), ei_nmm2 / ds
    diagonal = c * np.r_[np.full(n - 1, 2.0), 1.0]
    theta = np.zeros(n)
    for _ in range(100):
        tip = theta[-1]
        gradient = diagonal * theta
        gradient[:-1] -= c * theta[1:]
        gradient[1:] -= c * theta[:-1]
        gradient -= total * lengths * np.cos(theta)
        gradient[-1] -= np.sum(f * (a * np.cos(tip) + b * np.sin(tip)))
        band = np.zeros((3, n))
        band[0, 1:], band[2, :-1] = -c, -c
        band[1] = diagonal + total * lengths * np.sin(theta)
        band[1, -1] += np.sum(f * (a * np.sin(tip) - b * np.cos(tip)))
        step = solve_banded((1, 1), band, -gradient)
        theta += step
        if np.max(np.abs(step)) < 1e-14:
            break
    return float(theta[-1])


def tip_angle_rad(ei_nmm2: float, length_mm: float, force_n, along_mm, across_mm=None) -> float:
    """The coupon's tip angle, Richardson-extrapolated from 400 and 800 segments."""
    across = np.zeros(len(force_n)) if across_mm is None else across_mm
    coarse = discrete_tip_angle_rad(ei_nmm2, length_mm, force_n, along_mm, across, 400)
    fine = discrete_tip_angle_rad(ei_nmm2, length_mm, force_n, along_mm, across, 800)
    return fine + (fine - coarse) / 3.0

"""Stiffness to infill and back, on a calibration table (Sec. III-A, Table I).

Mappings:

- ``pchip`` (default): monotone piecewise-cubic interpolation of each column
  against infill; infill for a stiffness by inverting ``k(infill)``.
- ``linear``: piecewise linear between the rows.
- ``proportional``: ``infill = infill_max · k / k(infill_max)``, every column
  proportional to infill. This is the mapping the paper's own numbers follow
  (6.6 N·mm/rad -> 14.3 %, ..., 23.1 -> 50 %), although Table I itself is far
  from proportional (50 % gives 9.08, not 23.0).

Every mapping covers the table's infill range, from its lowest row to its
highest; :func:`plan_infill` quantises to what the slicer can set (plain rounding,
or a lattice point :mod:`fabgen.mechanics.quantise` chose from
:func:`infill_lattice`) and reports the stiffness the quantised infill really gives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..enums import InfillMapping
from .interp import invert_monotone, linear, pchip
from .table import COLUMNS, MaterialTable

#: the mappings' names, as the design file spells them
MAPPINGS = InfillMapping.values()


def property_at(table: MaterialTable, column: str, infill_pct,
                mapping: InfillMapping | str) -> np.ndarray:
    """Value of ``column`` of the table at ``infill_pct`` under ``mapping``."""
    mapping = InfillMapping(mapping)
    x = table.column("infill_pct")
    y = table.column(column)
    if mapping is InfillMapping.PROPORTIONAL:
        return y[-1] * np.asarray(infill_pct, dtype=float) / x[-1]
    interpolant: Callable = pchip(x, y) if mapping is InfillMapping.PCHIP else linear(x, y)
    return interpolant(infill_pct)


def stiffness_at(table: MaterialTable, infill_pct, mapping: InfillMapping | str) -> np.ndarray:
    """Bending stiffness (N·mm/rad) at ``infill_pct``."""
    return property_at(table, "stiffness_nmm_per_rad", infill_pct, mapping)


def stiffness_scatter_at(table: MaterialTable, infill_pct) -> np.ndarray | None:
    """The table's own relative scatter of the stiffness at ``infill_pct``, when it gives one per
    row (its ``k_sd`` column, linear between rows); ``None`` for a table without it (Table I)."""
    column = table.k_sd
    if column is None:
        return None
    x = table.column("infill_pct")
    relative = np.asarray(column, dtype=float) / table.column("stiffness_nmm_per_rad")
    return np.interp(np.asarray(infill_pct, dtype=float), x, relative)


def infill_range_pct(table: MaterialTable) -> tuple[float, float]:
    return table.infill_pct[0], table.infill_pct[-1]


def stiffness_range(table: MaterialTable, mapping: InfillMapping | str) -> tuple[float, float]:
    """The stiffness (N·mm/rad) that the table's infill range can give under ``mapping``."""
    lo, hi = infill_range_pct(table)
    k = stiffness_at(table, np.array([lo, hi]), mapping)
    return float(k[0]), float(k[1])


def infill_for(table: MaterialTable, stiffness_nmm_per_rad,
               mapping: InfillMapping | str) -> np.ndarray:
    """Infill % that gives ``stiffness_nmm_per_rad`` (inverse of :func:`stiffness_at`)."""
    mapping = InfillMapping(mapping)
    k = np.asarray(stiffness_nmm_per_rad, dtype=float)
    x = table.column("infill_pct")
    y = table.column("stiffness_nmm_per_rad")
    if mapping is InfillMapping.PROPORTIONAL:
        return x[-1] * k / y[-1]
    if mapping is InfillMapping.LINEAR:
        return np.interp(k, y, x)
    return invert_monotone(pchip(x, y), k, x[0], x[-1])


@dataclass(frozen=True)
class InfillPlan:
    """Per joint: the infill to print and what it really gives."""

    mapping: InfillMapping
    step_pct: float
    infill_exact_pct: np.ndarray
    infill_pct: np.ndarray  # to print: a whole step_pct, within the table
    infill_rounded_pct: np.ndarray  # infill_exact_pct rounded to the nearest step (plain rounding)
    stiffness_quantised_nmm_per_rad: np.ndarray
    young_modulus_mpa: np.ndarray
    lateral_stiffness_nmm_per_rad: np.ndarray
    torsional_stiffness_nmm_per_rad: np.ndarray


def quantise_pct(infill_pct, step_pct: float, lo: float, hi: float) -> np.ndarray:
    """Round to the nearest multiple of ``step_pct`` that lies in ``[lo, hi]``."""
    q = np.round(np.asarray(infill_pct, dtype=float) / step_pct) * step_pct
    q = np.where(q < lo - 1e-9, np.ceil(lo / step_pct - 1e-9) * step_pct, q)
    q = np.where(q > hi + 1e-9, np.floor(hi / step_pct + 1e-9) * step_pct, q)
    return np.round(q, 6)


def infill_lattice(table: MaterialTable, mapping: InfillMapping | str,
                   step_pct: float) -> tuple[np.ndarray, np.ndarray]:
    """Every infill the slicer can set inside the table (whole ``step_pct``), and its stiffness."""
    lo, hi = infill_range_pct(table)
    values = np.round(step_pct * np.arange(np.ceil(lo / step_pct - 1e-9),
                                           np.floor(hi / step_pct + 1e-9) + 1), 6)
    return values, stiffness_at(table, values, mapping)


def plan_infill(table: MaterialTable, stiffness_nmm_per_rad, mapping: InfillMapping | str,
                step_pct: float, infill_pct=None) -> InfillPlan:
    """Infill per joint for the designed stiffness, quantised to ``step_pct``: rounded, or the
    lattice point ``infill_pct`` when given (the quantisation-aware search's)."""
    exact = infill_for(table, stiffness_nmm_per_rad, mapping)
    lo, hi = infill_range_pct(table)
    rounded = quantise_pct(exact, step_pct, lo, hi)
    quantised = rounded if infill_pct is None else np.asarray(infill_pct, dtype=float)
    at = {c: property_at(table, c, quantised, mapping) if table.has(c) else np.full(quantised.shape, np.nan)
          for c in COLUMNS[1:]}  # NaN: a column the table does not give (unknown)
    return InfillPlan(
        mapping=InfillMapping(mapping),
        step_pct=step_pct,
        infill_exact_pct=exact,
        infill_pct=quantised,
        infill_rounded_pct=rounded,
        stiffness_quantised_nmm_per_rad=at["stiffness_nmm_per_rad"],
        young_modulus_mpa=at["young_modulus_mpa"],
        lateral_stiffness_nmm_per_rad=at["lateral_stiffness_nmm_per_rad"],
        torsional_stiffness_nmm_per_rad=at["torsional_stiffness_nmm_per_rad"],
    )

"""Flexure materials: calibration tables and the stiffness <-> infill mapping (pure numpy)."""

from .mapping import (MAPPINGS, InfillPlan, infill_for, plan_infill, property_at, stiffness_at,
                      stiffness_range)
from .table import (BUILTIN_TABLES, FlexureGeometry, MaterialTable, builtin_table, parse_table,
                    scale_to_geometry, unknown_outputs)

__all__ = [
    "BUILTIN_TABLES", "FlexureGeometry", "InfillPlan", "MAPPINGS", "MaterialTable",
    "builtin_table", "infill_for", "parse_table", "plan_infill", "property_at",
    "scale_to_geometry", "stiffness_at", "stiffness_range", "unknown_outputs",
]

"""JSON documents (the assembly manifest, validation reports) as deterministic bytes.

Fixed key order, floats rounded to 10 significant digits, NaN and inf as null.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

SIGNIFICANT_DIGITS = 10


def _plain(value: Any) -> Any:
    """Numbers rounded to :data:`SIGNIFICANT_DIGITS`, numpy values made plain."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        if not math.isfinite(number):
            return None
        if number == 0.0:
            return 0.0
        return float(f"{number:.{SIGNIFICANT_DIGITS}g}")
    return value


def export_json(document: dict) -> bytes:
    """``document`` as indented UTF-8 JSON with a trailing newline."""
    return (json.dumps(_plain(document), indent=2, ensure_ascii=False) + "\n").encode("utf-8")

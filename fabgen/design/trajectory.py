"""Target trajectories: joint angles or fingertip positions against the tendon force.

Both kinds go through one check (:func:`_check_samples`): a count within
:attr:`Limits.samples`, every value finite and inside its column's range, the
first row the rest pose (``f_n = 0``) and the force increasing. Each problem
names the row it is in: ``tip.csv line 5`` for a file, ``...fingertip_trajectory[4]``
for inline rows.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DesignError
from .fields import number, quoted, range_text, shown
from .reading import read_text
from .records import (LIMITS, REST_TIP_TOLERANCE_MM, FingertipTrajectory, JointTrajectory,
                      ModuleSpec, straight_length_mm)

FORCE_NAMES = ("f_n", "force_n")  # accepted names of the first column


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, eq=False)
class Rows:
    """Numeric rows of a target and where each came from, for messages."""

    data: np.ndarray  # samples × columns
    where: str  # the design field
    source: str  # the file name, or "inline"
    lines: tuple[int, ...] | None  # each row's line in the file (None: inline rows)

    def error(self, row: int, reason: str) -> DesignError:
        if self.lines is None:
            return DesignError(f"{self.where}[{row}]", reason)
        return DesignError(self.where, f"{self.source} line {self.lines[row]}: {reason}")

    def whole(self, reason: str) -> DesignError:
        return DesignError(self.where, f"{self.source}: {reason}")


def csv_rows(text: str, where: str, source: str, headers: tuple[tuple[str, ...], ...],
             accepted: str) -> Rows:
    """Numeric CSV rows as wide as one of ``headers`` (``accepted`` says them in messages); a
    first line naming the columns as one of them, blank lines and ``#`` comments are allowed."""
    widths = {len(h) for h in headers}
    rows: list[list[float]] = []
    lines: list[int] = []
    first = True
    for line_number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        if first and not _is_number(cells[0]):  # the header line
            first = False
            widths = {len(_header(cells, headers, f"{source} line {line_number}", where, accepted))}
            continue
        first = False
        if len(cells) not in widths:
            raise DesignError(where, (f"{source} line {line_number}: expected "
                                      f"{' or '.join(map(str, sorted(widths)))} columns "
                                      f"({accepted}), got {len(cells)}"))
        if len(rows) == LIMITS.samples:
            raise DesignError(where, f"{source}: more than {LIMITS.samples} samples")
        bad = next((c for c in cells if not _is_number(c)), None)
        if bad is not None:
            raise DesignError(where, f"{source} line {line_number}: {shown(bad)} is not a number")
        rows.append([float(c) for c in cells])
        lines.append(line_number)
        widths = {len(cells)}  # every row as wide as the first
    return Rows(_array(rows, min(widths)), where, source, tuple(lines))


def _header(cells: list[str], headers, at: str, where: str, accepted: str) -> tuple[str, ...]:
    header = tuple(c.lower() for c in cells)
    if header[0] in FORCE_NAMES:
        header = (FORCE_NAMES[0],) + header[1:]
    if header not in headers:
        raise DesignError(where, (f"{at}: header {quoted(','.join(cells))} not recognised; "
                                  f"accepted: {accepted} (or no header line)"))
    return header


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def inline_rows(raw: list, where: str, widths: tuple[int, ...], columns: str) -> Rows:
    """Rows written in the design itself: ``[[f_n, x_mm, y_mm], ...]``."""
    if len(raw) > LIMITS.samples:
        raise DesignError(where, f"inline: more than {LIMITS.samples} samples, got {len(raw)}")
    rows = []
    for i, row in enumerate(raw):
        if not isinstance(row, list) or len(row) not in widths or (rows and len(row) != len(rows[0])):
            raise DesignError(f"{where}[{i}]", (f"must be a row [{columns}] as wide as the first, "
                                                f"got {shown(row)}"))
        rows.append([number(v, f"{where}[{i}][{j}]", -math.inf, math.inf) for j, v in enumerate(row)])
    return Rows(_array(rows, min(widths)), where, "inline", None)


def _array(rows: list[list[float]], width: int) -> np.ndarray:
    """Samples × columns, also when there are no rows."""
    return np.array(rows, dtype=float) if rows else np.zeros((0, width))


def _check_samples(rows: Rows, ranges: tuple[tuple[str, float, float], ...], extra: int) -> None:
    """The checks every target passes: count, finite values in range, rest pose first, force rising."""
    data = rows.data
    if len(data) < 1 + extra:
        more = "one more sample" if extra == 1 else "two more samples"
        raise rows.whole(f"needs the rest pose and at least {more}")
    for j, (column, low, high) in enumerate(ranges[: data.shape[1]]):
        bad = np.flatnonzero(~((data[:, j] >= low) & (data[:, j] <= high)))  # NaN is never inside
        if bad.size:
            raise rows.error(int(bad[0]), f"{column} must be {range_text(low, high)}, "
                                          f"got {data[bad[0], j]:g}")
    force = data[:, 0]
    if force[0] != 0.0:
        raise rows.error(0, "the first sample is the rest pose and must have f_n = 0")
    rising = np.diff(force) > 0
    if not rising.all():
        raise rows.error(int(np.flatnonzero(~rising)[0]) + 1, "f_n must increase from sample to sample")


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


def parse_joint_trajectory(text: str, n_joints: int, where: str, source: str) -> JointTrajectory:
    """Rows ``f_n, q1..qn`` (a header line naming the columns is allowed, ``#`` starts a comment)."""
    names = ("f_n",) + tuple(f"q{i + 1}" for i in range(n_joints))
    rows = csv_rows(text, where, source, (names,), f"f_n,q1..q{n_joints}")
    angle = LIMITS.joint_angle_rad
    _check_samples(rows, (("f_n", *LIMITS.sample_force),) + tuple((q, -angle, angle) for q in names[1:]),
                   extra=1)
    bent = np.flatnonzero(np.abs(rows.data[0, 1:]) > 1e-12)
    if bent.size:
        raise rows.error(0, (f"the rest pose is not straight (q{bent[0] + 1} = "
                             f"{rows.data[0, bent[0] + 1]:g}); pre-shaped fingers with pre-bent "
                             "flexures are not supported yet"))
    return JointTrajectory(source=source, force_n=_frozen(rows.data[:, 0]),
                           angle_rad=_frozen(rows.data[:, 1:]), sha256=sha256(text))


def parse_fingertip_trajectory(raw: Any, where: str, base_dir: Path,
                               modules: tuple[ModuleSpec, ...]) -> FingertipTrajectory:
    """A CSV file (columns ``f_n, x_mm, y_mm`` and optionally ``phi_rad``) or an inline list of rows.

    Every point must lie within the finger's reach, its straight length from the
    origin (:func:`straight_length_mm`): no pose puts the tip farther.
    """
    digest = ""
    columns = "f_n, x_mm, y_mm(, phi_rad)"
    if isinstance(raw, str) and raw:
        text = read_text(base_dir / raw, where, LIMITS.csv_file_bytes)
        digest = sha256(text)
        rows = csv_rows(text, where, raw, (("f_n", "x_mm", "y_mm"), ("f_n", "x_mm", "y_mm", "phi_rad")),
                        "f_n,x_mm,y_mm or f_n,x_mm,y_mm,phi_rad")
    elif isinstance(raw, list):
        rows = inline_rows(raw, where, (3, 4), columns)
    else:
        raise DesignError(where, f"must name a CSV file ({columns}) or list rows, got {shown(raw)}")
    reach = straight_length_mm(modules)
    heading = LIMITS.joint_angle_rad * len(modules)  # the heading is the sum of the joint angles
    _check_samples(rows, (("f_n", *LIMITS.sample_force), ("x_mm", -math.inf, math.inf),
                          ("y_mm", -math.inf, math.inf), ("phi_rad", -heading, heading)), extra=2)
    xy = rows.data[:, 1:3]
    phi = rows.data[:, 3] if rows.data.shape[1] == 4 else None
    if (np.max(np.abs(xy[0] - (reach, 0.0))) > REST_TIP_TOLERANCE_MM
            or math.hypot(*(xy[0] - (reach, 0.0))) > REST_TIP_TOLERANCE_MM
            or (phi is not None and abs(phi[0]) > 1e-9)):
        raise rows.error(0, (f"the first sample must be the straight finger's tip ({reach:g}, 0)"
                             f"{' with phi 0' if phi is not None else ''}, got ({xy[0, 0]:g}, "
                             f"{xy[0, 1]:g}); pre-shaped fingers are not supported yet"))
    _check_reach(rows, xy, reach)
    return FingertipTrajectory(source=rows.source, force_n=_frozen(rows.data[:, 0]), xy_mm=_frozen(xy),
                               phi_rad=None if phi is None else _frozen(phi), sha256=digest)


def _check_reach(rows: Rows, xy: np.ndarray, reach: float) -> None:
    """Refuse the first point farther from the origin than the straight finger's length."""
    limit = reach + REST_TIP_TOLERANCE_MM
    near = np.max(np.abs(xy), axis=1) <= 1e300  # np.hypot of these does not overflow
    distance = np.where(near, np.hypot(*np.where(near, xy.T, 0.0)), math.inf)
    far = np.flatnonzero(distance > limit)
    if far.size:
        i = int(far[0])
        at = f"{distance[i]:.4g} mm" if near[i] else "farther"
        raise rows.error(i, (f"({xy[i, 0]:g}, {xy[i, 1]:g}) is {at} from the origin, beyond the "
                             f"finger's reach of {reach:g} mm (its straight length)"))

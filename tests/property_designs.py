"""Random designs over the documented ranges, and what ``fabgen build`` makes of each.

Issue 14 §3: a design either builds with every check passing, or is refused with
exit 2 and one line naming the field before any mesh is made. Only a failure that
needs the meshes may come later: a real link collision (``motion.collision``).

:func:`designs` is a Hypothesis strategy of design folders (the YAML and its
joint trajectory). Each numeric field is mostly near the template's value, and
now and then anywhere in its documented range (README "Limits"); the trajectory
is what a finger of the drawn geometry and a drawn stiffness and routing does
under a rising tendon force (forward statics), so the designs are ones a user
could mean. :func:`outcome` builds one through :func:`fabgen.pipeline.build`
and sorts it into :data:`KINDS`. Used by tests/test_property.py (a bounded
number of examples) and bench/bench_property.py (thousands).
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from fabgen.design import LIMITS

#: built and valid / refused before any mesh / failed after the build (collisions) / anything else
KINDS = ("built", "refused", "collision", "crash")
#: the checks a build may fail after its meshes exist: only the links' real collision
AFTER_MESH_ALLOWED = frozenset({"motion.collision"})

DEFAULTS = {
    "flexure": {"length_mm": 13.0, "thickness_mm": 2.5, "width_mm": 21.0, "tab_mm": 4.0},
    "link": {"length_mm": 14.0, "height_mm": 16.0, "width_mm": 25.0},
    "tendon": {"offset_mm": 6.0, "diameter_mm": 1.0, "clearance_mm": 0.3, "chamfer_mm": 0.4},
}  # the pockets' fit and the tip's termination are the assembly block's (tests/test_assembly_property.py)
ZERO_ALLOWED = {"clearance_mm", "chamfer_mm"}
#: what may differ from module to module of one finger (the section and the tendon may not)
PER_MODULE = frozenset({"flexure.length_mm", "link.length_mm", "link.height_mm", "link.width_mm",
                        "tendon.clearance_mm", "tendon.chamfer_mm"})


@dataclass(frozen=True)
class DesignCase:
    """A design file's text and the files beside it."""

    yaml: str
    files: dict[str, str] = field(default_factory=dict)
    note: str = ""

    def write(self, folder: Path) -> Path:
        for name, text in self.files.items():
            (folder / name).write_text(text)
        path = folder / "design.yaml"
        path.write_text(self.yaml)
        return path


def _text(value: float) -> str:
    return repr(float(value))


@dataclass(frozen=True)
class Spread:
    """How one design strays from the template: all lengths times ``scale``, each field then
    times up to 2^±``jitter``, and ``wild_pct`` % of the fields anywhere in their documented range."""

    scale: float = 1.0
    jitter: float = 0.15
    wild_pct: int = 2


@st.composite
def spreads(draw) -> Spread:
    return Spread(scale=2.0 ** draw(st.one_of(st.just(0.0), st.floats(-1.2, 1.6))),
                  jitter=draw(st.sampled_from([0.0, 0.03, 0.1, 0.25])),
                  wild_pct=draw(st.sampled_from([0, 0, 1, 3, 10])))


@st.composite
def value(draw, default: float, spread: Spread, zero: bool = False) -> float:
    """A field's value: the template's scaled and jittered, or (``wild_pct``) anything in its range."""
    lo, hi = LIMITS.clearance_mm if zero else LIMITS.length_mm
    pick = draw(st.integers(0, 99))
    if pick >= spread.wild_pct:
        factor = 2.0 ** draw(st.floats(-spread.jitter, spread.jitter)) if spread.jitter else 1.0
        return float(np.clip(default * spread.scale * factor, max(lo, 1e-6), hi))
    if zero and draw(st.booleans()):
        return 0.0
    exponent = draw(st.floats(math.log10(max(lo, 0.01)), math.log10(hi)))
    return float(max(round(10.0 ** exponent, 6), lo))


@st.composite
def module_fields(draw, spread: Spread, keep: float = 0.0, only: frozenset | None = None) -> dict:
    """Some fields of a module, each drawn with :func:`value` (``keep``: chance to leave one out;
    ``only``: the ``part.field`` names that may be drawn)."""
    out = {}
    for part, fields_ in DEFAULTS.items():
        chosen = {}
        for name, default in fields_.items():
            if only is not None and f"{part}.{name}" not in only:
                continue
            if keep and draw(st.floats(0, 1)) < keep:
                continue
            v = draw(value(default, spread, zero=name in ZERO_ALLOWED))
            if name == "thickness_mm" and draw(st.integers(0, 9)) < 7:  # whole 0.1 mm layers, mostly
                v = max(round(v, 1), 0.1)
            if v != default:
                chosen[name] = v
        if chosen:
            out[part] = chosen
    return out


def _merged(*layers: dict) -> dict:
    merged = {part: dict(values) for part, values in DEFAULTS.items()}
    for layer in layers:
        for part, values in layer.items():
            merged[part].update(values)
    return merged


def _trajectory_csv(modules: list[dict], stiffness: np.ndarray, sides: np.ndarray,
                    samples: int, bend_rad: float) -> tuple[str, np.ndarray, np.ndarray]:
    """A joint trajectory by forward statics of the drawn finger (or of the template's geometry)."""
    from fabgen.errors import FabgenError
    from fabgen.mechanics.chain import Chain
    from fabgen.mechanics.statics import solve_joint_angles_rad

    force = np.linspace(0.0, 1.0, samples)
    n = len(modules)
    for geometry in (modules, [_merged()] * n):
        try:
            chain = Chain.of([m["flexure"]["length_mm"] for m in geometry],
                             [m["tendon"]["offset_mm"] for m in geometry],
                             [m["link"]["length_mm"] for m in geometry])
            k = stiffness * np.max(chain.offset_mm) / (bend_rad * np.min(stiffness))
            angles = solve_joint_angles_rad(chain, k, sides, force)
            if np.all(np.isfinite(angles)) and np.max(np.abs(angles)) < 3.0:
                break
        except (FabgenError, FloatingPointError, ValueError):
            continue
    else:  # a finger that snaps: a gentle bend of the right signs still makes a valid file
        angles = np.outer(force, sides * 0.1)
        chain = None
    lines = ["f_n," + ",".join(f"q{i + 1}" for i in range(n))]
    lines += [",".join([f"{f:.6f}"] + [f"{q:.12f}" for q in row]) for f, row in zip(force, angles)]
    return "\n".join(lines) + "\n", angles, force


def _tip_rows(modules: list[dict], angles: np.ndarray, force: np.ndarray) -> str | None:
    from fabgen.errors import FabgenError
    from fabgen.mechanics.chain import Chain

    try:
        chain = Chain.of([m["flexure"]["length_mm"] for m in modules],
                         [m["tendon"]["offset_mm"] for m in modules],
                         [m["link"]["length_mm"] for m in modules])
        tip, _ = chain.tip_pose_mm(angles)
    except FabgenError:
        return None
    rows = [[float(f), float(x), float(y)] for f, (x, y) in zip(force, tip)]
    rows[0][1], rows[0][2] = chain.length_mm, 0.0
    return "[" + ", ".join("[" + ", ".join(_text(v) for v in row) + "]" for row in rows) + "]"


def _flow(mapping: dict) -> str:
    """A YAML flow mapping of plain numbers and nested mappings."""
    items = []
    for key, v in mapping.items():
        items.append(f"{key}: {_flow(v) if isinstance(v, dict) else _text(v)}")
    return "{" + ", ".join(items) + "}"


@st.composite
def designs(draw) -> DesignCase:
    """A design of one finger (now and then two) over the documented ranges."""
    spread = draw(spreads())
    top = draw(module_fields(spread))
    finger_module = draw(module_fields(spread, keep=0.7)) if draw(st.booleans()) else {}
    size = draw(st.integers(0, 99))
    n = draw(st.integers(1, 3) if size < 15 else st.integers(4, 9) if size < 90
             else st.integers(10, LIMITS.modules))
    per_module = None
    if draw(st.integers(0, 99)) < 25:
        per_module = [draw(module_fields(spread, keep=0.7, only=None if draw(st.integers(0, 6)) == 0
                                         else PER_MODULE)) if draw(st.booleans()) else {}
                      for _ in range(n)]
    modules = [_merged(top, finger_module, (per_module or [{}] * n)[i]) for i in range(n)]
    stiffness = 2.0 ** np.array(draw(st.lists(st.floats(0.0, 2.8), min_size=n, max_size=n)))
    switched = draw(st.integers(0, 99)) < 40
    sides = np.array([-1.0 if switched and draw(st.integers(0, 3)) == 0 else 1.0 for _ in range(n)])
    samples = draw(st.integers(3, 12))
    bend = draw(st.floats(0.05, 1.6))
    csv, angles, force = _trajectory_csv(modules, stiffness, sides, samples, bend)

    routing_pick = draw(st.integers(0, 99))
    if routing_pick < 80:
        routing = "auto"
    elif routing_pick < 90:  # the routing the trajectory was made with, joint by joint
        routing = "[" + ", ".join("switched" if s < 0 else "straight" for s in sides) + "]"
    else:  # one routing for all: refused where the trajectory bends the other way
        routing = "straight" if routing_pick < 96 else "switched"
    scale = draw(st.sampled_from(["fit-material", "fit-material", "fixed-force"]))
    force_n = draw(st.one_of(st.just(1.0), st.floats(0.05, 3.0),
                             st.floats(LIMITS.force_n[0], LIMITS.force_n[1])))
    actuation = f"{{max_force_n: {_text(force_n)}, scale: {scale}}}" if scale == "fixed-force" or \
        draw(st.booleans()) else f"{{scale: {scale}}}"
    step = draw(st.one_of(st.just(1.0), st.sampled_from([0.5, 0.1, 2.0, 5.0, 0.01, 0.0001, 0.00001]),
                          st.floats(1e-6, 50.0)))
    mapping = draw(st.sampled_from(["pchip", "pchip", "linear", "proportional"]))
    min_wall = draw(value(0.8, Spread(min(spread.scale, 1.0), spread.jitter, spread.wild_pct)))

    target = "      joint_trajectory: trajectory.csv"
    method = ""
    if n <= 8 and draw(st.integers(0, 99)) < 12:
        rows = _tip_rows(modules, angles, force)
        if rows is not None:
            target = f"      fingertip_trajectory: {rows}"
            method = f"    design_method: {draw(st.sampled_from(['fit', 'paper']))}\n"
    modules_text = str(n) if per_module is None else \
        "[" + ", ".join(_flow(m) for m in per_module) + "]"
    finger = (f"  - name: f1\n    modules: {modules_text}\n"
              + (f"    module: {_flow(finger_module)}\n" if finger_module else "")
              + f"    routing: {routing}\n"
              + f"    tendon_model: {draw(st.sampled_from(['exact', 'exact', 'linear']))}\n"
              + f"    actuation: {actuation}\n" + method + f"    target:\n{target}\n")
    if draw(st.integers(0, 99)) < 5:  # a second finger, the template's
        finger += ("  - name: f2\n    modules: 3\n    target:\n"
                   "      joint_trajectory: template3.csv\n")
    text = (f"fabgen: 1\nname: random\nchecks: {{min_wall_mm: {_text(min_wall)}}}\n"
            + (f"module: {_flow(top)}\n" if top else "")
            + f"material: {{flexure: tpu-table1, mapping: {mapping}, infill_step_pct: {_text(step)}}}\n"
            + "fingers:\n" + finger)
    three, _, _ = _trajectory_csv([_merged()] * 3, np.array([2.0, 3.0, 5.0]), np.ones(3), 6, 0.6)
    return DesignCase(text, {"trajectory.csv": csv, "template3.csv": three})


# ---------------------------------------------------------------- what a build makes of one


@dataclass(frozen=True)
class Outcome:
    kind: str  # one of KINDS
    detail: str  # the refusal, the failed checks, or what went wrong
    warnings: tuple[str, ...] = ()  # numpy RuntimeWarnings of a build that went through
    features: tuple[str, ...] = ()  # of a design that was built: what it exercised


def _features(solutions) -> tuple[str, ...]:
    out = set()
    for s in solutions:
        sides = list(s.stiffness.sides)
        if any(a != b for a, b in zip(sides, sides[1:])):
            out.add("crossing link")
        if any(m != s.finger.modules[0] for m in s.finger.modules):
            out.add("modules differ")
        if s.finger.n_joints >= 10:
            out.add("10+ modules")
        if s.fit is not None or s.ik is not None:
            out.add("fingertip target")
    return tuple(sorted(out))


@contextmanager
def _watched():
    """Count the meshes made and keep the last validation report of the build."""
    import fabgen.fabrication as fabrication
    import fabgen.pipeline.building as building

    seen = {"meshes": 0, "report": None}
    build_part, validate_files = fabrication.build_part, building.validate_files

    def counted(plan):
        seen["meshes"] += 1
        return build_part(plan)

    def kept(*args, **kwargs):
        seen["report"] = validate_files(*args, **kwargs)
        return seen["report"]

    fabrication.build_part, building.validate_files = counted, kept
    try:
        yield seen
    finally:
        fabrication.build_part, building.validate_files = build_part, validate_files


def outcome(case: DesignCase, folder: Path) -> Outcome:
    """Build ``case`` in ``folder`` and say which of :data:`KINDS` it is."""
    import warnings

    from fabgen.errors import ChecksFailed, FabgenError, FieldError
    from fabgen.pipeline import build

    design = case.write(folder)
    with _watched() as seen, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)  # counted (bench), ignored as the CLI does
        try:
            result = build(design, folder / "out", report=False)
        except FieldError as error:
            message = str(error)
            if seen["meshes"]:
                return Outcome("crash", f"refused after {seen['meshes']} meshes: {message}")
            if "\n" in message or not error.field and ": " not in message:
                return Outcome("crash", f"refusal without a field: {message!r}")
            return Outcome("refused", message)
        except ChecksFailed as error:
            report = seen["report"]
            failed = sorted({r.check for r in report.failures}) if report else []
            if failed and set(failed) <= AFTER_MESH_ALLOWED:
                return Outcome("collision", str(error))
            details = sorted({f"{r.item} {r.check}: {r.measured} (required {r.required})"
                              for r in report.failures}) if report else [str(error)]
            return Outcome("crash", f"checks failed after the build: {failed}: {details[:3]}")
        except FabgenError as error:
            return Outcome("crash", f"{type(error).__name__} after {seen['meshes']} meshes: {error}")
        except Exception as error:  # noqa: BLE001 - the point is to catch everything
            return Outcome("crash", f"{type(error).__name__}: {error}")
    return Outcome("built", "", tuple(str(w.message) for w in caught), _features(result.solutions))

"""From a design file to files on disk: the commands' library functions, the only writer.

- :mod:`.planning`: what a build refuses before any mesh (the solve, the routed links, the
  plates' layout, the tolerance gate);
- :mod:`.building`: ``build``, ``report``, ``tolerance``: the stages in order, then one write,
  only when every check passes;
- :mod:`.checking`: ``validate`` and ``read_tree``, which import only the checks;
- :mod:`.calibrating`: the ``fabgen calibrate`` commands;
- :mod:`.writing`: the only code that writes (atomic files, trees staged and swapped under a
  lock, recovery of a killed swap).

Each name is imported from its module when first asked for (PEP 562), so a command loads
only the stages it runs: ``fabgen validate`` skips the solve, meshes and plates.
"""

from importlib import import_module

_HOMES = {
    **dict.fromkeys(("BuildResult", "FingerTolerance", "build", "build_design", "design_files", "report",
                     "tolerance"), "building"),
    **dict.fromkeys(("read_tree", "validate"), "checking"),
    **dict.fromkeys(("Written", "calibrate_coupons", "calibrate_fit", "calibrate_friction",
                     "calibrate_photo"), "calibrating"),
    **dict.fromkeys(("check_tolerance", "joint_play", "solve", "solve_weighed"), "planning"),
    **dict.fromkeys(("_recover_tree", "_write_file", "_write_tree", "append_line", "write_file"), "writing"),
}

__all__ = sorted(name for name in _HOMES if not name.startswith("_"))


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_HOMES[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))

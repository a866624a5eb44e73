"""fabgen: from a desired finger motion to print-ready parts of a tendon-driven soft finger.

The library functions behind the commands::

    from fabgen import build, solve, load_design
    result = build("templates/soft-sixthfinger.yaml", "out")
"""

from importlib import import_module

from .errors import DesignError, FabgenError, GeometryError, SolveError

_HOMES = {"load_design": "design", **dict.fromkeys(("BuildResult", "build", "report", "solve", "validate"),
                                                   "pipeline")}

__all__ = ["BuildResult", "DesignError", "FabgenError", "GeometryError", "SolveError", "build",
           "load_design", "report", "solve", "validate"]
__version__ = "0.1.0"


def __getattr__(name: str):
    """The library functions, imported when first asked for (PEP 562): ``python -m fabgen``
    then loads only what its command runs."""
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_HOMES[name]}", __name__), name)
    globals()[name] = value
    return value

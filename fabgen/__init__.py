"""fabgen: from a desired finger motion to print-ready parts of a tendon-driven soft finger.

The library functions behind the commands::

    from fabgen import build, solve, load_design
    result = build("templates/soft-sixthfinger.yaml", "out")
"""

from .design import load_design
from .errors import DesignError, FabgenError, GeometryError, SolveError
from .pipeline import BuildResult, build, report, solve, validate

__all__ = ["BuildResult", "DesignError", "FabgenError", "GeometryError", "SolveError", "build",
           "load_design", "report", "solve", "validate"]
__version__ = "0.1.0"

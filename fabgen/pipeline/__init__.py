"""From a design file to files on disk: the commands' library functions, the only writer.

- :mod:`.planning`: what a build refuses before any mesh (the solve, the routed links, the
  plates' layout, the tolerance gate);
- :mod:`.building`: ``build``, ``report``, ``tolerance``, ``validate``: the stages in order, then
  one write, only when every check passes;
- :mod:`.calibrating`: the ``fabgen calibrate`` commands;
- :mod:`.writing`: the only code that writes (atomic files, trees staged and swapped under a
  lock, recovery of a killed swap).
"""

from .building import (BuildResult, FingerTolerance, build, build_design, design_files, read_tree,
                       report, tolerance, validate)
from .calibrating import (Written, calibrate_coupons, calibrate_fit, calibrate_friction,
                          calibrate_photo)
from .planning import check_tolerance, joint_play, solve, solve_weighed
from .writing import _recover_tree, _write_file, _write_tree, append_line, write_file

__all__ = ["BuildResult", "FingerTolerance", "Written", "append_line", "build", "build_design",
           "calibrate_coupons", "calibrate_fit", "calibrate_friction", "calibrate_photo",
           "check_tolerance", "design_files", "joint_play", "read_tree", "report", "solve", "solve_weighed", "tolerance",
           "validate",
           "write_file"]

"""How a stage runs its independent tasks: in this process, in order, unless it is handed a runner.

A runner is ``run(function, tasks, here=None, costs=None) -> list``: ``function(*task)`` of every
task, results in task order. ``here`` holds the same tasks' arguments for the calling process (a
progress callback, which another process cannot be sent); ``costs``, each task's relative cost,
for a runner that shares tasks between processes
(:class:`fabgen.pipeline.parallel.Workers`). Stages take a runner and never know which.
"""

from __future__ import annotations

from typing import Callable, Sequence


def in_order(function: Callable, tasks: Sequence[tuple], here: Sequence[tuple] | None = None,
             costs: Sequence[float] | None = None) -> list:
    """Every task in this process, one after another (``here``'s arguments when given)."""
    return [function(*task) for task in (tasks if here is None else here)]

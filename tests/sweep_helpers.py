"""Task functions for tests of the sweep's engines (importable by pool workers by name)."""

from __future__ import annotations

import os
import time

from fabgen.sweep.rows import Row


def dies_on_key_c(task) -> Row:
    """Kills its worker process for the task of key ``c``; a row ``built`` for any other."""
    if task.key == "c":
        os._exit(1)
    time.sleep(0.05)
    return Row(key=task.key, overrides=task.overrides, outcome="built")

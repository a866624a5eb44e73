"""A design's fingers built side by side in worker processes (``fabgen build --jobs``).

A hand's fingers are independent until its MuJoCo file joins them, and so are
their checks: each finger's files, then each finger's checks, are mapped over
the workers in finger order, so the output is the same bytes as one finger
after another. Processes, not threads: two threads of manifold3d booleans took
0.365 s against 0.368 s one after the other (measured), most of the rest is
Python under the GIL. Spawned, not forked: manifold3d links oneTBB statically,
and forking a process whose TBB threads have started is unsafe. A spawned worker
pays about 0.3 s of imports, so a design of one finger is built in the calling
process.

The workers start with the caller's warning filters (the CLI ignores numpy's
``RuntimeWarning``); an error a worker raises is raised in the caller, the first
in finger order (:class:`fabgen.errors.FieldError` pickles by its fields). The
records' read-only mappings (``types.MappingProxyType``, which pickle refuses)
travel as the dicts they wrap.
"""

from __future__ import annotations

import copyreg
import os
import types
import warnings
from contextlib import contextmanager
from typing import Callable, Iterator


def _mapping_proxy(items: dict) -> types.MappingProxyType:
    return types.MappingProxyType(items)


copyreg.pickle(types.MappingProxyType, lambda proxy: (_mapping_proxy, (dict(proxy),)))


def available_cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def worker_count(jobs: int, tasks: int) -> int:
    """Processes for ``tasks`` fingers: ``jobs``, or with 0 every CPU, never more than the
    fingers; 1 means the calling process alone."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise ValueError(f"jobs must be a whole number >= 0 (0: one per CPU), got {jobs!r}")
    return max(1, min(jobs or available_cpus(), tasks))


def _start(filters: list) -> None:
    warnings.filters[:] = filters


@contextmanager
def mapper(workers: int) -> Iterator[Callable]:
    """An ordered ``map(function, *iterables)``: the built-in one for one worker, else over
    ``workers`` spawned processes (a result is taken as it comes, the first error raised)."""
    if workers <= 1:
        yield map
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_start, initargs=(list(warnings.filters),))
    try:
        yield pool.map
    finally:
        pool.shutdown(wait=True, cancel_futures=True)

"""A design's fingers, and each finger's checks, shared between processes (``fabgen build --jobs``).

The calling process takes part: of ``count`` processes, ``count - 1`` are
spawned as soon as the build starts (their imports, about 0.3 s, overlap the
solve), and the tasks are dealt by their stated costs, or in turn, the caller
taking the first (:meth:`Workers.deal`). A hand's fingers are independent until its MuJoCo
file joins them, and a finger's checks fall in two halves (its parts; its
joints, plates and MuJoCo file: :func:`fabgen.validation.validate_files`), so a
one-finger design uses a second process too. Results are taken in task order,
so the output is the same bytes as one process gives. Processes, not threads:
two threads of manifold3d booleans took 0.365 s against 0.368 s one after the
other (measured), and the rest is Python under the GIL. Spawned, not forked:
manifold3d links oneTBB statically, and forking a process whose TBB threads have
started is unsafe.

The workers start with the caller's warning filters (the CLI ignores numpy's
``RuntimeWarning``); the first error in task order is raised in the caller
(:class:`fabgen.errors.FieldError` pickles by its fields). The records'
read-only mappings (``types.MappingProxyType``, which pickle refuses) travel as
the dicts they wrap.
"""

from __future__ import annotations

import copyreg
import os
import types
import warnings
from contextlib import contextmanager
from typing import Callable, Iterator, Sequence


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
    """Processes for ``tasks`` tasks: ``jobs``, or with 0 every CPU, never more than the tasks;
    1 means the calling process alone."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise ValueError(f"jobs must be a whole number >= 0 (0: one per CPU), got {jobs!r}")
    return max(1, min(jobs or available_cpus(), tasks))


def _start(filters: list) -> None:
    warnings.filters[:] = filters


def _warm(modules: tuple[str, ...]) -> None:
    """What a build's tasks import, imported while the caller solves."""
    import importlib

    for name in ("fabgen.pipeline.building", "fabgen.validation") + modules:
        importlib.import_module(name)


class Workers:
    """The calling process and ``count - 1`` spawned ones (see the module docstring), which
    import the modules named in ``warm`` as they start."""

    def __init__(self, count: int, warm: tuple[str, ...] = ()) -> None:
        self.count, self.pool = max(1, count), None
        if self.count > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self.pool = ProcessPoolExecutor(self.count - 1, initializer=_start,
                                            mp_context=multiprocessing.get_context("spawn"),
                                            initargs=(list(warnings.filters),))
            self.pool.submit(_warm, tuple(warm))

    def deal(self, costs: Sequence[float]) -> list[int]:
        """Each task's process (0: the caller): the costliest first, each to the least loaded
        (the lower number on a tie), so equal costs are dealt in turn."""
        loads, owner = [0.0] * self.count, [0] * len(costs)
        for i in sorted(range(len(costs)), key=lambda i: -costs[i]):
            owner[i] = min(range(self.count), key=lambda p: loads[p])
            loads[owner[i]] += costs[i]
        return owner

    def map(self, function: Callable, tasks: Sequence[tuple], here: Sequence[tuple] | None = None,
            costs: Sequence[float] | None = None) -> list:
        """``function(*task)`` of every task, in order (a runner of :mod:`fabgen.tasks`); the
        caller runs its share with the arguments of ``here`` (e.g. a progress callback, which a
        worker cannot be sent); ``costs`` deal the tasks (:meth:`deal`)."""
        here = tasks if here is None else here
        if self.pool is None:
            return [function(*task) for task in here]
        owner = self.deal([1.0] * len(tasks) if costs is None else costs)
        sent = {i: _Pending(function, here[i], self._send(function, task))
                for i, task in enumerate(tasks) if owner[i]}
        done = {}
        try:
            for i in (i for i in range(len(tasks)) if not owner[i]):
                done[i] = function(*here[i])
        except BaseException:
            failed = i
            for j, pending in sent.items():
                if j > failed:
                    pending.future.cancel()
            for j in sorted(j for j in sent if j < failed):
                sent[j].result()  # an error before the caller's is the first in order
            raise
        return [done[i] if i in done else sent[i].result() for i in range(len(tasks))]

    def submit(self, function: Callable, *args) -> "_Pending":
        """``function(*args)`` started on a worker (at once in the caller without one); its
        handle's ``result()`` gives it, or does it in the caller if the worker died."""
        return _Pending(function, args, self._send(function, args) if self.pool else None)

    def _send(self, function: Callable, args: tuple):
        """A future of ``function(*args)`` on the pool; once the pool is broken (a worker died
        earlier), one that raises ``BrokenProcessPool`` so that the caller does the task."""
        from concurrent.futures import Future
        from concurrent.futures.process import BrokenProcessPool

        try:
            return self.pool.submit(function, *args)
        except BrokenProcessPool as error:
            broken: Future = Future()
            broken.set_exception(error)
            return broken

    def close(self, wait: bool = True) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=wait, cancel_futures=True)


class _Pending:
    """A submitted task: its future, or its value when it ran in the caller; a task whose worker
    died (killed, out of memory) is done in the caller when its result is asked for."""

    def __init__(self, function: Callable, args: tuple, future) -> None:
        self.function, self.args, self.future = function, args, future
        self.value = function(*args) if future is None else None

    def result(self):
        from concurrent.futures.process import BrokenProcessPool

        if self.future is None:
            return self.value
        try:
            return self.future.result()
        except BrokenProcessPool:
            return self.function(*self.args)


@contextmanager
def workers(count: int, warm: tuple[str, ...] = ()) -> Iterator[Workers]:
    """:class:`Workers` of ``count`` processes (which import ``warm`` as they start), shut down
    on leaving (at once after an error)."""
    pool = Workers(count, warm)
    try:
        yield pool
    except BaseException:
        pool.close(wait=False)
        raise
    pool.close()

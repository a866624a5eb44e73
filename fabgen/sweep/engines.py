"""Where a sweep's designs run: the standard library's process pool, or a Dask cluster.

Both are ``concurrent.futures`` executors running :func:`~.task.evaluate`:

- **process pool** (the default, nothing to install): ``ProcessPoolExecutor``
  with the ``forkserver`` start method, the server preloading fabgen, so each
  worker starts with numpy and manifold3d imported and none inherits the
  parent's threads (the progress display's);
- **Dask** (``pip install fabgen[dask]``): ``distributed.Client(address)
  .get_executor()`` for a running scheduler (``dask scheduler``, or a cluster
  from dask-jobqueue's ``SLURMCluster`` or dask-kubernetes), or a
  ``LocalCluster`` of single-threaded worker processes for ``local``.

:func:`run` keeps a bounded window of designs in flight and yields each row as
it arrives. A process-pool worker that dies (a crash, the out-of-memory killer)
breaks the pool: the designs then in flight run again one at a time in a new
pool, so the one that kills its worker gets an ``error`` row and no other does.
Dask retries a design whose worker died and gives up with ``KilledWorker``,
which becomes that design's ``error`` row.
"""

from __future__ import annotations

import logging
import multiprocessing
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Iterable, Iterator

from .rows import Row
from .task import Task, evaluate

#: designs in flight per worker: enough to keep each busy, few enough that a kill loses little
WINDOW_PER_WORKER = 2
DASK_CONNECT_TIMEOUT_S = 20


def process_pool(workers: int) -> ProcessPoolExecutor:
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["fabgen.sweep.task", "fabgen.pipeline"])
    return ProcessPoolExecutor(max_workers=workers, mp_context=context)


@contextmanager
def dask_executor(address: str, workers: int):
    """A ``concurrent.futures`` executor on a Dask cluster (``local``: a LocalCluster of ``workers``)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        from ..errors import FabgenError

        raise FabgenError("--dask needs Dask: pip install 'fabgen[dask]'") from None
    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _error_row(task: Task, error: BaseException) -> Row:
    return Row(key=task.key, overrides=task.overrides, outcome="error",
               message=f"{type(error).__name__}: {error}")


def run(executor, tasks: Iterable[Task], window: int, new_pool=None,
        function=evaluate) -> Iterator[Row]:
    """Each task's row as it arrives, at most ``window`` in flight; closes ``executor`` at the end.

    ``new_pool``: makes a fresh executor when this one breaks (the process
    pool); the tasks that were in flight then run again one at a time, and
    one that breaks a pool by itself gets an ``error`` row. ``function``
    (:func:`~.task.evaluate`) makes a task's row.
    """
    queue = iter(tasks)
    retry: list[Task] = []  # in flight when a pool broke
    pending: dict = {}
    try:
        while True:
            solo = bool(retry)
            if retry and not pending:
                task = retry.pop(0)
                pending[executor.submit(function, task)] = task
            while not solo and len(pending) < window:
                task = next(queue, None)
                if task is None:
                    break
                pending[executor.submit(function, task)] = task
            if not pending:
                return
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = None
            for future in done:
                task = pending.pop(future)
                try:
                    yield future.result()
                except BrokenProcessPool as error:
                    if new_pool is None:
                        raise
                    broken = error
                    if solo:  # it ran by itself: it broke the pool
                        yield _error_row(task, error)
                    else:
                        retry.append(task)
                except Exception as error:  # noqa: BLE001 - e.g. Dask's KilledWorker
                    yield _error_row(task, error)
            if broken is not None:
                retry += list(pending.values())
                executor.shutdown(wait=False)
                executor, pending = new_pool(), {}
    finally:
        for future in pending:
            future.cancel()
        executor.shutdown(wait=True)

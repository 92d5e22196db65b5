"""Where a study's cases run: local processes (the default) or a Dask cluster.

:func:`open_executor` gives a ``concurrent.futures.Executor`` for
:func:`study.runner.run_cases`:

* ``scheduler=None``: a local process pool of ``jobs`` workers (one job: this process,
  one case at a time). Nothing to start.
* ``scheduler="local-dask"``: a Dask ``LocalCluster`` of ``jobs`` worker processes with
  one thread each, started here and stopped at the end.
* ``scheduler=ADDRESS``: an existing Dask cluster, through ``distributed.Client(ADDRESS)``.

Dask is optional (the ``dask`` extra). A worker process runs one case at a time whatever
its thread count: two PyBullet clients must not share a process through threads, so a
case on a Dask worker holds a per-process lock. The results are small
(:class:`study.cases.CaseResult`) and come back through the client. Every worker must run
the same project: a case's key covers the project's source as this process sees it, so
:func:`open_executor` asks each worker for its project version and source hash and
refuses a cluster on which they differ.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import os
import threading
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from study.cases import source_hash

__all__ = [
    "DASK_EXTRA",
    "MAX_JOBS",
    "DaskExecutor",
    "ExecutorError",
    "Workers",
    "open_executor",
]

#: The most worker processes a local pool may have (every --jobs option).
MAX_JOBS = 64

#: What to install for ``--scheduler``.
DASK_EXTRA = "pip install 'tractor-trailer-xval[dask]'"
#: Seconds to wait for a scheduler before giving up.
CONNECT_TIMEOUT = 10.0
LOCAL_DASK = "local-dask"
#: Where a cluster this module starts listens: a free loopback port. With ``None`` its
#: scheduler still took port 8787, and a second cluster on the machine then moved to
#: another port leaving a socket open (a ResourceWarning).
LOCAL_DASHBOARD = "127.0.0.1:0"


class ExecutorError(Exception):
    """The executor cannot be had (no Dask, no scheduler, mismatched workers): one line."""


@dataclass(frozen=True)
class Workers:
    """What the cases run on, for the summary line.

    Attributes
    ----------
    kind : str
        ``"this process"``, ``"process pool"``, ``"local-dask"`` or ``"dask"``.
    count : int
        Worker processes (for an existing cluster, those connected at the start).
    where : str
        The scheduler's address, or ``""``.
    """

    kind: str
    count: int
    where: str = ""

    def line(self) -> str:
        at = f" at {self.where}" if self.where else ""
        plural = "" if self.count == 1 else "es"
        return f"{self.kind}{at}, {self.count} worker process{plural}"


class _LocalPool(cf.Executor):
    """A process pool made when the first case has to run (a resumed study may need none).

    :meth:`start` makes it at once: call it before starting threads of one's own, so that
    the workers are forked from a process in which no other thread runs (the caller's
    waits for the one that forks).

    The workers are forked from a short-lived thread of their own (:func:`_fork_workers`),
    so that each worker runs its cases on that thread's shallow Python stack, the same
    wherever the pool is opened. Forked from the caller's thread, a worker inherits the
    caller's call depth: inside pytest that put the run loops' calls at a boundary of
    CPython 3.11's frame-stack chunks, where every call and return mapped and unmapped a
    16 KiB chunk (926,000 times in one quick tyre sweep, its workers 26.2 s of CPU against
    12.5 s; CPython gh-142183, fixed in 3.13 and later by keeping one spare chunk).
    """

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self._pool: cf.Executor | None = None
        self._lock = threading.Lock()

    def start(self) -> cf.Executor:
        with self._lock:
            if self._pool is None:
                if self.jobs == 1:  # this process, one case at a time
                    self._pool = cf.ThreadPoolExecutor(max_workers=1)
                else:
                    self._pool = cf.ProcessPoolExecutor(max_workers=self.jobs)
                    # With fork, the first submit starts every worker (Python 3.11): do it
                    # here, and wait until they are up.
                    _fork_workers(self._pool)
            return self._pool

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        return self.start().submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            pool = self._pool
        if pool is not None:
            pool.shutdown(wait=wait, cancel_futures=cancel_futures)


def _fork_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Start ``pool``'s workers from a new thread (its first submit forks them all) and
    wait for them: each worker then runs on that thread's stack alone (:class:`_LocalPool`)."""
    failed: list[BaseException] = []

    def first_submit() -> None:
        try:
            pool.submit(os.getpid).result()
        except BaseException as exc:  # re-raised in the caller's thread
            failed.append(exc)

    starter = threading.Thread(target=first_submit, name="pool-start")
    starter.start()
    starter.join()
    if failed:
        raise failed[0]


_ONE_CASE = threading.Lock()


def _one_at_a_time(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """Run ``fn`` on a Dask worker, never beside another case in the same process."""
    with _ONE_CASE:
        return fn(*args, **kwargs)


def _identity() -> dict[str, str | None]:
    """What a worker runs: the project's version and the hash of its source.

    The worker also imports the run loop and every engine's adapter here, once, as a
    forked pool worker inherits them: its first case then pays for no import.
    """
    import importlib

    from kinematic.provenance import versions
    from physics.engine import ENGINES

    for module in ("study.runner", "physics.loop", *(s.module for s in ENGINES.values())):
        importlib.import_module(module)
    return {"version": versions()["tractor-trailer-xval"], "source": source_hash()}


class DaskExecutor(cf.Executor):
    """A ``concurrent.futures`` executor on a ``distributed.Client``.

    Tasks are submitted with ``pure=False`` (a study never wants Dask to merge two
    submissions: identical cases are merged by key before they get here) and run one at a
    time per worker process. The futures are ``concurrent.futures.Future`` objects, so
    ``as_completed`` and ``cancel`` work as on a process pool.
    """

    def __init__(self, client: Any) -> None:
        self.client = client
        self._inner = client.get_executor(pure=False)
        self._futures: weakref.WeakSet[cf.Future] = weakref.WeakSet()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        future = self._inner.submit(_one_at_a_time, fn, *args, **kwargs)
        self._futures.add(future)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        if cancel_futures:  # a queued task is dropped; a running one finishes on its worker
            for future in list(self._futures):
                future.cancel()
        self._inner.shutdown(wait=wait)


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ExecutorError(f"--scheduler needs Dask distributed: {DASK_EXTRA}") from None
    return distributed


def _check_workers(client: Any, where: str) -> int:
    """The number of workers; ExecutorError if one runs another project than this one."""
    mine = _identity()
    theirs = client.run(_identity)
    for worker, ident in sorted(theirs.items()):
        if ident != mine:
            raise ExecutorError(
                f"worker {worker} of {where} runs tractor-trailer-xval {ident['version']} "
                f"(source {ident['source'][:12]}), this process {mine['version']} (source "
                f"{mine['source'][:12]}): install the same project version on every worker"
            )
    return len(theirs)


@contextlib.contextmanager
def open_executor(
    jobs: int, scheduler: str | None = None, *, timeout: float | None = None
) -> Iterator[tuple[cf.Executor, Workers]]:
    """The executor of a study and a description of its workers; closed on exit.

    Parameters
    ----------
    jobs : int
        Worker processes of the local pool or of ``local-dask`` (ignored for an address).
    scheduler : str, optional
        None (local processes), ``"local-dask"`` or a scheduler address
        (``tcp://host:8786``).
    timeout : float, optional
        Seconds to wait for the scheduler (default :data:`CONNECT_TIMEOUT`).

    Raises
    ------
    ExecutorError
        Dask is not installed, the scheduler cannot be reached, or a worker runs another
        version of the project.
    """
    if scheduler is None:
        pool = _LocalPool(jobs)
        kind = "this process" if jobs == 1 else "process pool"
        try:
            yield pool, Workers(kind, jobs)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    distributed = _import_distributed()
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    with contextlib.ExitStack() as stack:
        if scheduler == LOCAL_DASK:
            import dask

            # Dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 in their workers, which hands
            # freed memory back to the OS at once; our cases allocate little, and on the
            # bench grid it made the cases 5 % slower (8.8 s against 8.4 s on 2 workers).
            # A cluster this study starts itself keeps glibc's default.
            stack.enter_context(
                dask.config.set(
                    {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
                )
            )
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=jobs,
                    threads_per_worker=1,  # two PyBullet clients must not share a process
                    processes=True,
                    dashboard_address=LOCAL_DASHBOARD,
                    # Its workers log a warning for each task cancelled by an interrupt.
                    silence_logs=logging.ERROR,
                )
            )
            where, kind = "", LOCAL_DASK
            client = stack.enter_context(distributed.Client(cluster))
        else:
            where, kind = scheduler, "dask"
            try:
                client = distributed.Client(scheduler, timeout=timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise ExecutorError(
                    f"--scheduler {scheduler!r}: cannot reach the scheduler within "
                    f"{timeout:g} s ({first})"
                ) from None
            stack.enter_context(client)
        count = _check_workers(client, where or LOCAL_DASK)
        if count == 0:
            raise ExecutorError(
                f"--scheduler {scheduler!r}: the scheduler has no workers: start some with "
                f"`dask worker {where or 'ADDRESS'} --nthreads 1`"
            )
        executor = DaskExecutor(client)
        try:
            yield executor, Workers(kind, count, where)
        finally:
            executor.shutdown(wait=False, cancel_futures=True)

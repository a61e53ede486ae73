"""Where independent pieces of work run: this process, local processes, or a dask cluster.

Results never depend on where work ran: every piece carries its own seeds, and results come
back in the order the pieces were given.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, TypeVar

from study.errors import StudyError

__all__ = ["map_in_order", "dask_client", "check_workers", "worker_context", "worker_pool",
           "adopt_environment", "DASK_TIMEOUT_S"]

T = TypeVar("T")
R = TypeVar("R")

DASK_TIMEOUT_S = 30.0
"""Seconds to wait for a dask scheduler to answer before giving up."""


def worker_context(*preload: str) -> multiprocessing.context.BaseContext:
    """How the platform starts its local worker processes.

    On Linux, a fork server: a clean interpreter, started once per process, imports ``preload``
    (module names: what the workers will run) and forks each worker from that state, so that a
    worker starts in milliseconds instead of importing the simulation again. Elsewhere each
    worker is a spawned interpreter (on macOS forking after the system's numerical libraries
    have loaded is unsafe, which is why Python spawns there by default). Either way a worker
    starts from a clean interpreter, not from whatever the caller has loaded, and receives the
    caller's ``sys.path`` and working folder; give it the caller's environment variables with
    :func:`adopt_environment` (a fork server has those of when it started).

    ``preload`` takes effect when the process first starts workers: the fork server then lives
    as long as the process, and the workers of later calls import what else they need
    themselves.
    """
    if not sys.platform.startswith("linux"):
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(preload))
    return context


def adopt_environment(environment: dict[str, str]) -> None:
    """In a worker process: take ``environment`` (the caller's ``os.environ``) as its own.
    Variables that a library reads when it is imported (``NUMBA_*``, ``OMP_*``) keep the values
    the fork server had when the process first started workers."""
    if os.environ != environment:
        os.environ.clear()
        os.environ.update(environment)


def check_workers(jobs: int, dask: str | None) -> None:
    """Reject a worker request that cannot be honoured.

    Raises
    ------
    StudyError
        If ``jobs < 1``, ``dask`` is empty, or both ``jobs > 1`` and ``dask`` are given.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise StudyError(f"--jobs: must be an integer of at least 1, found {jobs!r}")
    if dask is not None:
        if not isinstance(dask, str) or not dask.strip():
            raise StudyError(f"--dask: a scheduler address such as tcp://host:8786 is expected, "
                             f"found {dask!r}")
        if jobs > 1:
            raise StudyError("--jobs and --dask exclude each other (local processes or a cluster)")


@contextmanager
def dask_client(address: str, timeout: float = DASK_TIMEOUT_S) -> Iterator[Any]:
    """A connected ``dask.distributed.Client``.

    Raises
    ------
    StudyError
        If dask.distributed is missing or the scheduler does not answer.
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise StudyError("--dask needs the dask.distributed package: "
                         "pip install 'dask[distributed]'") from None
    try:
        client = Client(address.strip(), timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise StudyError(f"--dask: cannot connect to the scheduler at {address!r}: {exc}") from None
    with client:
        yield client


def map_in_order(fn: Callable[[T], R], items: Sequence[T], *, jobs: int = 1,
                 dask: str | None = None) -> list[R]:
    """``[fn(item) for item in items]``, in this process, in ``jobs`` processes or on dask.

    ``fn`` and the items must be picklable; local processes start from a clean interpreter
    whatever libraries the caller has loaded (:func:`worker_context`).
    """
    check_workers(jobs, dask)
    if dask is not None:
        with dask_client(dask) as client:
            return list(client.gather(client.map(fn, list(items), pure=False)))
    if jobs == 1 or len(items) <= 1:
        return [fn(item) for item in items]
    with worker_pool(min(jobs, len(items)), fn.__module__) as pool:
        return list(pool.map(fn, items))


_POLL_S = 0.2
"""How often a worker checks that its caller is alive, s (it ends within this after a kill)."""


@contextmanager
def worker_pool(jobs: int, *preload: str) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``jobs`` local worker processes (:func:`worker_context` with ``preload``) that
    take the caller's environment variables and end as soon as the caller ends (a killed
    caller leaves no worker computing for nobody).

    Leaving the block normally waits for the pool's work; leaving it on an exception (an
    error, Ctrl-C, SIGTERM) ends the workers at once, their work unfinished (callers give the
    workers only work whose loss costs time, never data)."""
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=worker_context(*preload),
                               initializer=_start_worker, initargs=(os.getpid(), dict(os.environ)))
    try:
        yield pool
        pool.shutdown(wait=True)
    except BaseException:
        _stop_workers(pool)
        raise


def _start_worker(caller_pid: int, environment: dict[str, str]) -> None:
    """In a worker process: the caller's environment variables (:func:`adopt_environment`), and
    an end as soon as the caller ``caller_pid`` has ended. A daemon thread polls the caller.

    The worker's parent is the caller itself or the caller's fork server
    (:func:`worker_context`), which may outlive the caller while the workers it forked run: so
    the caller is watched, and the parent too."""
    adopt_environment(environment)
    parent_pid = os.getppid()

    def watch() -> None:
        while os.getppid() == parent_pid and _alive(caller_pid):
            time.sleep(_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-caller", daemon=True).start()


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a killed process that its parent has not yet reaped, a
    zombie, has ended). On Windows, where ``os.kill(pid, 0)`` would send a Ctrl-C, the worker's
    parent (the caller: workers are spawned there) is all that is watched."""
    if os.name == "nt":
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as stat:
            state = stat.read().rpartition(b")")[2].split()[0]
    except (OSError, IndexError):
        return True  # a system without /proc: the process exists
    return state not in (b"Z", b"X")


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End a pool's workers now, their work unfinished. Waiting for them instead
    (``shutdown(wait=True)``) takes their work's time, and a SIGTERM that lands inside that
    wait left the pool's workers waiting for work that never came, and the process with them."""
    terminate = getattr(pool, "terminate_workers", None)  # Python 3.14
    if terminate is not None:
        terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    results = getattr(pool, "_result_queue", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5.0)
    # A worker ended while it sent a result leaves half a message in the result pipe, and the
    # pool's thread waits for the rest (the process with it, at its exit): with the workers gone
    # this end is the pipe's last writer, so closing it gives that thread an end of file.
    writer = getattr(results, "_writer", None)
    if writer is not None:
        writer.close()

"""Where independent pieces of work run: this process, local processes, or a dask cluster.

Results never depend on where work ran: every piece carries its own seeds, and results come
back in the order the pieces were given.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, TypeVar

from study.errors import StudyError

__all__ = ["map_in_order", "dask_client", "check_workers", "worker_context", "adopt_environment",
           "DASK_TIMEOUT_S"]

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
    context = worker_context(fn.__module__)
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=context,
                             initializer=adopt_environment, initargs=(dict(os.environ),)) as pool:
        return list(pool.map(fn, items))

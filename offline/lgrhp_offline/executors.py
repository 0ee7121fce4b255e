"""Where the long offline jobs run: a local process pool (the default), or a running Dask
cluster (``--scheduler ADDRESS``). Both offer the same ``map_unordered``; the tasks are pure
functions of their argument that return their results (the caller writes the files), so the
results do not depend on the executor, and the workers need only the project installed.

A cluster, for example on loopback or a LAN (see the README, "Scale-out"):

    .venv/bin/dask scheduler --host 127.0.0.1 --port 8786
    .venv/bin/dask worker tcp://127.0.0.1:8786 --nworkers 2 --nthreads 1
    ./lgrhp datagen --cs2 500 --scheduler tcp://127.0.0.1:8786
"""
from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Iterable, Iterator, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: how often a task that raised (or whose worker was lost) is run again on a Dask cluster
DASK_RETRIES = 2
#: how long to try to reach a scheduler before saying none answers [s]
CONNECT_TIMEOUT_S = 10.0


class TaskExecutor(Protocol):
    def map_unordered(self, fn: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        """Run ``fn`` on every task, yielding results as they complete (any order)."""


class LocalPoolExecutor:
    """A process pool on this machine (one worker per core by default). ``spawn``: fresh
    worker processes instead of forks, for callers that already run torch's thread pools
    (forking those can deadlock)."""

    def __init__(self, workers: int, spawn: bool = False) -> None:
        self.workers = workers
        self.context = multiprocessing.get_context("spawn") if spawn else None

    def map_unordered(self, fn, tasks):
        tasks = list(tasks)
        if self.workers <= 1:
            for t in tasks:
                yield fn(t)
            return
        with ProcessPoolExecutor(max_workers=self.workers, mp_context=self.context) as pool:
            futures = [pool.submit(fn, t) for t in tasks]
            for f in as_completed(futures):
                yield f.result()


class DaskExecutor:
    """Tasks on a running Dask cluster (``distributed``). A task that raises is retried
    :data:`DASK_RETRIES` times; the scheduler reschedules the tasks of a worker that is lost.
    Workers must import the project (the tasks are module-level functions of ``lgrhp_*``)."""

    def __init__(self, address: str, retries: int = DASK_RETRIES) -> None:
        self.address = address
        self.retries = retries

    def map_unordered(self, fn, tasks):
        from distributed import Client
        from distributed import as_completed as dask_completed

        tasks = list(tasks)
        if not tasks:
            return
        try:
            client = Client(self.address, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise RuntimeError(f"no Dask scheduler answers at {self.address} within {CONNECT_TIMEOUT_S:.0f} s "
                               f"(start one with: dask scheduler; see the README): {exc}") from None
        with client:
            futures = client.map(fn, tasks, pure=False, retries=self.retries)
            for f in dask_completed(futures):
                yield f.result()


def make_executor(workers: int, scheduler: str | None = None, spawn: bool = False) -> TaskExecutor:
    """The Dask cluster at ``scheduler`` if given, else a local pool of ``workers``."""
    return DaskExecutor(scheduler) if scheduler else LocalPoolExecutor(workers, spawn=spawn)


def add_executor_arguments(parser, workers_default: int, workers_help: str = "local worker processes") -> None:
    parser.add_argument("--workers", type=int, default=workers_default, help=workers_help)
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the tasks on the Dask cluster of this scheduler (e.g. tcp://127.0.0.1:8786) "
                             "instead of the local pool")

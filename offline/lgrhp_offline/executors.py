"""Where data-generation tasks run. A cluster executor only has to offer the same ``map``."""
from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Iterable, Iterator, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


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

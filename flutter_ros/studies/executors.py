"""Running a study's tasks: in this process, on a local process pool or on a Dask cluster, with progress.

A task is ``(function, argument, n_points)``; :func:`execute` returns the results of all tasks (one per
point) in task order whatever the executor, so results do not depend on where they ran. The local pool forks its
workers (where the platform can) after a warm-up in this process: what the warm-up loaded (the compiled
kernels, the identified systems) the workers inherit instead of repeating it each.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

import numpy as np

from flutter_ros.extras import require

__all__ = ["Progress", "Task", "execute", "chunks", "interleaved"]

#: a study's result of one point (a sweep's SweepResult, a map's cells)
Result = TypeVar("Result")
#: (function(argument, settings) -> one result per point, argument, number of points)
Task = tuple[Callable[..., list[Result]], Any, int]


class Progress:
    """A tqdm bar on stderr (a plain counter without tqdm), or nothing when not enabled.

    Parameters
    ----------
    total : int
        Points the study will compute (the bar's 100 %).
    enabled : bool
        Show progress at all (``False``: :meth:`update` only counts).
    desc : str
        Label in front of the bar or counter, e.g. ``"sweep"``.
    """

    def __init__(self, total: int, enabled: bool, desc: str) -> None:
        self._bar = None
        self._done = 0
        self._total = total
        self._enabled = enabled
        self._desc = desc
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._bar = None
            else:
                self._bar = tqdm(total=total, desc=desc, unit="pt", file=sys.stderr)

    def update(self, n: int) -> None:
        """``n`` more points done."""
        self._done += n
        if self._bar is not None:
            self._bar.update(n)
        elif self._enabled:
            print(f"\r{self._desc}: {self._done}/{self._total} points", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        """End the bar (or the counter's line)."""
        if self._bar is not None:
            self._bar.close()
        elif self._enabled:
            print(file=sys.stderr)


def execute(tasks: list[Task[Result]], settings: Any, workers: int, scheduler: str | None, client: Any,
            progress: Progress, warm_up: Callable[[], None] | None = None) -> list[Result]:
    """Run ``(function, argument, n_points)`` tasks in process, on a pool or on Dask; results in task order.

    Parameters
    ----------
    tasks : list of Task
        ``(function, argument, n_points)``: ``function(argument, settings)`` returns ``n_points`` results.
    settings : Any
        The study's settings, passed to every task (picklable for a pool or Dask).
    workers : int
        Local worker processes; ≤ 1 (or a single task) runs the tasks here, one after the other.
    scheduler : str or None
        Address of a Dask scheduler (``"tcp://host:8786"``) to run the tasks on (needs the ``sweep``
        extra); takes precedence over ``workers``.
    client : dask.distributed.Client or None
        An open Dask client to use instead (not closed here); takes precedence over ``scheduler``.
    progress : Progress
        Advanced by each task's ``n_points`` as it completes.
    warm_up : callable, optional
        Runs in this process before a local pool is forked (not for Dask, whose workers are
        processes of their own).

    Returns
    -------
    list
        All tasks' results, in task order.
    """
    results: list[list[Result] | None] = [None] * len(tasks)
    if client is not None or scheduler is not None:
        require("dask", extra="sweep", purpose="a sweep or map on a Dask scheduler")
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_as_completed

        own = client is None
        dclient = Client(scheduler) if own else client
        try:
            futures = {dclient.submit(fn, arg, settings, pure=False): i for i, (fn, arg, _) in enumerate(tasks)}
            for fut in dask_as_completed(list(futures)):
                i = futures[fut]
                results[i] = fut.result()
                progress.update(tasks[i][2])
        finally:
            if own:
                dclient.close()
    elif workers <= 1 or len(tasks) == 1:
        for i, (fn, arg, n) in enumerate(tasks):
            results[i] = fn(arg, settings)
            progress.update(n)
    else:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        if warm_up is not None:
            warm_up()
        with ProcessPoolExecutor(max_workers=workers, mp_context=_fork_context()) as pool:
            _submit_all(pool, tasks, settings, results, progress)
    return [result for chunk in results for result in (chunk or [])]


def _submit_all(pool: Executor, tasks: list[Task[Result]],
                settings: Any, results: list[list[Result] | None], progress: Progress) -> None:
    futures = {pool.submit(fn, arg, settings): i for i, (fn, arg, _) in enumerate(tasks)}
    for fut in as_completed(futures):
        i = futures[fut]
        results[i] = fut.result()
        progress.update(tasks[i][2])


def _fork_context() -> Any:
    """The fork start method where the platform has it (the workers inherit this process's memory),
    else the platform's default."""
    if "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return None


def interleaved(points: list[Any], n_chunks: int) -> list[list[Any]]:
    """Split into ``n_chunks`` parts taking every n-th point: each part samples the whole range (cheap
    damped and costly chaotic points alike), so that parts run in parallel take about the same time."""
    n_chunks = max(1, min(n_chunks, len(points)))
    return [points[k::n_chunks] for k in range(n_chunks)]


def chunks(points: list[Any], n_chunks: int) -> list[list[Any]]:
    """Contiguous split of ``points`` into ``n_chunks`` near-equal parts (at most one per point, none empty).

    A batch costs about one pass per switch of its busiest trajectory, so neighbouring speeds (alike
    in switching rate) belong together: the low-speed chunk then needs fewer passes.
    """
    n_chunks = max(1, min(n_chunks, len(points)))
    bounds = np.linspace(0, len(points), n_chunks + 1).round().astype(int)
    return [points[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]



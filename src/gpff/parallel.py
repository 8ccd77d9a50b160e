"""Sweeps of independent tasks: in this process, in local worker processes (joblib), or on a Dask cluster.

Every sweep of gpff (error over many positions, Monte-Carlo over seeds, design comparisons) is a list
of independent tasks, each a call ``fn(task)`` of a module-level function whose result depends on
the task alone (its random generators are seeded from the task). :func:`map_tasks` runs them and
returns the results in the order of the tasks, so the outcome is the same, bit for bit, whether the
sweep ran here, in ``jobs`` local processes or on a cluster.

joblib (a dependency of scikit-learn) runs the local processes; it is used rather than a pool of our
own for its process reuse (loky) and its memory-mapped transfer of large arrays.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

__all__ = ["map_tasks"]

T = TypeVar("T")
R = TypeVar("R")


def _check_jobs(jobs: object) -> int:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer number of worker processes, got {jobs!r}")
    return jobs


def map_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[R]:
    """``[fn(t) for t in tasks]``, here, in local processes or on a Dask cluster; results in task order.

    Parameters
    ----------
    fn
        A module-level function (worker processes import it by name); its result must depend on its
        task alone.
    tasks
        The tasks; each is sent to a worker, so keep them small (a configuration and an index, not
        the data a task computes).
    jobs
        Local worker processes (>= 1; 1 runs in this process). Ignored when ``scheduler`` is given.
    scheduler
        Address of a Dask scheduler (``tcp://host:port``); needs the ``dask`` extra.
    progress
        Called with the number of tasks finished so far.

    Returns
    -------
    list
        ``fn(task)`` for every task, in the order of ``tasks``.
    """
    n_jobs = _check_jobs(jobs)
    report = progress or (lambda _done: None)
    items = list(tasks)
    if scheduler is not None:
        raise NotImplementedError("Dask scheduler support is not built yet")
    if n_jobs == 1 or len(items) <= 1:
        out: list[R] = []
        for item in items:
            out.append(fn(item))
            report(len(out))
        return out
    from joblib import Parallel, delayed

    results: list[R] = []
    runner = Parallel(n_jobs=min(n_jobs, len(items)), return_as="generator")
    for value in runner(delayed(fn)(item) for item in items):  # ordered as submitted
        results.append(value)
        report(len(results))
    return results

"""Sweeps of independent tasks: in this process, in local worker processes (joblib), or on a Dask cluster.

Every sweep of gpff (error over many positions, Monte-Carlo over seeds, design comparisons) is a list
of independent tasks, each a call ``fn(task)`` of a module-level function whose result depends on
the task alone (its random generators are seeded from the task). :func:`map_tasks` runs them and
returns the results in the order of the tasks, so the outcome is the same, bit for bit, whether the
sweep ran here, in ``jobs`` local processes or on a cluster.

joblib (a dependency of scikit-learn) runs the local processes; it is used rather than a pool of our
own for its process reuse (loky) and its memory-mapped transfer of large arrays. A Dask cluster
(``distributed``, the optional extra ``dask``: ``pip install "gpff[dask]"``) runs sweeps that outgrow
one machine; Dask is imported only when a scheduler address is given.
"""

from __future__ import annotations

import functools
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar
from urllib.parse import urlsplit

__all__ = ["DASK_MISSING", "SCHEMES", "check_scheduler", "check_scheduler_address", "map_tasks"]

T = TypeVar("T")
R = TypeVar("R")

#: Address schemes of a Dask scheduler that :func:`map_tasks` accepts.
SCHEMES = ("tcp", "tls", "inproc")
#: The message when a scheduler is given but Dask is not installed.
DASK_MISSING = (
    'a Dask scheduler (--scheduler) needs dask and distributed: install the extra, pip install "gpff[dask]" '
    '(from a source tree: pip install -e ".[dask]")'
)
#: Longest task description in the note added to a failed task's exception, characters.
_TASK_REPR = 200


def _check_jobs(jobs: object) -> int:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer number of worker processes, got {jobs!r}")
    return jobs


def check_scheduler_address(address: object) -> str:
    """``address`` if it is a Dask scheduler address, else ValueError naming ``--scheduler``.

    Parameters
    ----------
    address
        ``tcp://host:port`` or ``tls://host:port`` (what ``dask scheduler`` prints), or
        ``inproc://…`` (a scheduler in this process).

    Returns
    -------
    str
        The address, unchanged.
    """
    example = "e.g. tcp://10.0.0.5:8786, the address `dask scheduler` prints"
    if not isinstance(address, str):
        raise ValueError(f"the scheduler address (--scheduler) must be a string ({example}), got {address!r}")
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in SCHEMES or not rest:
        raise ValueError(
            f"the scheduler address (--scheduler) must be SCHEME://HOST:PORT with SCHEME one of "
            f"{', '.join(SCHEMES)} ({example}), got {address!r}"
        )
    if scheme in ("tcp", "tls"):
        parts = urlsplit(address)
        try:
            port = parts.port
        except ValueError:
            port = None
        if not parts.hostname or port is None or not 1 <= port <= 65535 or parts.path or parts.query or parts.fragment:
            raise ValueError(
                f"the scheduler address (--scheduler) must be {scheme}://HOST:PORT with a port number 1-65535 "
                f"({example}), got {address!r}"
            )
    return address


def _distributed() -> Any:
    """The ``distributed`` module, or ImportError with :data:`DASK_MISSING`."""
    try:
        import distributed
    except ImportError as exc:
        raise ImportError(DASK_MISSING) from exc
    return distributed


def _connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` (the caller closes it)."""
    distributed = _distributed()
    import dask

    timeout = dask.config.get("distributed.comm.timeouts.connect")
    try:
        return distributed.Client(address, set_as_default=False)
    except OSError as exc:  # TimeoutError and ConnectionRefusedError are OSErrors
        raise ConnectionError(
            f"no Dask scheduler answered at {address} (--scheduler) within {timeout} ({exc}): start one with "
            f"`dask scheduler` and workers with `dask worker {address}`, or check the address, its port and "
            f"the firewall (the wait is Dask's setting distributed.comm.timeouts.connect)"
        ) from exc


def check_scheduler(address: object) -> str:
    """Check that a Dask scheduler answers at ``address`` (connect, then close), before a long study.

    Parameters
    ----------
    address
        As :func:`check_scheduler_address`.

    Returns
    -------
    str
        The address.

    Raises
    ------
    ValueError
        The address is malformed.
    ImportError
        Dask is not installed (:data:`DASK_MISSING`).
    ConnectionError
        Nothing answered within Dask's connect timeout (``distributed.comm.timeouts.connect``, 30 s by
        default; the environment variable ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT`` sets it).
    """
    checked = check_scheduler_address(address)
    _connect(checked).close()
    return checked


def _describe(fn: Callable[..., Any], index: int, n: int, task: object) -> str:
    text = repr(task)
    if len(text) > _TASK_REPR:
        text = text[:_TASK_REPR] + "…"
    name = getattr(fn, "__qualname__", repr(fn))
    return f"gpff.parallel.map_tasks: task {index} of {n} (counted from 0) failed: {name}({text})"


def _call(fn: Callable[[T], R], index: int, n: int, task: T) -> R:
    """``fn(task)``; an exception it raises gets a note saying which task failed (kept when pickled)."""
    try:
        return fn(task)
    except Exception as exc:
        exc.add_note(_describe(fn, index, n, task))
        raise


@dataclass(frozen=True)
class _Boxed(Generic[T]):
    """A task as Dask sees it: opaque (Dask would run a tuple that starts with a callable as a task of its graph)."""

    task: T


def _unbox(fn: Callable[[T], R], boxed: _Boxed[T]) -> R:
    return fn(boxed.task)


def _on_cluster(fn: Callable[[T], R], items: list[T], address: str, report: Callable[[int], None]) -> list[R]:
    distributed = _distributed()
    client = _connect(address)
    try:
        # keys of this call alone (as pure=False makes them), named after fn for Dask's dashboard
        name = getattr(fn, "__name__", "task")
        keys = [f"{name}-{uuid.uuid4().hex}-{i}" for i in range(len(items))]
        futures = client.map(functools.partial(_unbox, fn), [_Boxed(t) for t in items], key=keys)
        index = {f.key: i for i, f in enumerate(futures)}
        done = 0
        for future in distributed.as_completed(futures, loop=client.loop):
            if future.status != "finished":  # "error", or "cancelled" when the scheduler gave up on it
                i = index[future.key]
                try:
                    future.result()  # re-raises the task's exception, with its traceback on the worker
                except BaseException as exc:
                    client.cancel(futures)
                    exc.add_note(_describe(fn, i, len(items), items[i]))
                    raise
                client.cancel(futures)
                raise RuntimeError(
                    f"{_describe(fn, i, len(items), items[i])}: the Dask scheduler at {address} reports it "
                    f"{future.status}"
                )
            done += 1
            report(done)
        return list(client.gather(futures))  # in the order of the tasks
    finally:
        client.close()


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
        A module-level function (worker processes import it by name, so on a cluster the workers need
        the same gpff installed); its result must depend on its task alone.
    tasks
        The tasks; each is sent to a worker, so keep them small (a configuration and an index, not
        the data a task computes).
    jobs
        Local worker processes (>= 1; 1 runs in this process). Ignored when ``scheduler`` is given.
    scheduler
        Address of a Dask scheduler (``tcp://host:port``, ``tls://host:port`` or ``inproc://…``;
        :func:`check_scheduler_address`); needs the ``dask`` extra (``pip install "gpff[dask]"``).
        A client is connected for this call and closed at its end; the tasks' keys are fresh
        (``<fn name>-<uuid>-<index>``: never shared with another call). A worker lost while it runs a task
        (crash, killed, its machine gone) is not an error: the Dask scheduler runs the task again on
        another worker, up to its ``distributed.scheduler.allowed-failures`` times (3 by default)
        before it gives the task up as ``KilledWorker``. The connection waits Dask's
        ``distributed.comm.timeouts.connect`` (30 s by default) for the scheduler; a scheduler without
        workers keeps the tasks until workers join.
    progress
        Called with the number of tasks finished so far (on a cluster in the order they finish).

    Returns
    -------
    list
        ``fn(task)`` for every task, in the order of ``tasks``.

    Raises
    ------
    Exception
        What a task raised, with a note (``add_note``) saying which task it was; the tasks not yet
        finished are cancelled.
    ValueError
        ``jobs`` is not a positive integer, or ``scheduler`` is not a scheduler address.
    ImportError
        ``scheduler`` given, Dask not installed.
    ConnectionError
        No scheduler answered at ``scheduler``.
    """
    n_jobs = _check_jobs(jobs)
    report = progress or (lambda _done: None)
    items = list(tasks)
    if scheduler is not None:
        address = check_scheduler_address(scheduler)
        return _on_cluster(fn, items, address, report) if items else []
    if n_jobs == 1 or len(items) <= 1:
        out: list[R] = []
        for i, item in enumerate(items):
            out.append(_call(fn, i, len(items), item))
            report(len(out))
        return out
    from joblib import Parallel, delayed

    results: list[R] = []
    runner = Parallel(n_jobs=min(n_jobs, len(items)), return_as="generator")
    for value in runner(delayed(_call)(fn, i, len(items), item) for i, item in enumerate(items)):
        results.append(value)  # ordered as submitted
        report(len(results))
    return results

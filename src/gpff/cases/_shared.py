"""What the case studies share: strict JSON of plain results, terminal status lines, argument types.

Only the standard library is imported at module level (the command modules import this before
parsing their arguments); NumPy is imported inside :func:`jsonable`, which meets NumPy values only
when the numerical stack is loaded anyway.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["connect_scheduler", "jsonable", "positive_int", "say", "scheduler_address", "write_json"]


def jsonable(value: Any) -> Any:
    """Arrays → lists, NumPy scalars → Python, NaN → None (strict JSON), recursively."""
    import numpy as np

    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if math.isfinite(x) else None
    return value


def write_json(data: Any, path: Path) -> None:
    """Write strict JSON (NaN is rejected) via a temporary file, so a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, allow_nan=False, indent=1)
    os.replace(tmp, path)


def say(text: str) -> None:
    """A status line on a terminal (stderr); nothing otherwise."""
    if sys.stderr.isatty():
        print(text, file=sys.stderr, flush=True)


def positive_int(text: str) -> int:
    """``argparse`` type: a positive integer (``--jobs``)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def scheduler_address(text: str) -> str:
    """``argparse`` type: a Dask scheduler address (``--scheduler``, :func:`gpff.parallel.check_scheduler_address`)."""
    from gpff.parallel import check_scheduler_address

    try:
        return check_scheduler_address(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def connect_scheduler(address: str | None) -> str | None:
    """Check ``--scheduler`` before a study starts (Dask installed, the scheduler answering); None passes.

    A study whose sweep comes after minutes of learning fails at once instead. Raises ValueError when
    Dask is missing and ConnectionError when no scheduler answers (the command line's exit status 2).
    """
    if address is None:
        return None
    from gpff.parallel import check_scheduler

    try:
        return check_scheduler(address)
    except ImportError as exc:
        raise ValueError(str(exc)) from None


def where_run(timings: dict[str, Any]) -> str:
    """Where a study's sweeps ran, for its report: ``"2 job(s)"`` or ``"on the Dask cluster at tcp://…"``."""
    scheduler = timings.get("scheduler", "local")
    jobs = f"{timings['jobs']} job(s)"
    return jobs if scheduler in (None, "local") else f"{jobs}, evaluation on the Dask cluster at {scheduler}"

"""Tasks of tests/test_parallel_dask.py, sent to Dask workers by value (the workers cannot import the tests).

Kept apart from the test module, and importing NumPy only, because a function sent by value brings
the imports of its module along: the test module's would make every worker import gpff's command line.
"""

from __future__ import annotations

import sys
import time

import cloudpickle
import numpy as np

cloudpickle.register_pickle_by_value(sys.modules[__name__])

#: Seconds one task of the worker-loss sweep takes: long enough to kill a worker while it runs one.
SLOW_TASK_S = 0.5


def seeded_draw(seed: int) -> np.ndarray:
    """A task whose result depends on its seed alone: 5 standard normal draws."""
    return np.random.default_rng(seed).standard_normal(5)


def slow_draw(seed: int) -> np.ndarray:
    """3 standard normal draws of ``seed``, after :data:`SLOW_TASK_S` of waiting."""
    time.sleep(SLOW_TASK_S)
    return np.random.default_rng(seed).standard_normal(3)


def fails_on_two(value: int) -> int:
    """``value``, except that 2 raises ValueError."""
    if value == 2:
        raise ValueError("two is refused")
    return value

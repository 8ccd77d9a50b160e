"""Boundary checks shared by the public functions (clear messages naming the argument)."""

from __future__ import annotations

import math
from typing import SupportsFloat, SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Largest |estimate| a parameter model takes, in the parameter's unit. The fit squares the
#: estimates (data scale v = mean(y²)), widens v by up to 10² for the signal-variance bounds and
#: sums over the data: (1e100)² · 10² · 10⁵ data = 1e207, a hundred decades below the float64
#: overflow at 1.8e308, while 1e155 squared already overflows. (Here, not in gpff.gp, so that a
#: command that checks estimates without fitting imports no GP code.)
MAX_ABS_ESTIMATE = 1e100


def positive_scalar(value: object, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and positive.

    Raises
    ------
    ValueError
        If the value is not a real number, is NaN/inf, or is not positive
        (non-negative when ``allow_zero``).
    """
    if isinstance(value, (bool, np.bool_, str, bytes)):  # float() would take True or "1e-3"
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not isinstance(value, (SupportsFloat, SupportsIndex)):  # what float() takes besides text
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if allow_zero:
        if x < 0.0:
            raise ValueError(f"{name} must be >= 0, got {x}")
    elif x <= 0.0:
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


def finite_array(value: ArrayLike, name: str, *, ndim: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array after checking it is finite.

    Parameters
    ----------
    value
        Array-like input.
    name
        Argument name used in error messages.
    ndim
        Allowed numbers of dimensions (``None`` accepts any).
    """
    if np.iscomplexobj(value):
        raise ValueError(f"{name} must be real, got complex values; pass its real part if that is meant")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array") from None
    if ndim is not None and arr.ndim not in ndim:
        raise ValueError(f"{name} must have {' or '.join(map(str, ndim))} dimensions, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValueError(f"{name} contains {bad} NaN or infinite value(s); remove or repair them")
    return arr

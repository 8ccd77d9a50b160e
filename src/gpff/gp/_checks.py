"""Input checks of the parameter models (ValueErrors that name the argument and say how to fix it)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any, Literal, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.validation import MAX_ABS_ESTIMATE, finite_array

MeanSpec: TypeAlias = Literal["zero", "constant"] | float
NoiseBounds: TypeAlias = Literal["auto", "fixed"] | tuple[float, float]


def _check_range(value: object, name: str) -> tuple[float, float]:
    if not isinstance(value, Iterable):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}")
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise ValueError(f"{name} must satisfy 0 < low < high (finite), got ({lo}, {hi})")
    return lo, hi


def _as_positions(value: ArrayLike, name: str, d: int | None = None) -> NDArray[np.float64]:
    X = finite_array(value, name, ndim=(1, 2))
    if X.ndim == 1:
        X = X[:, None]
    if X.shape[0] == 0:
        raise ValueError(f"{name} is empty; give at least one position")
    if d is not None and X.shape[1] != d:
        raise ValueError(f"{name} must have {d} column(s) (the model's input dimension), got shape {X.shape}")
    return X


def _as_estimates(value: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    Y = finite_array(value, name, ndim=(1, 2))
    if Y.ndim == 1:
        Y = Y[:, None]
    if Y.shape[0] != n:
        raise ValueError(
            f"{name} has {Y.shape[0]} row(s) but positions has {n}; give one row of estimates per position"
        )
    if Y.shape[1] == 0:
        raise ValueError(f"{name} has no columns; give at least one parameter")
    too_big = np.abs(Y) > MAX_ABS_ESTIMATE
    if too_big.any():
        row, col = (int(i) for i in np.argwhere(too_big)[0])
        raise ValueError(
            f"{name}: row {row + 1}, parameter {col + 1} is {Y[row, col]:.4g}, beyond the "
            f"{MAX_ABS_ESTIMATE:g} a Gaussian process can hold (its square, summed over the data, "
            "must stay finite); remove or rescale that estimate"
        )
    return Y


def _is_single_range(value: object) -> bool:
    return (
        isinstance(value, (tuple, list, np.ndarray))
        and len(value) == 2
        and all(isinstance(v, numbers.Real) for v in value)
    )


def _per_parameter(spec: Any, n: int | None, name: str, single: bool) -> list[Any] | Any:
    """Broadcast a single spec to ``n`` parameters, or check a per-parameter list has length ``n``."""
    if single:
        return spec if n is None else [spec] * n
    items = list(spec)
    if n is not None and len(items) != n:
        raise ValueError(f"{name} has {len(items)} entries but the estimates have {n} parameter column(s)")
    return items


def _check_mean(spec: object, name: str) -> MeanSpec:
    if isinstance(spec, str):
        if spec == "zero":
            return "zero"
        if spec == "constant":
            return "constant"
        raise ValueError(f"{name} must be 'zero', 'constant' or a finite number, got {spec!r}")
    if isinstance(spec, numbers.Real) and math.isfinite(float(spec)):
        return float(spec)
    raise ValueError(f"{name} must be 'zero', 'constant' or a finite number, got {spec!r}")

"""The rows of a campaign store: its records, and the decoding of stored values that refuses a damaged row.

Every value read back from the store is checked as it is decoded (positions are
JSON lists of finite numbers, m; arrays are checksummed blobs of
:mod:`gpff.campaign.blobs`); a value that is not what its column holds is a
:class:`StoreError` naming the table and row, and pointing to
``gpff campaign check``. :mod:`gpff.campaign.store` re-exports every name here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.blobs import CorruptBlobError, decode_array

__all__ = ["StoreError", "TrialRecord", "DecisionRecord", "EstimateRecord", "RequestRecord"]


class StoreError(ValueError):
    """The store is missing, corrupted, or was written by a newer schema."""


@dataclass(frozen=True)
class TrialRecord:
    """One recorded trial (arrays decoded)."""

    step: int
    trial: int
    position: NDArray[np.float64]
    theta_before: NDArray[np.float64]
    theta_after: NDArray[np.float64]
    feedforward: NDArray[np.float64]
    error: NDArray[np.float64]
    error_2norm: float
    error_peak: float
    source: str


@dataclass(frozen=True)
class DecisionRecord:
    """One design decision: the position chosen for a step."""

    step: int
    position: NDArray[np.float64]
    candidate_index: int | None
    strategy: str
    deltas: NDArray[np.float64] | None
    gain: float | None
    hyperparameters: dict[str, Any]


@dataclass(frozen=True)
class EstimateRecord:
    """A parameter estimate used as GP training data."""

    step: int | None
    position: NDArray[np.float64]
    theta: NDArray[np.float64]
    source: str


@dataclass(frozen=True)
class RequestRecord:
    """A trial request written for a real machine."""

    request_id: str
    step: int
    trial: int
    path: str
    status: str


def _pos(text: Any) -> NDArray[np.float64]:
    """A stored position (JSON list of finite numbers, m); ValueError if it is anything else."""
    if not isinstance(text, str):
        raise ValueError(f"a position is stored as {type(text).__name__}, not as JSON text")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"a position is not valid JSON ({exc})") from None
    if not isinstance(value, list) or not value or not all(isinstance(x, (int, float)) for x in value):
        raise ValueError(f"a position is {text[:40]!r}, not a JSON list of numbers")
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"a position is not finite: {text[:40]!r}")
    return arr


def _json_object(text: Any) -> dict[str, Any]:
    if not isinstance(text, str):
        raise ValueError(f"hyperparameters are stored as {type(text).__name__}, not as JSON text")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"hyperparameters are not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise ValueError("hyperparameters are not a JSON object")
    return value


def _pos_json(position: ArrayLike) -> str:
    return json.dumps([float(x) for x in np.atleast_1d(np.asarray(position, dtype=float))])


class _RowReader:
    """Decoding of stored values, each checked; a damaged one is a StoreError (mixed into the Store)."""

    path: Path

    def _damaged(self, where: str, problem: str) -> StoreError:
        return StoreError(
            f"{self.path} is damaged: {where}: {problem}; see 'gpff campaign check {self.path.parent}', "
            "and restore the store from a backup"
        )

    def _damaged_if(self, read: Any, value: Any, where: str) -> Any:
        try:
            return read(value)
        except ValueError as exc:
            raise self._damaged(where, str(exc)) from None

    def _position(self, text: Any, where: str) -> NDArray[np.float64]:
        return self._damaged_if(_pos, text, where)

    def _int(self, value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self._damaged(where, f"an integer column holds {type(value).__name__} {value!r:.40}")
        return value

    def _real(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self._damaged(where, f"a number column holds {type(value).__name__} {value!r:.40}")
        return float(value)

    def _array(
        self, blob: Any, table: str, where: str | None = None, ndim: int | tuple[int, ...] | None = None
    ) -> NDArray[np.float64]:
        where = where or f"table {table}"
        if not isinstance(blob, bytes):
            raise self._damaged(where, f"an array column holds {type(blob).__name__}, not an array blob")
        try:
            arr = decode_array(blob)
        except CorruptBlobError as exc:
            raise self._damaged(where, f"an array failed its check ({exc})") from None
        if ndim is not None and arr.ndim not in ((ndim,) if isinstance(ndim, int) else ndim):
            dims = ndim if isinstance(ndim, int) else " or ".join(map(str, ndim))
            raise self._damaged(where, f"an array has shape {arr.shape}, not {dims}-D")
        return arr

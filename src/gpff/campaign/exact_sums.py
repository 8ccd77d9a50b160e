"""Exact per-position sums of estimates: what table ``position_statistics`` keeps (store schema 5).

Every float64 is an integer multiple of 2⁻¹⁰⁷⁴, so an estimate θ is exactly the integer v = θ·2¹⁰⁷⁴ and
θ² the integer v² in units of 2⁻²¹⁴⁸. Python integers add these without rounding: per distinct position
the store keeps the count n, S = Σv and Q = Σv² of each parameter, exactly. The floats a fit reads
follow, each rounded once (correctly: Python's integer division rounds to nearest):

    Σθ = S·2⁻¹⁰⁷⁴,    Σ(θ − mean)² = (n·Q − S²) / (n·2²¹⁴⁸)   (≥ 0, with no cancellation error).

Sums that are exact do not depend on the order of the rows, so an estimate withdrawn is subtracted (its
position's statistics are not recomputed from every estimate at it), ``gpff campaign check`` recomputes
them from the rows in any order and compares bit for bit, and a fit depends on which estimates are
data, not on the order in which they came. The extremes of θ are kept too: an append takes the
minimum and maximum; a withdrawal that takes away a value equal to an extreme has that extreme found
again from the position's remaining estimates (the caller's job: :class:`Accumulator` names them).

Why by hand: ``math.fsum`` rounds each sum, ``fractions.Fraction`` is about 30 times slower per row
and NumPy has no exact summation; integer sums of the scaled values are exact and quick.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.blobs import encode_array

__all__ = ["Accumulator", "accumulate", "decode_exact", "encode_exact", "exact_integers", "position_key"]

#: log2 of the unit of S: every float64 is an integer multiple of 2**-1074 (the smallest subnormal).
_SHIFT = 1074
#: Largest number of hex digits of a stored S or Q: |θ| ≤ 1e100 (gpff.gp.MAX_ABS_ESTIMATE) is < 2^333,
#: so v < 2^1407 and Q < 2^2814 · 2^63 (counts of int64); 1,000 digits (4,000 bits) hold either.
_MAX_HEX_DIGITS = 1000
_HEX = re.compile(rf"-?[0-9a-f]{{1,{_MAX_HEX_DIGITS}}}")


def position_key(position: ArrayLike) -> bytes:
    """The bytes naming a distinct position (d float64, little-endian; -0.0 as 0.0, as ``numpy.unique`` merges them)."""
    return (np.asarray(position, dtype="<f8").ravel() + 0.0).astype("<f8").tobytes()


def exact_integers(values: ArrayLike) -> list[int]:
    """Each finite float64 of ``values`` (flattened) as the integer v = value·2¹⁰⁷⁴, exactly."""
    x = np.asarray(values, dtype=float).ravel()
    mantissa, exponent = np.frexp(x)  # x = m·2^e with 0.5 ≤ |m| < 1 (or 0)
    m = (mantissa * 2.0**53).astype(np.int64).tolist()  # exact: 53 bits
    shift = (exponent.astype(np.int64) + (_SHIFT - 53)).tolist()
    # a subnormal has a negative shift, and at least that many trailing zero bits: >> is exact
    return [a << s if s >= 0 else a >> -s for a, s in zip(m, shift)]


@dataclass
class _Position:
    count: int
    s: list[int]
    q: list[int]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]

    def floats(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Σθ and Σ(θ − mean)², each correctly rounded from the exact sums."""
        n = self.count
        sums = np.array([s / (1 << _SHIFT) for s in self.s])
        m2 = np.array([(n * q - s * s) / (n << (2 * _SHIFT)) for s, q in zip(self.s, self.q)])
        return sums, m2


def encode_exact(s: Sequence[int], q: Sequence[int]) -> str:
    """The exact sums as stored: JSON ``{"s": [hex, ...], "q": [hex, ...]}``."""
    return json.dumps({"s": [format(v, "x") for v in s], "q": [format(v, "x") for v in q]})


def decode_exact(text: Any, k: int) -> tuple[list[int], list[int]]:
    """Parse :func:`encode_exact` text for k parameters; ValueError naming what is wrong."""
    if not isinstance(text, str) or len(text) > 4 * k * (_MAX_HEX_DIGITS + 4) + 32:
        raise ValueError("the exact sums are not text of the expected size")
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        raise ValueError("the exact sums are not valid JSON") from None
    if not isinstance(value, dict) or set(value) != {"s", "q"}:
        raise ValueError("the exact sums are not an object of 's' and 'q'")
    out = []
    for name in ("s", "q"):
        items = value[name]
        if (
            not isinstance(items, list)
            or len(items) != k
            or not all(isinstance(t, str) and _HEX.fullmatch(t) for t in items)
        ):
            raise ValueError(f"the exact sums '{name}' are not {k} hexadecimal integers")
        out.append([int(t, 16) for t in items])
    if any(q < 0 for q in out[1]):
        raise ValueError("an exact sum of squares is negative")
    return out[0], out[1]


@dataclass
class Accumulator:
    """Exact statistics of a set of positions, changed by rows added or taken away (in any order)."""

    k: int
    positions: dict[bytes, _Position] = field(default_factory=dict)

    def seed(self, key: bytes, count: int, s: list[int], q: list[int], lo: NDArray, hi: NDArray) -> None:
        """Start a position from stored statistics."""
        self.positions[key] = _Position(
            int(count), list(s), list(q), np.array(lo, dtype=float), np.array(hi, dtype=float)
        )

    def _grouped(self, keys: Sequence[bytes], thetas: ArrayLike) -> dict[bytes, tuple[NDArray, list[int]]]:
        y = np.asarray(thetas, dtype=float).reshape(len(keys), self.k)
        v = exact_integers(y)
        rows: dict[bytes, list[int]] = {}
        for i, key in enumerate(keys):
            rows.setdefault(key, []).append(i)
        return {key: (y[idx], [v[i * self.k + j] for i in idx for j in range(self.k)]) for key, idx in rows.items()}

    def _totals(self, values: list[int]) -> tuple[list[int], list[int]]:
        s = [sum(values[j :: self.k]) for j in range(self.k)]
        q = [sum(x * x for x in values[j :: self.k]) for j in range(self.k)]
        return s, q

    def add(self, keys: Sequence[bytes], thetas: ArrayLike) -> None:
        """Add rows θ (n, k) at the positions ``keys`` (n)."""
        for key, (y, values) in self._grouped(keys, thetas).items():
            s, q = self._totals(values)
            p = self.positions.get(key)
            if p is None:
                self.positions[key] = _Position(y.shape[0], s, q, y.min(axis=0), y.max(axis=0))
                continue
            p.count += y.shape[0]
            p.s = [a + b for a, b in zip(p.s, s)]
            p.q = [a + b for a, b in zip(p.q, q)]
            p.lo, p.hi = np.minimum(p.lo, y.min(axis=0)), np.maximum(p.hi, y.max(axis=0))

    def subtract(self, keys: Sequence[bytes], thetas: ArrayLike) -> set[bytes]:
        """Take rows θ (n, k) at ``keys`` away; returns the positions, still holding estimates, whose
        extremes must be found again (a value taken away equalled one). A position left with no
        estimate is dropped. ValueError if more is taken away than a position holds."""
        again = set()
        for key, (y, values) in self._grouped(keys, thetas).items():
            p = self.positions.get(key)
            if p is None or p.count < y.shape[0]:
                raise ValueError("more estimates taken away than the statistics of their position hold")
            s, q = self._totals(values)
            p.count -= y.shape[0]
            p.s = [a - b for a, b in zip(p.s, s)]
            p.q = [a - b for a, b in zip(p.q, q)]
            if p.count == 0:
                del self.positions[key]
            elif np.any(y == p.lo) or np.any(y == p.hi):
                again.add(key)
        return again

    def set_extremes(self, key: bytes, thetas: ArrayLike) -> None:
        """The extremes of ``key`` from all its remaining estimates θ (m, k)."""
        y = np.asarray(thetas, dtype=float).reshape(-1, self.k)
        self.positions[key].lo, self.positions[key].hi = y.min(axis=0), y.max(axis=0)

    def table(self) -> dict[bytes, tuple[Any, ...]]:
        """Per position: (count, Σθ, Σ(θ − mean)², min, max, exact sums text), as table position_statistics keeps them."""
        out = {}
        for key, p in self.positions.items():
            sums, m2 = p.floats()
            out[key] = (p.count, sums, m2, p.lo, p.hi, encode_exact(p.s, p.q))
        return out

    def rows(self) -> list[tuple[Any, ...]]:
        """The table rows: (position, count, sums, sum_squares, minimum, maximum, exact)."""
        return [
            (key, count, *(encode_array(a) for a in (sums, m2, lo, hi)), exact)
            for key, (count, sums, m2, lo, hi, exact) in self.table().items()
        ]


def accumulate(positions: ArrayLike, thetas: ArrayLike) -> dict[bytes, tuple[Any, ...]]:
    """Statistics of rows, as the store keeps them: position key → (count, Σθ, Σ(θ−mean)², min, max, exact sums text)."""
    y = np.asarray(thetas, dtype=float)
    y = y.reshape(y.shape[0], -1)
    x = np.asarray(positions, dtype=float).reshape(y.shape[0], -1)
    acc = Accumulator(y.shape[1])
    acc.add([position_key(p) for p in x], y)
    return acc.table()

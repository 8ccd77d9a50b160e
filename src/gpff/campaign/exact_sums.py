"""Exact per-position sums of estimates: what table ``position_statistics`` keeps (store schema 5).

Every float64 is an integer multiple of 2⁻¹⁰⁷⁴, so an estimate θ is exactly the integer v = θ·2¹⁰⁷⁴ and
θ² the integer v² in units of 2⁻²¹⁴⁸. Python integers add these without rounding: per distinct position
the store keeps the count n, S = Σv and Q = Σv² of each parameter, exactly. The floats a fit reads
follow, each rounded once (correctly: Python's integer division rounds to nearest):

    Σθ = S·2⁻¹⁰⁷⁴,    Σ(θ − mean)² = (n·Q − S²) / (n·2²¹⁴⁸)   (≥ 0, with no cancellation error).

Sums that are exact do not depend on the order of the rows, so an estimate withdrawn is subtracted (its
position's statistics are not recomputed from every estimate at it), ``gpff campaign check`` recomputes
them from the rows in any order and compares bit for bit, and a fit depends on which estimates are
data, not on the order in which they came. The extremes of θ are kept too, as the
:data:`EXTREMES_KEPT` smallest and largest θ of each parameter with their estimate row ids: a
withdrawal removes its rows from them, and only a position whose every kept extreme at one end was
taken away has them found again from its remaining estimates (the caller's job: :class:`Accumulator`
names those positions).

Why by hand: ``math.fsum`` rounds each sum, ``fractions.Fraction`` is about 30 times slower per row
and NumPy has no exact summation; integer sums of the scaled values are exact and quick.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.blobs import encode_array

__all__ = [
    "Accumulator",
    "accumulate",
    "decode_exact",
    "derived_floats",
    "encode_exact",
    "exact_integers",
    "position_key",
]

#: log2 of the unit of S: every float64 is an integer multiple of 2**-1074 (the smallest subnormal).
_SHIFT = 1074
#: Largest number of hex digits of a stored S or Q, for any finite float64 (|θ| < 2^1024, so v < 2^2098)
#: and any count below 2^63: S < 2^2161 and Q < 2^4259, 1,065 hex digits; 1,100 hold either.
_MAX_HEX_DIGITS = 1100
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


#: Rows kept per position and parameter at each end (the smallest and the largest θ, with their row ids),
#: so that a withdrawal of a few extremes finds the next ones without reading the position's estimates.
EXTREMES_KEPT = 8

#: One kept extreme: (θ, estimate row id).
Extreme = tuple[float, int]


def _smallest(items: list[Extreme]) -> list[Extreme]:
    return sorted(items)[:EXTREMES_KEPT]  # by θ, ties by id


def _largest(items: list[Extreme]) -> list[Extreme]:
    return sorted(items, key=lambda e: (-e[0], e[1]))[:EXTREMES_KEPT]  # by -θ, ties by id


def _merged(
    old: list[Extreme],
    new: list[Extreme],
    rows: int,
    pick: Callable[[list[Extreme]], list[Extreme]],
    order: Callable[[Extreme], tuple[float, int]],
) -> list[Extreme]:
    """Kept extremes ``old`` (a prefix of the sorted rows of the position, which holds ``rows``) merged with
    the new rows' ``new``: still a prefix. When ``old`` lacks rows (withdrawals shortened it), rows beyond
    its last may exist unseen, so no new row beyond it is kept."""
    merged = pick(old + new)
    if len(old) < rows:
        horizon = order(old[-1])
        merged = [e for e in merged if order(e) <= horizon]
    return merged


@dataclass
class _Position:
    count: int
    s: list[int]
    q: list[int]
    low: list[list[Extreme]]  # per parameter: up to EXTREMES_KEPT smallest
    high: list[list[Extreme]]  # per parameter: up to EXTREMES_KEPT largest

    def floats(self) -> tuple[NDArray[np.float64], ...]:
        """Σθ and Σ(θ − mean)², each correctly rounded from the exact sums, and the minimum and maximum."""
        n = self.count
        sums = np.array([s / (1 << _SHIFT) for s in self.s])
        m2 = np.array([(n * q - s * s) / (n << (2 * _SHIFT)) for s, q in zip(self.s, self.q)])
        lo = np.array([low[0][0] for low in self.low])
        hi = np.array([high[0][0] for high in self.high])
        return sums, m2, lo, hi


def encode_exact(p: _Position) -> str:
    """The exact sums and kept extremes as stored: JSON ``{"s": [hex], "q": [hex], "lo": [[[θ, id]]], "hi": …}``."""
    return json.dumps(
        {
            "s": [format(v, "x") for v in p.s],
            "q": [format(v, "x") for v in p.q],
            "lo": [[list(e) for e in low] for low in p.low],
            "hi": [[list(e) for e in high] for high in p.high],
        }
    )


def _extremes(value: Any, k: int, name: str) -> list[list[Extreme]]:
    ok = isinstance(value, list) and len(value) == k
    out: list[list[Extreme]] = []
    for items in value if ok else []:
        if not isinstance(items, list) or not 1 <= len(items) <= EXTREMES_KEPT:
            ok = False
            break
        row = []
        for e in items:
            good = isinstance(e, list) and len(e) == 2 and isinstance(e[0], float) and math.isfinite(e[0])
            if not (good and type(e[1]) is int and e[1] >= 1):
                ok = False
                break
            row.append((float(e[0]), int(e[1])))
        out.append(row)
    if not ok or len(out) != k:
        raise ValueError(f"the kept extremes '{name}' are not {k} lists of 1 to {EXTREMES_KEPT} [θ, id] pairs")
    return out


def decode_exact(text: Any, k: int) -> tuple[list[int], list[int], list[list[Extreme]], list[list[Extreme]]]:
    """Parse :func:`encode_exact` text for k parameters: S, Q, kept smallest, kept largest; ValueError naming
    what is wrong."""
    if not isinstance(text, str) or len(text) > k * (2 * _MAX_HEX_DIGITS + 100 * EXTREMES_KEPT + 16) + 64:
        raise ValueError("the exact sums are not text of the expected size")
    try:
        value = json.loads(text)
    except (ValueError, RecursionError):  # JSONDecodeError, an over-long integer literal, nesting too deep
        raise ValueError("the exact sums are not valid JSON of their layout") from None
    if not isinstance(value, dict) or set(value) != {"s", "q", "lo", "hi"}:
        raise ValueError("the exact sums are not an object of 's', 'q', 'lo' and 'hi'")
    sums = []
    for name in ("s", "q"):
        items = value[name]
        if (
            not isinstance(items, list)
            or len(items) != k
            or not all(isinstance(t, str) and _HEX.fullmatch(t) for t in items)
        ):
            raise ValueError(f"the exact sums '{name}' are not {k} hexadecimal integers")
        sums.append([int(t, 16) for t in items])
    if any(q < 0 for q in sums[1]):
        raise ValueError("an exact sum of squares is negative")
    return sums[0], sums[1], _extremes(value["lo"], k, "lo"), _extremes(value["hi"], k, "hi")


def derived_floats(
    count: int, exact: tuple[list[int], list[int], list[list[Extreme]], list[list[Extreme]]]
) -> tuple[NDArray[np.float64], ...]:
    """Σθ, Σ(θ − mean)², minimum and maximum as the store derives them from a position's exact statistics
    (:func:`decode_exact`'s value); ValueError if they cannot be those of ``count`` estimates."""
    s, q, low, high = exact
    if count < 1 or any(count * qj < sj * sj for sj, qj in zip(s, q)):
        raise ValueError(f"the exact sums are not those of {count} estimate(s) (n·Σθ² < (Σθ)²)")
    return _Position(count, s, q, low, high).floats()


@dataclass
class Accumulator:
    """Exact statistics of a set of positions, changed by rows added or taken away (in any order)."""

    k: int
    positions: dict[bytes, _Position] = field(default_factory=dict)

    def seed(
        self, key: bytes, count: int, exact: tuple[list[int], list[int], list[list[Extreme]], list[list[Extreme]]]
    ) -> None:
        """Start a position from stored statistics (count and :func:`decode_exact`'s value)."""
        s, q, low, high = exact
        self.positions[key] = _Position(int(count), list(s), list(q), [list(x) for x in low], [list(x) for x in high])

    def _grouped(
        self, keys: Sequence[bytes], thetas: ArrayLike, ids: Sequence[int]
    ) -> dict[bytes, tuple[NDArray, list[int], list[int]]]:
        y = np.asarray(thetas, dtype=float).reshape(len(keys), self.k)
        v = exact_integers(y)
        rows: dict[bytes, list[int]] = {}
        for i, key in enumerate(keys):
            rows.setdefault(key, []).append(i)
        return {
            key: (y[idx], [v[i * self.k + j] for i in idx for j in range(self.k)], [int(ids[i]) for i in idx])
            for key, idx in rows.items()
        }

    def _totals(self, values: list[int]) -> tuple[list[int], list[int]]:
        s = [sum(values[j :: self.k]) for j in range(self.k)]
        q = [sum(x * x for x in values[j :: self.k]) for j in range(self.k)]
        return s, q

    @staticmethod
    def _candidates(y: NDArray, ids: list[int], j: int) -> tuple[list[Extreme], list[Extreme]]:
        """The EXTREMES_KEPT smallest and largest of column j of rows y, with their row ids."""
        items = list(zip(y[:, j].tolist(), ids))
        return _smallest(items), _largest(items)

    def add(self, keys: Sequence[bytes], thetas: ArrayLike, ids: Sequence[int]) -> None:
        """Add rows θ (n, k) with estimate row ids (n) at the positions ``keys`` (n)."""
        for key, (y, values, rid) in self._grouped(keys, thetas, ids).items():
            s, q = self._totals(values)
            ends = [self._candidates(y, rid, j) for j in range(self.k)]
            p = self.positions.get(key)
            if p is None:
                self.positions[key] = _Position(y.shape[0], s, q, [e[0] for e in ends], [e[1] for e in ends])
                continue
            complete = p.count  # a kept list this long holds every row at the position
            p.count += y.shape[0]
            p.s = [a + b for a, b in zip(p.s, s)]
            p.q = [a + b for a, b in zip(p.q, q)]
            p.low = [_merged(old, new[0], complete, _smallest, lambda e: e) for old, new in zip(p.low, ends)]
            p.high = [
                _merged(old, new[1], complete, _largest, lambda e: (-e[0], e[1])) for old, new in zip(p.high, ends)
            ]

    def subtract(self, keys: Sequence[bytes], thetas: ArrayLike, ids: Sequence[int]) -> set[bytes]:
        """Take rows θ (n, k) with row ids (n) at ``keys`` away; returns the positions, still holding
        estimates, whose every kept extreme at one end was taken away: they must be found again from
        the position's estimates (:meth:`set_extremes`). A position left with no estimate is dropped.
        ValueError if more is taken away than a position holds."""
        again = set()
        for key, (y, values, rid) in self._grouped(keys, thetas, ids).items():
            p = self.positions.get(key)
            if p is None or p.count < y.shape[0]:
                raise ValueError("more estimates taken away than the statistics of their position hold")
            s, q = self._totals(values)
            p.count -= y.shape[0]
            p.s = [a - b for a, b in zip(p.s, s)]
            p.q = [a - b for a, b in zip(p.q, q)]
            gone = set(rid)
            p.low = [[e for e in low if e[1] not in gone] for low in p.low]
            p.high = [[e for e in high if e[1] not in gone] for high in p.high]
            if p.count == 0:
                del self.positions[key]
            elif not all(p.low) or not all(p.high):
                again.add(key)
        return again

    def set_extremes(self, key: bytes, thetas: ArrayLike, ids: Sequence[int]) -> None:
        """The kept extremes of ``key`` from all its remaining estimates θ (m, k) and their row ids (m)."""
        y = np.asarray(thetas, dtype=float).reshape(-1, self.k)
        ends = [self._candidates(y, [int(i) for i in ids], j) for j in range(self.k)]
        self.positions[key].low, self.positions[key].high = [e[0] for e in ends], [e[1] for e in ends]

    def table(self) -> dict[bytes, tuple[Any, ...]]:
        """Per position: (count, Σθ, Σ(θ − mean)², min, max, exact sums text), as table position_statistics keeps them."""
        return {key: (p.count, *p.floats(), encode_exact(p)) for key, p in self.positions.items()}

    def rows(self) -> list[tuple[Any, ...]]:
        """The table rows: (position, count, sums, sum_squares, minimum, maximum, exact)."""
        return [
            (key, count, *(encode_array(a) for a in (sums, m2, lo, hi)), exact)
            for key, (count, sums, m2, lo, hi, exact) in self.table().items()
        ]


def accumulate(positions: ArrayLike, thetas: ArrayLike, ids: Sequence[int]) -> dict[bytes, tuple[Any, ...]]:
    """Statistics of rows with their row ids, as the store keeps them: position key → (count, Σθ,
    Σ(θ−mean)², min, max, exact sums text)."""
    y = np.asarray(thetas, dtype=float)
    y = y.reshape(y.shape[0], -1)
    x = np.asarray(positions, dtype=float).reshape(y.shape[0], -1)
    acc = Accumulator(y.shape[1])
    acc.add([position_key(p) for p in x], y, ids)
    return acc.table()

"""Row keys and per-position statistics of a campaign store (schema 4): what an append looks up, what a fit reads.

Two things make a store of 10⁶ estimates as quick to extend and to fit as one of a hundred:

- every estimate row carries ``row_key``, the first 8 bytes of the SHA-256 of its position and θ as
  float64 (a signed integer, indexed): the repeated-row check of ``gpff campaign append`` looks up the
  new file's keys and decodes only the stored rows that match (a match is confirmed bit for bit);
- table ``position_statistics`` holds, per distinct position (bit-equal float64, -0.0 counted as 0.0),
  the number of estimates, Σθ, the within-position sum of squares Σ(θ − mean)² and the extremes of θ,
  over the estimates that are GP data (withdrawn ones left out). It is updated in the transaction of
  every append and withdrawal, row by row in the order of the estimate ids (Σθ by plain addition,
  the sum of squares by Welford's update), so it is a function of the rows alone: ``gpff campaign
  check`` recomputes it and compares bit for bit. These are the sufficient statistics of the GPs'
  repeated-measurement likelihood (docs/method.md, 'GP interpolation'); a fit reads n_u rows, not N.

A store of an earlier schema has neither; it is read as it is and upgraded (keys computed, table
filled from its rows) in the transaction of its first append or unappend. Mixed into
:class:`gpff.campaign.store.Store`.
"""

from __future__ import annotations

import hashlib
import sqlite3
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.blobs import encode_array

__all__ = ["PositionStatistics", "accumulate", "position_key", "row_key", "row_keys"]

#: Keys per ``IN (...)`` query (below SQLite's smallest limit on bound parameters, 999).
_CHUNK = 900


def row_key(position: ArrayLike, theta: ArrayLike) -> int:
    """The key of an estimate row: the first 8 bytes of SHA-256(position ‖ θ as float64), a signed int64.

    Equal rows (bit for bit) have equal keys; a key match is a candidate, confirmed on the decoded row.
    """
    raw = np.concatenate([np.asarray(position, dtype="<f8").ravel(), np.asarray(theta, dtype="<f8").ravel()])
    return int.from_bytes(hashlib.sha256(raw.tobytes()).digest()[:8], "little", signed=True)


def row_keys(positions: ArrayLike, thetas: ArrayLike) -> list[int]:
    """:func:`row_key` of every row of positions (n, d) and θ (n, nθ), at once."""
    y = np.asarray(thetas, dtype="<f8")
    n = y.shape[0] if y.ndim else 0
    if n == 0:
        return []
    raw = np.ascontiguousarray(np.hstack([np.asarray(positions, dtype="<f8").reshape(n, -1), y.reshape(n, -1)]))
    width, data = raw.shape[1] * 8, memoryview(raw.tobytes())
    sha = hashlib.sha256
    return [
        int.from_bytes(sha(data[i : i + width]).digest()[:8], "little", signed=True) for i in range(0, n * width, width)
    ]


def position_key(position: ArrayLike) -> bytes:
    """The bytes naming a distinct position (d float64, little-endian; -0.0 as 0.0, as ``numpy.unique`` merges them)."""
    return (np.asarray(position, dtype="<f8").ravel() + 0.0).astype("<f8").tobytes()


@dataclass(frozen=True)
class PositionStatistics:
    """Per distinct position: the statistics of its estimates (GP data only).

    Attributes
    ----------
    positions : ndarray, shape (n_u, d)
        Distinct positions, m, sorted lexicographically (as ``numpy.unique`` sorts them).
    counts : ndarray of int, shape (n_u,)
        Estimates at each.
    sums : ndarray, shape (n_u, nθ)
        Σθ per position (parameter units).
    sum_squares : ndarray, shape (n_u, nθ)
        Σ(θ − mean)² per position (unit²).
    minimum, maximum : ndarray, shape (n_u, nθ)
        Extremes of θ per position.
    """

    positions: NDArray[np.float64]
    counts: NDArray[np.int64]
    sums: NDArray[np.float64]
    sum_squares: NDArray[np.float64]
    minimum: NDArray[np.float64]
    maximum: NDArray[np.float64]

    @property
    def n_total(self) -> int:
        """Number of estimates N."""
        return int(self.counts.sum())

    @property
    def means(self) -> NDArray[np.float64]:
        """Mean θ per position (n_u, nθ)."""
        return self.sums / self.counts[:, None]


class _Accumulator:
    """Running statistics of a set of positions (arrays indexed by slot), updated row by row."""

    def __init__(self, k: int) -> None:
        self.k = k
        self.slots: dict[bytes, int] = {}
        self.counts = np.zeros(0, dtype=np.int64)
        self.sums = np.zeros((0, k))
        self.m2 = np.zeros((0, k))
        self.lo = np.zeros((0, k))
        self.hi = np.zeros((0, k))

    def _grow(self, keys: Iterable[bytes]) -> None:
        new = [key for key in dict.fromkeys(keys) if key not in self.slots]
        if not new:
            return
        for key in new:
            self.slots[key] = len(self.slots)
        n = len(new)
        self.counts = np.concatenate([self.counts, np.zeros(n, dtype=np.int64)])
        self.sums = np.vstack([self.sums, np.zeros((n, self.k))])
        self.m2 = np.vstack([self.m2, np.zeros((n, self.k))])
        self.lo = np.vstack([self.lo, np.full((n, self.k), np.inf)])
        self.hi = np.vstack([self.hi, np.full((n, self.k), -np.inf)])

    def seed(self, key: bytes, count: int, sums: NDArray, m2: NDArray, lo: NDArray, hi: NDArray) -> None:
        """Start a position from stored statistics."""
        self._grow([key])
        s = self.slots[key]
        self.counts[s], self.sums[s], self.m2[s], self.lo[s], self.hi[s] = count, sums, m2, lo, hi

    def add(self, keys: Sequence[bytes], thetas: NDArray[np.float64]) -> None:
        """Add rows (in order) at positions ``keys``: the result equals adding them one at a time."""
        if not len(keys):
            return
        self._grow(keys)
        idx = np.array([self.slots[key] for key in keys], dtype=np.int64)
        y = np.asarray(thetas, dtype=float).reshape(len(keys), self.k)
        # rank of each row among the batch's rows at its position: rows of one rank are at distinct positions,
        # so each rank is one vectorised update, and ranks are applied in order (= row order per position)
        order = np.argsort(idx, kind="stable")
        sorted_idx = idx[order]
        starts = np.r_[0, np.flatnonzero(np.diff(sorted_idx)) + 1]
        group_start = np.repeat(starts, np.diff(np.r_[starts, idx.size]))
        rank = np.empty(idx.size, dtype=np.int64)
        rank[order] = np.arange(idx.size) - group_start
        by_rank = np.argsort(rank, kind="stable")
        bounds = np.r_[0, np.cumsum(np.bincount(rank))]
        for r in range(bounds.size - 1):
            rows = by_rank[bounds[r] : bounds[r + 1]]
            s, v = idx[rows], y[rows]
            n = self.counts[s].astype(float)[:, None]
            delta = v - self.sums[s] / np.maximum(n, 1.0)
            self.sums[s] = self.sums[s] + v
            self.counts[s] += 1
            self.m2[s] = self.m2[s] + delta * (v - self.sums[s] / (n + 1.0))
            self.lo[s] = np.minimum(self.lo[s], v)
            self.hi[s] = np.maximum(self.hi[s], v)

    def rows(self) -> list[tuple[Any, ...]]:
        """The table rows of positions that hold estimates."""
        return [
            (key, int(self.counts[s]), *(encode_array(a[s]) for a in (self.sums, self.m2, self.lo, self.hi)))
            for key, s in self.slots.items()
            if self.counts[s] > 0
        ]


def accumulate(positions: ArrayLike, thetas: ArrayLike) -> dict[bytes, tuple[int, NDArray, NDArray, NDArray, NDArray]]:
    """Statistics of rows (in order), as the store keeps them: position key → (count, Σθ, Σ(θ−mean)², min, max)."""
    y = np.asarray(thetas, dtype=float)
    y = y.reshape(y.shape[0], -1)
    x = np.asarray(positions, dtype=float).reshape(y.shape[0], -1)
    acc = _Accumulator(y.shape[1])
    acc.add([position_key(p) for p in x], y)
    return {key: (int(acc.counts[s]), acc.sums[s], acc.m2[s], acc.lo[s], acc.hi[s]) for key, s in acc.slots.items()}


class _Statistics:
    """Row keys and position statistics of a store (mixed into the Store, whose connection and reader it uses)."""

    if TYPE_CHECKING:  # pragma: no cover
        _db: sqlite3.Connection

        def _stored_version(self) -> int: ...

        def _position(self, text: Any, where: str) -> NDArray[np.float64]: ...

        def _array(self, blob: Any, table: str, where: str | None = None, ndim: Any = None) -> NDArray[np.float64]: ...

        def _int(self, value: Any, where: str) -> int: ...

        def _damaged(self, where: str, problem: str) -> Exception: ...

    def _has_statistics(self) -> bool:
        return self._stored_version() >= 4

    # -- writing (inside the caller's transaction) ---------------------------------------------------
    def _update_statistics(self, positions: Sequence[NDArray], thetas: Sequence[NDArray]) -> None:
        """Add estimate rows just inserted (in id order) to table position_statistics."""
        if not len(positions):
            return
        keys = [position_key(p) for p in positions]
        acc = _Accumulator(int(np.asarray(thetas[0]).size))
        for key, *stats in self._stored_statistics(dict.fromkeys(keys)):
            acc.seed(key, *stats)
        acc.add(keys, np.array([np.asarray(t, dtype=float).ravel() for t in thetas]))
        self._db.executemany("INSERT OR REPLACE INTO position_statistics VALUES (?, ?, ?, ?, ?, ?)", acc.rows())

    def _rebuild_statistics(self, only: set[bytes] | None = None) -> None:
        """Compute the statistics of the positions ``only`` (None: all) again from their estimates that are GP data."""
        texts: dict[str, bytes] = {}
        wanted: list[int] = []
        for i, p in self._db.execute(
            "SELECT id, position FROM estimates WHERE id NOT IN (SELECT estimate_id FROM withdrawn_estimates) "
            "ORDER BY id"
        ):
            if p not in texts:
                texts[p] = position_key(self._position(p, f"table estimates, id {i!r}"))
            if only is None or texts[p] in only:
                wanted.append(int(i))
        keys, thetas = [], []
        for chunk in _chunks(wanted):
            marks = ",".join("?" * len(chunk))
            for i, p, t in self._db.execute(
                f"SELECT id, position, theta FROM estimates WHERE id IN ({marks}) ORDER BY id", chunk
            ):
                keys.append(texts[p])
                thetas.append(self._array(t, "estimates", f"table estimates, id {i!r}", 1))
        if only is None:
            self._db.execute("DELETE FROM position_statistics")
        else:
            self._db.executemany("DELETE FROM position_statistics WHERE position = ?", [(k,) for k in only])
        if keys:
            acc = _Accumulator(thetas[0].size)
            acc.add(keys, np.array(thetas))
            self._db.executemany("INSERT INTO position_statistics VALUES (?, ?, ?, ?, ?, ?)", acc.rows())

    def _withdraw_statistics(self, ids: list[int]) -> None:
        """Estimates ``ids`` were withdrawn: compute the statistics of their positions again."""
        if not self._has_statistics():
            return
        affected: set[bytes] = set()
        for chunk in _chunks([int(i) for i in ids]):
            marks = ",".join("?" * len(chunk))
            for i, p in self._db.execute(f"SELECT id, position FROM estimates WHERE id IN ({marks})", chunk):
                affected.add(position_key(self._position(p, f"table estimates, id {i!r}")))
        if affected:
            self._rebuild_statistics(affected)

    def _upgrade_to_4(self) -> None:
        """Schema 3 → 4: the row_key column (if missing), its index, table position_statistics, both filled."""
        from gpff.campaign.store_schema import _ROW_KEY_COLUMN, _UPGRADES

        columns = [c[1] for c in self._db.execute("PRAGMA table_info(estimates)")]
        if "row_key" not in columns:
            self._db.execute(_ROW_KEY_COLUMN)
        for stmt in filter(str.strip, _UPGRADES[3].split(";")):
            self._db.execute(stmt)
        updates = []
        for i, p, t in self._db.execute("SELECT id, position, theta FROM estimates ORDER BY id").fetchall():
            where = f"table estimates, id {i!r}"
            updates.append((row_key(self._position(p, where), self._array(t, "estimates", where, 1)), i))
        self._db.executemany("UPDATE estimates SET row_key = ? WHERE id = ?", updates)
        self._rebuild_statistics()

    # -- reading ------------------------------------------------------------------------------------
    def _stored_statistics(self, keys: Iterable[bytes] | None = None) -> list[tuple[Any, ...]]:
        """Rows of table position_statistics (of ``keys``, or all), decoded and checked."""
        sql = "SELECT position, count, sums, sum_squares, minimum, maximum FROM position_statistics"
        batches = [(sql + " ORDER BY position", ())] if keys is None else []
        if keys is not None:
            for chunk in _chunks(list(keys)):
                batches.append((sql + f" WHERE position IN ({','.join('?' * len(chunk))})", tuple(chunk)))
        out = []
        for query, args in batches:
            for key, n, *blobs in self._db.execute(query, args):
                where = "table position_statistics, position " + (
                    key.hex()[:32] if isinstance(key, bytes) else repr(key)[:32]
                )
                if not isinstance(key, bytes) or len(key) == 0 or len(key) % 8:
                    raise self._damaged(where, "a position is not a blob of float64 values")
                count = self._int(n, where)
                if count < 1:
                    raise self._damaged(where, f"a count of {count} estimates")
                out.append((key, count, *(self._array(b, "position_statistics", where, 1) for b in blobs)))
        return out

    def gp_data_count(self) -> int:
        """Number of estimates that are GP data (stored, not withdrawn); no row is decoded."""
        return int(self._db.execute("SELECT COUNT(*) FROM estimates").fetchone()[0]) - self.withdrawn_count()

    def withdrawn_count(self) -> int:
        """Number of estimate rows taken back (0 for a store of a schema before 3); no row is decoded."""
        if self._stored_version() < 3:
            return 0
        return int(self._db.execute("SELECT COUNT(*) FROM withdrawn_estimates").fetchone()[0])

    def operation_count(self) -> int:
        """Number of estimates from normal operation (no trial step) that are GP data; no row is decoded."""
        sql = "SELECT COUNT(*) FROM estimates WHERE step IS NULL"
        if self._stored_version() >= 3:
            sql += " AND id NOT IN (SELECT estimate_id FROM withdrawn_estimates)"
        return int(self._db.execute(sql).fetchone()[0])

    def position_statistics(self) -> PositionStatistics | None:
        """The statistics of the GP data per distinct position; None for a store of a schema before 4."""
        if not self._has_statistics():
            return None
        rows = self._stored_statistics()
        if not rows:
            return None
        positions = np.array([np.frombuffer(r[0], dtype="<f8") for r in rows], dtype=float)
        order = np.lexsort(positions.T[::-1])
        stacked = [np.array([r[j] for r in rows], dtype=float)[order] for j in range(2, 6)]
        counts = np.array([r[1] for r in rows], dtype=np.int64)[order]
        return PositionStatistics(positions[order], counts, *stacked)

    def rows_with_keys(self, keys: Sequence[int]) -> list[tuple[int, int, str, bytes, str]]:
        """Stored estimate rows that are GP data with one of ``keys``: (id, row_key, position, θ blob, source).

        Schema 4 (see :meth:`position_statistics`); found through the index on ``row_key``.
        """
        out = []
        for chunk in _chunks(sorted(set(int(k) for k in keys))):
            marks = ",".join("?" * len(chunk))
            out += self._db.execute(
                f"SELECT id, row_key, position, theta, source FROM estimates WHERE row_key IN ({marks}) "
                "AND id NOT IN (SELECT estimate_id FROM withdrawn_estimates) ORDER BY id",
                chunk,
            ).fetchall()
        return out


def _chunks(items: list[Any]) -> list[list[Any]]:
    return [items[i : i + _CHUNK] for i in range(0, len(items), _CHUNK)]

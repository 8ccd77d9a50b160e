"""Row keys and per-position statistics of a campaign store (schemas 4 and 5): what an append looks up, what a fit reads.

Two things make a store of 10⁶ estimates as quick to extend and to fit as one of a hundred:

- every estimate row carries ``row_key``, the first 8 bytes of the SHA-256 of its position and θ as
  float64 (a signed integer, indexed): the repeated-row check of ``gpff campaign append`` looks up the
  new file's keys and decodes only the stored rows that match (a match is confirmed bit for bit);
- table ``position_statistics`` holds, per distinct position (bit-equal float64, -0.0 counted as 0.0),
  the number of estimates, Σθ, the within-position sum of squares Σ(θ − mean)² and the extremes of θ,
  over the estimates that are GP data (withdrawn ones left out). Schema 5 keeps Σθ and Σθ² as exact
  integers (:mod:`gpff.campaign.exact_sums`) and the floats rounded once from them: an append adds its
  rows, a withdrawal subtracts its rows (no position is recomputed from all its estimates, unless an
  extreme was taken away), both in their transaction, and the result depends on which estimates are
  data, not on their order: ``gpff campaign check`` recomputes it and compares bit for bit. These are
  the sufficient statistics of the GPs' repeated-measurement likelihood (docs/method.md, 'GP
  interpolation'); a fit reads n_u rows, not N. (Schema 4 accumulated the floats row by row in the
  order of the ids; such a store is read as it is and made exact by its next estimate.)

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

from gpff.campaign.exact_sums import Accumulator, accumulate, decode_exact, derived_floats, position_key
from gpff.campaign.store_rows import _pos_json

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
        """True if the store keeps per-position statistics (schema 4 on; schema 5 keeps them exactly)."""
        return self._stored_version() >= 4

    def _has_exact_sums(self) -> bool:
        return self._stored_version() >= 5

    # -- writing (inside the caller's transaction; a store of schema 5) -------------------------------
    def _write_statistics(self, acc: Accumulator, dropped: Iterable[bytes] = ()) -> None:
        self._db.executemany("DELETE FROM position_statistics WHERE position = ?", [(k,) for k in dropped])
        self._db.executemany("INSERT OR REPLACE INTO position_statistics VALUES (?, ?, ?, ?, ?, ?, ?)", acc.rows())

    def _seeded(self, keys: Iterable[bytes], k: int) -> Accumulator:
        """An accumulator holding the stored statistics of the positions ``keys``."""
        acc = Accumulator(k)
        for key, count, _sums, _m2, _lo, _hi, exact in self._stored_statistics(dict.fromkeys(keys)):
            if exact is None:  # pragma: no cover  (writers upgrade a schema-4 store first)
                raise self._damaged("table position_statistics", "no exact sums in a store of schema 5")
            if len(exact[0]) != k:
                where = f"table position_statistics, position {np.frombuffer(key, dtype='<f8').tolist()} m"
                raise self._damaged(where, f"its statistics have {len(exact[0])} parameters, the estimates {k}")
            acc.seed(key, count, exact)
        return acc

    def _update_statistics(self, positions: Sequence[NDArray], thetas: Sequence[NDArray], ids: Sequence[int]) -> None:
        """Add estimate rows just inserted (their row ids ``ids``) to table position_statistics."""
        if not len(positions):
            return
        keys = [position_key(p) for p in positions]
        k = int(np.asarray(thetas[0]).size)
        acc = self._seeded(keys, k)
        acc.add(keys, np.array([np.asarray(t, dtype=float).ravel() for t in thetas]), ids)
        self._write_statistics(acc)

    def _rows_at(self, counts: dict[bytes, int]) -> tuple[list[bytes], list[NDArray], list[int]]:
        """The GP-data estimates (position keys, θ, row ids) at the positions of ``counts`` (key → how many).

        Found by the texts gpff writes for these positions (``-0.0`` and ``0.0`` both); should the rows
        found not be as many as ``counts`` says (a store whose texts were written otherwise), by the
        texts of every distinct position stored.
        """
        texts = {_pos_json(t): key for key in counts for t in _signed_zeros(np.frombuffer(key, dtype="<f8"))}
        found, thetas, ids = self._rows_by_text(texts)
        if all(found.count(key) == n for key, n in counts.items()):
            return found, thetas, ids
        every = {
            text: position_key(self._position(text, "table estimates"))
            for (text,) in self._db.execute("SELECT DISTINCT position FROM estimates")
        }
        return self._rows_by_text({t: k for t, k in every.items() if k in counts})

    def _rows_by_text(self, texts: dict[str, bytes]) -> tuple[list[bytes], list[NDArray], list[int]]:
        found, thetas, ids = [], [], []
        items = list(texts)
        for chunk in _chunks(items):
            marks = ",".join("?" * len(chunk))
            for i, p, t in self._db.execute(
                f"SELECT id, position, theta FROM estimates WHERE position IN ({marks}) "
                "AND id NOT IN (SELECT estimate_id FROM withdrawn_estimates)",
                chunk,
            ):
                found.append(texts[p])
                thetas.append(self._array(t, "estimates", f"table estimates, id {i!r}", 1))
                ids.append(int(i))
        return found, thetas, ids

    def _rebuild_statistics(self) -> None:
        """Compute table position_statistics again from all estimates that are GP data."""
        keys, thetas, ids = [], [], []
        for i, p, t in self._db.execute(
            "SELECT id, position, theta FROM estimates WHERE id NOT IN (SELECT estimate_id FROM withdrawn_estimates)"
        ):
            where = f"table estimates, id {i!r}"
            keys.append(position_key(self._position(p, where)))
            thetas.append(self._array(t, "estimates", where, 1))
            ids.append(int(i))
        self._db.execute("DELETE FROM position_statistics")
        if keys:
            acc = Accumulator(thetas[0].size)
            acc.add(keys, np.array(thetas), ids)
            self._write_statistics(acc)

    def _withdraw_statistics(self, ids: list[int]) -> None:
        """Estimates ``ids`` were withdrawn: subtract them from their positions' exact sums.

        A position whose kept extremes at one end were all taken away has them found again from its
        remaining estimates (found by their position's text, decoding that position's estimates only).
        """
        if not self._has_statistics():
            return
        keys, thetas, rows = [], [], []
        for chunk in _chunks([int(i) for i in ids]):
            marks = ",".join("?" * len(chunk))
            for i, p, t in self._db.execute(f"SELECT id, position, theta FROM estimates WHERE id IN ({marks})", chunk):
                where = f"table estimates, id {i!r}"
                keys.append(position_key(self._position(p, where)))
                thetas.append(self._array(t, "estimates", where, 1))
                rows.append(int(i))
        if not keys:
            return
        acc = self._seeded(keys, thetas[0].size)
        before = set(acc.positions)
        try:
            again = acc.subtract(keys, np.array(thetas), rows)
        except ValueError as exc:
            raise self._damaged("table position_statistics", f"{exc}; see 'gpff campaign check'") from None
        if again:  # the withdrawn rows are marked already: the rows found are what remains
            found, rest, rest_ids = self._rows_at({key: acc.positions[key].count for key in again})
            for key in again:
                mine = [i for i, f in enumerate(found) if f == key]
                if len(mine) != acc.positions[key].count:
                    where = f"table position_statistics, position {np.frombuffer(key, dtype='<f8').tolist()} m"
                    raise self._damaged(where, f"counts {acc.positions[key].count} estimates, found {len(mine)}")
                acc.set_extremes(key, [rest[i] for i in mine], [rest_ids[i] for i in mine])
        self._write_statistics(acc, dropped=before - set(acc.positions))

    def _upgrade_to_4(self) -> None:
        """Schema 3 → 4: the row_key column (if missing) and its index, table position_statistics (filled by the
        upgrade to schema 5, which follows)."""
        from gpff.campaign.store_schema import _ROW_KEY_COLUMN, _UPGRADES

        columns = [c[1] for c in self._db.execute("PRAGMA table_info(estimates)")]
        if "row_key" not in columns:
            self._db.execute(_ROW_KEY_COLUMN)
        for stmt in filter(str.strip, _UPGRADES[3].split(";")):
            self._db.execute(stmt)

    def _upgrade_to_5(self) -> None:
        """Schema 4 → 5: the exact sums (column ``exact``), the statistics computed again from the rows, and the
        row key of every row that has none."""
        from gpff.campaign.store_schema import _UPGRADES

        columns = [c[1] for c in self._db.execute("PRAGMA table_info(position_statistics)")]
        if "exact" not in columns:
            self._db.execute(_UPGRADES[4])
        updates = []
        for i, p, t in self._db.execute("SELECT id, position, theta FROM estimates WHERE row_key IS NULL").fetchall():
            where = f"table estimates, id {i!r}"
            updates.append((row_key(self._position(p, where), self._array(t, "estimates", where, 1)), i))
        self._db.executemany("UPDATE estimates SET row_key = ? WHERE id = ?", updates)
        self._rebuild_statistics()

    # -- reading ------------------------------------------------------------------------------------
    def _stored_statistics(self, keys: Iterable[bytes] | None = None, verify: bool = True) -> list[tuple[Any, ...]]:
        """Rows of table position_statistics (of ``keys``, or all), decoded and checked: (position key, count,
        Σθ, Σ(θ − mean)², min, max, exact statistics (:func:`decode_exact`) or None in a store of schema 4).
        ``verify``: the floats must be those derived from the exact statistics (``check`` compares each
        with the rows instead)."""
        exact = self._has_exact_sums()
        sql = "SELECT position, count, sums, sum_squares, minimum, maximum" + (", exact" if exact else ", NULL")
        sql += " FROM position_statistics"
        batches = [(sql + " ORDER BY position", ())] if keys is None else []
        if keys is not None:
            for chunk in _chunks(list(keys)):
                batches.append((sql + f" WHERE position IN ({','.join('?' * len(chunk))})", tuple(chunk)))
        out = []
        for query, args in batches:
            for key, n, *blobs, text in self._db.execute(query, args):
                where = "table position_statistics, position " + (
                    key.hex()[:32] if isinstance(key, bytes) else repr(key)[:32]
                )
                if not isinstance(key, bytes) or len(key) == 0 or len(key) % 8:
                    raise self._damaged(where, "a position is not a blob of float64 values")
                count = self._int(n, where)
                if count < 1:
                    raise self._damaged(where, f"a count of {count} estimates")
                arrays = [self._array(b, "position_statistics", where, 1) for b in blobs]
                if len({a.size for a in arrays}) != 1:
                    raise self._damaged(where, f"its statistics have {[a.size for a in arrays]} parameters")
                sums = None
                if exact:
                    try:  # the floats a fit reads must be those of the exact statistics, bit for bit
                        sums = decode_exact(text, arrays[0].size)
                        derived = derived_floats(count, sums) if verify else arrays
                    except ValueError as exc:
                        raise self._damaged(where, str(exc)) from None
                    if any(a.tobytes() != b.tobytes() for a, b in zip(arrays, derived)):
                        raise self._damaged(where, "its Σθ, sum of squares or extremes are not those of its exact sums")
                out.append((key, count, *arrays, sums))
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
        if len({len(r[0]) for r in rows}) != 1 or len({r[2].size for r in rows}) != 1:
            raise self._damaged(
                "table position_statistics",
                "its positions or statistics are not all of one size; see 'gpff campaign check'",
            )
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


def _signed_zeros(position: NDArray[np.float64]) -> list[tuple[float, ...]]:
    """The position with each coordinate 0.0 also as -0.0 (one distinct position, two texts)."""
    out: list[tuple[float, ...]] = [()]
    for x in position.tolist():
        out = [(*o, v) for o in out for v in ((0.0, -0.0) if x == 0.0 else (x,))]
    return out


def _chunks(items: list[Any]) -> list[list[Any]]:
    return [items[i : i + _CHUNK] for i in range(0, len(items), _CHUNK)]

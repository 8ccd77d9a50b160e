"""The campaign store: one SQLite file per campaign (WAL, one transaction per trial).

Everything a campaign learns is appended here as it happens, so a process
killed at any moment loses nothing that was committed and the engine resumes
by re-reading the store. Signals are compressed, checksummed blobs
(:mod:`gpff.campaign.blobs`). The schema is versioned: a store written by a
newer gpff is refused rather than misread. Schema 2 added the
``appended_files`` table (and the ``campaign_id`` meta entry written by
``gpff campaign init``); a schema-1 store is read as it is and upgraded, in
the same transaction, by its first append. Schema 3 added the history of
withdrawn estimates (``gpff campaign unappend``): tables ``withdrawals`` (what
was taken back, when, why) and ``withdrawn_estimates`` (the estimate rows it
took back); an estimate is never deleted, a withdrawn one is no GP data. A
store of an earlier schema is upgraded by its first append or unappend.
Schema 4 added an indexed key of every estimate row (column ``row_key`` of
``estimates``) and the per-position statistics of the GP data (table
``position_statistics``, :mod:`gpff.campaign.store_stats`), kept in the
transaction of every append and withdrawal; the upgrade computes both from the
rows, in the transaction of the first append or unappend. Schema 5 keeps those statistics as exact
integer sums (column ``exact``, :mod:`gpff.campaign.exact_sums`), so that a withdrawal subtracts its
estimates; a schema-4 store is read as it is and upgraded by its next estimate (its statistics computed
again from the rows).

A store can be opened read-only (:meth:`Store.open` with ``readonly=True``: an
SQLite ``mode=ro`` connection, or ``immutable=1`` where not even a reader's
shared-memory file can be made, e.g. an archived campaign on a read-only
medium); such a store is never written, not even its cache.

A store may also keep values derived from its record (the status a campaign
reports, whose GP fit takes seconds) in table ``derived``, created on first
use: a cache, valid while :meth:`Store.state` is unchanged, no part of the
record (:meth:`Store.dump` leaves it out; a store without it is read as is).
"""

from __future__ import annotations

import json
import os
import sqlite3
import urllib.parse
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from gpff.campaign.blobs import encode_array
from gpff.campaign.store_history import _History
from gpff.campaign.store_rows import (
    DecisionRecord,
    EstimateRecord,
    RequestRecord,
    StoreError,
    TrialRecord,
    _json_object,
    _pos_json,
    _RowReader,
)
from gpff.campaign.store_schema import _DERIVED, _SCHEMA, _UPGRADES, SCHEMA_VERSION, _check_version
from gpff.campaign.store_stats import PositionStatistics, _Statistics, row_keys

__all__ = [
    "SCHEMA_VERSION",
    "Store",
    "StoreError",
    "TrialRecord",
    "DecisionRecord",
    "EstimateRecord",
    "RequestRecord",
    "PositionStatistics",
]

STORE_NAME = "campaign.sqlite"


class Store(_RowReader, _History, _Statistics):
    """Access to one campaign's SQLite file.

    Use :meth:`create` for a new campaign and :meth:`open` for an existing
    one; close with :meth:`close` or a ``with`` block.
    """

    def __init__(self, connection: sqlite3.Connection, path: Path, *, readonly: bool = False) -> None:
        self._db = connection
        self.path = path
        #: True if opened read-only: the record is never written (the cache only where the file may be written).
        self.readonly = readonly
        self._immutable = False  # opened with immutable=1: nothing at all is written

    # -- opening ------------------------------------------------------------------
    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        db = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")
        db.execute("PRAGMA foreign_keys=ON")
        return db

    @classmethod
    def create(cls, directory: str | Path, meta: dict[str, str]) -> Store:
        """Create the store in ``directory`` (which must not hold one yet)."""
        path = Path(directory) / STORE_NAME
        if Path(directory).exists() and not Path(directory).is_dir():
            raise StoreError(f"{directory} is a file, not a directory: give a new directory for the campaign")
        if path.exists():
            raise StoreError(f"{path} already exists; use a new directory or continue with 'gpff campaign run'")
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".sqlite.tmp")
        _remove_database(tmp)  # left by a process killed during an earlier create
        db = cls._connect(tmp)
        try:
            with _transaction(db):
                for stmt in filter(str.strip, _SCHEMA.split(";")):
                    db.execute(stmt)
                rows = {**meta, "schema_version": str(SCHEMA_VERSION)}
                db.executemany("INSERT INTO meta VALUES (?, ?)", sorted(rows.items()))
            db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            db.close()  # the last connection removes the (checkpointed) -wal and -shm files
        if path.exists():
            _remove_database(tmp)
            raise StoreError(f"{path} appeared while creating the store; another process created it")
        tmp.replace(path)  # the store appears complete or not at all
        return cls(cls._connect(path), path)

    @classmethod
    def open(cls, directory: str | Path, *, readonly: bool = False) -> Store:
        """Open an existing store, checking its schema version and integrity.

        ``readonly``: open it read-only (for commands that only read): SQLite
        ``mode=ro``, or ``immutable=1`` if even that cannot open it (a read-only
        directory without the reader's shared-memory file). Nothing is written
        through its connection; its cache (:meth:`keep_derived`) is written
        through a connection of its own, only if the file and its directory
        may be written (a store with no write permission bit set is left
        untouched, even by root).
        """
        path = Path(directory) / STORE_NAME
        if not path.is_file():
            if Path(directory).exists() and not Path(directory).is_dir():
                raise StoreError(f"{directory} is a file, not a campaign directory")
            raise StoreError(f"no campaign store at {path}; create one with 'gpff campaign init'")
        if readonly:
            return cls._open_readonly(path)
        db = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        try:
            _check_version(db, path)
            db.close()
            db = cls._connect(path)
        except BaseException:
            db.close()
            raise
        return cls(db, path)

    @classmethod
    def _open_readonly(cls, path: Path) -> Store:
        uri = "file:" + urllib.parse.quote(str(path.resolve()))
        failure: sqlite3.Error | str | None = None
        wal = Path(f"{path}-wal")
        logged = wal.exists() and wal.stat().st_size > 0  # committed changes not yet in the file itself
        # immutable=1 reads the file alone (no -wal, no -shm written): right for a store nobody writes,
        # wrong while a write-ahead log holds part of its record
        order = ["mode=ro", "mode=ro&immutable=1"] if _writable(path) else ["mode=ro&immutable=1", "mode=ro"]
        if logged:
            order = ["mode=ro"]
            failure = "its write-ahead log cannot be read here; copy the campaign to a writable folder"
        for flags in order:
            db = sqlite3.connect(f"{uri}?{flags}", uri=True, isolation_level=None, timeout=30.0)
            try:
                db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            except sqlite3.OperationalError as exc:  # e.g. no -shm file and a read-only directory
                db.close()
                failure = exc
                continue
            try:
                _check_version(db, path)
                db.execute("PRAGMA query_only=ON")
            except BaseException:
                db.close()
                raise
            store = cls(db, path, readonly=True)
            store._immutable = "immutable" in flags
            return store
        raise StoreError(f"{path} cannot be opened for reading ({failure})")

    def close(self) -> None:
        """Close the connection."""
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- meta ---------------------------------------------------------------------
    def meta(self) -> dict[str, str]:
        """All meta entries (config text, seed, schema version …)."""
        return dict(self._db.execute("SELECT key, value FROM meta").fetchall())

    # -- writing (each call one transaction) ----------------------------------------
    @contextmanager
    def transaction(self) -> Iterator[None]:
        """Group several writes into one atomic transaction."""
        with _transaction(self._db):
            yield

    def add_decision(self, decision: DecisionRecord) -> None:
        """Record the position chosen for ``decision.step``."""
        self._exec(
            "INSERT INTO decisions VALUES (?, ?, ?, ?, ?, ?, ?)",
            (
                decision.step,
                _pos_json(decision.position),
                decision.candidate_index,
                decision.strategy,
                None if decision.deltas is None else encode_array(decision.deltas),
                decision.gain,
                json.dumps(decision.hyperparameters, sort_keys=True),
            ),
        )

    def add_trial(self, rec: TrialRecord, file_sha256: str | None = None) -> None:
        """Record one trial."""
        self._exec(
            "INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                rec.step,
                rec.trial,
                _pos_json(rec.position),
                encode_array(rec.theta_before),
                encode_array(rec.theta_after),
                encode_array(rec.feedforward),
                encode_array(rec.error),
                float(rec.error_2norm),
                float(rec.error_peak),
                rec.source,
                file_sha256,
            ),
        )

    def add_estimates(self, records: list[EstimateRecord]) -> None:
        """Record GP training estimates (in one transaction).

        Raises
        ------
        ValueError
            For a position or θ that is not finite, or a |θ| above :data:`gpff.validation.MAX_ABS_ESTIMATE`
            (its statistics must stay finite, summed over any number of estimates); nothing is recorded.
        """
        from gpff.validation import MAX_ABS_ESTIMATE

        for r in records:
            theta, position = np.asarray(r.theta, dtype=float), np.asarray(r.position, dtype=float)
            if not (np.all(np.isfinite(position)) and np.all(np.isfinite(theta))):
                raise ValueError(f"an estimate at {position.tolist()} m is not finite: θ = {theta.tolist()}")
            if np.any(np.abs(theta) > MAX_ABS_ESTIMATE):
                raise ValueError(
                    f"an estimate at {position.tolist()} m exceeds {MAX_ABS_ESTIMATE:g} in magnitude: θ = {theta.tolist()}"
                )
        sql = "INSERT INTO estimates (step, position, theta, source) VALUES (?, ?, ?, ?)"
        keyed = "INSERT INTO estimates (step, position, theta, source, row_key) VALUES (?, ?, ?, ?, ?)"
        with self._atomic():
            if not self._has_statistics():  # a store of an earlier schema: upgraded by its first append
                for r in records:
                    self._db.execute(sql, (r.step, _pos_json(r.position), encode_array(r.theta), r.source))
                return
            if not records:
                return
            if not self._has_exact_sums():  # schema 4: its statistics are made exact before they change
                self._upgrade()
            keys = row_keys([r.position for r in records], [np.ravel(r.theta) for r in records])
            texts: dict[bytes, str] = {}  # operation repeats few positions: each one's text once
            rows = []
            for r, key in zip(records, keys):
                raw = np.asarray(r.position, dtype=float).tobytes()
                text = texts.get(raw)
                if text is None:
                    text = texts[raw] = _pos_json(r.position)
                rows.append((r.step, text, encode_array(r.theta), r.source, key))
            self._db.executemany(keyed, rows)
            last = int(self._db.execute("SELECT MAX(id) FROM estimates").fetchone()[0])
            ids = range(last - len(rows) + 1, last + 1)  # AUTOINCREMENT in one transaction: consecutive
            self._update_statistics([r.position for r in records], [r.theta for r in records], ids)

    def add_request(self, rec: RequestRecord) -> None:
        """Record a pending trial request."""
        self._exec(
            "INSERT INTO requests VALUES (?, ?, ?, ?, ?)", (rec.request_id, rec.step, rec.trial, rec.path, rec.status)
        )

    def mark_request_done(self, request_id: str) -> None:
        """Mark a request as answered."""
        self._exec("UPDATE requests SET status = 'done' WHERE request_id = ?", (request_id,))

    def _stored_version(self) -> int:
        """The schema version as stored now (another connection may have upgraded it since open)."""
        row = self._db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        return int(row[0])

    def _upgrade(self) -> None:
        """Bring the store to SCHEMA_VERSION (inside the caller's write transaction, which re-reads the version)."""
        current = self._stored_version()
        if current >= SCHEMA_VERSION:
            return
        for version in range(current, SCHEMA_VERSION):
            if version == 3:  # adds a column and fills it, and a table
                self._upgrade_to_4()
                continue
            if version == 4:  # adds a column and fills the statistics from the rows
                self._upgrade_to_5()
                continue
            for stmt in filter(str.strip, _UPGRADES[version].split(";")):
                self._db.execute(stmt)
        self._db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))

    def _exec(self, sql: str, args: tuple[Any, ...]) -> None:
        with self._atomic():
            self._db.execute(sql, args)

    @contextmanager
    def _atomic(self) -> Iterator[None]:
        """Join the open transaction, or run in a new one; a clash with another writer is a StoreError."""
        try:
            if self._db.in_transaction:
                yield
            else:
                with _transaction(self._db):
                    yield
        except sqlite3.IntegrityError as exc:
            if "UNIQUE" not in str(exc):
                raise
            raise StoreError(
                f"another process is running this campaign ({self.path.parent}): it recorded the same entry "
                f"first ({exc}); this command stopped and the store is consistent. Run one 'gpff campaign' "
                "command at a time on a campaign"
            ) from None

    # -- reading ----------------------------------------------------------------------
    def decisions(self) -> list[DecisionRecord]:
        """All decisions, by step."""
        rows = self._db.execute("SELECT * FROM decisions ORDER BY step").fetchall()
        out = []
        for s, p, ci, st, d, g, h in rows:
            where = f"table decisions, step {s!r}"
            out.append(
                DecisionRecord(
                    self._int(s, where),
                    self._position(p, where),
                    None if ci is None else self._int(ci, where),
                    str(st),
                    None if d is None else self._array(d, "decisions", where),
                    None if g is None else self._real(g, where),
                    self._damaged_if(_json_object, h, where),
                )
            )
        return out

    def trials(self, step: int | None = None) -> list[TrialRecord]:
        """Recorded trials (of one step, or all), in order."""
        sql = "SELECT step, trial, position, theta_before, theta_after, feedforward, error, error_2norm, error_peak, source FROM trials"
        rows = self._db.execute(
            sql + (" WHERE step = ?" if step is not None else "") + " ORDER BY step, trial",
            () if step is None else (step,),
        ).fetchall()
        arr = self._array
        out = []
        for s, t, p, tb, ta, f, e, n2, pk, src in rows:
            where = f"table trials, step {s!r} trial {t!r}"
            out.append(
                TrialRecord(
                    self._int(s, where),
                    self._int(t, where),
                    self._position(p, where),
                    arr(tb, "trials", where, ndim=1),
                    arr(ta, "trials", where, ndim=1),
                    arr(f, "trials", where, ndim=(1, 2)),
                    arr(e, "trials", where, ndim=(1, 2)),
                    self._real(n2, where),
                    self._real(pk, where),
                    str(src),
                )
            )
        return out

    def trial_count(self) -> int:
        """Number of trials recorded."""
        return int(self._db.execute("SELECT COUNT(*) FROM trials").fetchone()[0])

    def decision_count(self) -> int:
        """Number of decisions recorded."""
        return int(self._db.execute("SELECT COUNT(*) FROM decisions").fetchone()[0])

    def state(self) -> str:
        """Where the record stands: the row counts of its tables (and of answered requests), e.g. ``"6-42-18-0-0"``.

        Every table is append-only (a request only changes from pending to done): equal states, equal records.
        A store that has withdrawn estimates adds their number (``"6-42-18-0-0-w2"``).
        """
        row = self._db.execute(
            "SELECT (SELECT COUNT(*) FROM decisions), (SELECT COUNT(*) FROM trials), "
            "(SELECT COUNT(*) FROM estimates), (SELECT COUNT(*) FROM requests), "
            "(SELECT COUNT(*) FROM requests WHERE status = 'done')"
        ).fetchone()
        return "-".join(str(int(n)) for n in row) + self._withdrawn_state()

    def data_state(self) -> str:
        """Where the GP data stand: estimate rows and withdrawn rows (equal data states, equal GP data)."""
        n = int(self._db.execute("SELECT COUNT(*) FROM estimates").fetchone()[0])
        return f"{n}{self._withdrawn_state()}"

    def derived(self, name: str, tag: str) -> Any:
        """The value ``name`` kept by :meth:`keep_derived` with ``tag`` at the current state, else None."""
        try:
            row = self._db.execute("SELECT tag, value FROM derived WHERE name = ?", (name,)).fetchone()
        except sqlite3.OperationalError:  # no such table: nothing was kept yet
            return None
        if row is None or row[0] != f"{tag}/{self.state()}":
            return None
        try:
            return json.loads(row[1])
        except (TypeError, ValueError):  # a damaged cache is no record: computed again
            return None

    def derived_latest(self, name: str, tag: str) -> Any:
        """The value ``name`` last kept with ``tag``, at whatever state it was kept (None if none).

        For values that stay useful once the store moved on, e.g. the hyperparameters a refit starts from.
        """
        try:
            row = self._db.execute("SELECT tag, value FROM derived WHERE name = ?", (name,)).fetchone()
        except sqlite3.OperationalError:  # no such table: nothing was kept yet
            return None
        if row is None or not isinstance(row[0], str) or not row[0].startswith(f"{tag}/"):
            return None
        try:
            return json.loads(row[1])
        except (TypeError, ValueError):
            return None

    def keep_derived(self, name: str, tag: str, state: str, value: Any) -> bool:
        """Keep ``value`` (JSON-able), computed from the store at ``state``, unless anything was recorded since.

        ``tag`` names what else the value depends on (e.g. a format version);
        :meth:`derived` returns it for the same tag and state only. Returns
        False if the value was not kept: the store changed since ``state``, or
        it cannot be written now (opened read-only, or locked by another process).
        """
        if self.readonly:  # the cache only, through a connection of its own, and only if the file may be written
            if self._immutable or not _writable(self.path):
                return False
            try:
                db = sqlite3.connect(self.path, isolation_level=None, timeout=1.0)
            except sqlite3.Error:
                return False
            try:
                kept = Store(db, self.path).keep_derived(name, tag, state, value)
                # the reading connection stays open, so closing this one would leave the write in the -wal
                # file: move it into the store file itself (a copy of campaign.sqlite alone is complete)
                db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
                return kept
            except sqlite3.Error:
                return False
            finally:
                db.close()
        text = json.dumps(value, allow_nan=True)
        try:
            with _transaction(self._db):
                if self.state() != state:
                    return False
                self._db.execute(_DERIVED)
                self._db.execute("INSERT OR REPLACE INTO derived VALUES (?, ?, ?)", (name, f"{tag}/{state}", text))
        except sqlite3.OperationalError:
            return False
        return True

    def trials_per_step(self) -> dict[int, int]:
        """Number of recorded trials of each step that has any (no signal is decoded)."""
        return dict(self._db.execute("SELECT step, COUNT(*) FROM trials GROUP BY step").fetchall())

    def estimates(self) -> list[EstimateRecord]:
        """All estimates but the withdrawn ones, in insertion order."""
        withdrawn = self.withdrawn_ids()
        rows = self._db.execute("SELECT id, step, position, theta, source FROM estimates ORDER BY id").fetchall()
        out = []
        for i, s, p, t, src in rows:
            if i in withdrawn:
                continue
            where = f"table estimates, id {i!r}"
            step = None if s is None else self._int(s, where)
            out.append(EstimateRecord(step, self._position(p, where), self._array(t, "estimates", where, 1), str(src)))
        return out

    def requests(self, status: str | None = None) -> list[RequestRecord]:
        """Trial requests, optionally filtered by status."""
        sql = "SELECT request_id, step, trial, path, status FROM requests"
        rows = self._db.execute(
            sql + (" WHERE status = ?" if status else "") + " ORDER BY step, trial", (status,) if status else ()
        ).fetchall()
        return [RequestRecord(*r) for r in rows]

    def has_file(self, sha256: str) -> bool:
        """True if a measurement file with this checksum was already ingested."""
        return self._db.execute("SELECT 1 FROM trials WHERE file_sha256 = ?", (sha256,)).fetchone() is not None

    def connection(self) -> sqlite3.Connection:
        """The SQLite connection (for :mod:`gpff.campaign.check`, which reads every row as stored)."""
        return self._db

    def dump(self) -> dict[str, list[tuple[Any, ...]]]:
        """Every row of every table of the record (for tests that the store is unchanged); the cache is left out."""
        tables = [r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
        return {
            t: self._db.execute(f'SELECT * FROM "{t}" ORDER BY 1, 2').fetchall()
            for t in tables
            if t not in ("sqlite_sequence", "derived")
        }


def _writable(path: Path) -> bool:
    """True if ``path`` and its directory may be written: a write permission bit set (honoured for root too,
    so that a store made read-only with chmod stays untouched) and the OS allows it."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return bool(mode & 0o222) and os.access(path, os.W_OK) and os.access(path.parent, os.W_OK)


def _remove_database(path: Path) -> None:
    """Delete an SQLite file together with its -wal, -shm and -journal side files."""
    for suffix in ("", "-wal", "-shm", "-journal"):
        Path(f"{path}{suffix}").unlink(missing_ok=True)


@contextmanager
def _transaction(db: sqlite3.Connection) -> Iterator[None]:
    db.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        db.execute("ROLLBACK")
        raise
    db.execute("COMMIT")

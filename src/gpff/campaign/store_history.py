"""The history of a campaign store: files of estimates appended, and estimates withdrawn (``gpff campaign unappend``).

An estimate is never deleted: a withdrawal is recorded in table ``withdrawals``
(what was taken back, when, why) and its rows in ``withdrawn_estimates``; a
withdrawn estimate is no GP data. Tables of schema 2 and 3
(:mod:`gpff.campaign.store_schema`); a store of an earlier schema has no history
yet and is upgraded by its first append or unappend. Mixed into
:class:`gpff.campaign.store.Store`.
"""

from __future__ import annotations

import sqlite3
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any


class _History:
    """Appended files and withdrawals of a store (mixed into the Store, whose connection and transactions it uses)."""

    if TYPE_CHECKING:  # pragma: no cover
        _db: sqlite3.Connection

        def _atomic(self) -> AbstractContextManager[None]: ...

        def _upgrade(self) -> None: ...

        def _stored_version(self) -> int: ...

        def _withdraw_statistics(self, ids: list[int]) -> None: ...

    def add_appended_file(self, sha256: str, name: str, n_estimates: int) -> None:
        """Record that the estimates of a file (checksum, name) were appended; upgrades a schema-1 store."""
        with self._atomic():
            self._upgrade()
            self._db.execute("INSERT INTO appended_files VALUES (?, ?, ?)", (sha256, name, int(n_estimates)))

    def withdraw_estimates(self, ids: list[int], what: str, file_sha256: str | None, reason: str, at: str) -> int:
        """Take back the estimates ``ids`` (rows of table estimates), recorded as one withdrawal; returns its id.

        Nothing is deleted: table ``withdrawals`` records what was taken back,
        when (``at``, UTC ISO 8601) and why, and ``withdrawn_estimates`` the
        rows; :meth:`estimates` leaves them out from then on. Upgrades a store
        of an earlier schema, in the same transaction.
        """
        from gpff import __version__

        with self._atomic():
            self._upgrade()
            cur = self._db.execute(
                "INSERT INTO withdrawals (at, what, file_sha256, n_estimates, reason, gpff_version) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (at, what, file_sha256, len(ids), reason, __version__),
            )
            wid = int(cur.lastrowid or 0)
            self._db.executemany("INSERT INTO withdrawn_estimates VALUES (?, ?)", [(int(i), wid) for i in ids])
            self._withdraw_statistics(ids)  # the statistics of their positions, in the same transaction
        return wid

    def withdrawals(self) -> list[dict[str, Any]]:
        """The history of withdrawals (oldest first): id, at, what, file_sha256, n_estimates, reason, gpff_version."""
        if self._stored_version() < 3:
            return []
        cols = ("id", "at", "what", "file_sha256", "n_estimates", "reason", "gpff_version")
        rows = self._db.execute(f"SELECT {', '.join(cols)} FROM withdrawals ORDER BY id").fetchall()
        return [dict(zip(cols, r)) for r in rows]

    def appended_files(self) -> list[tuple[str, str, int]]:
        """Every appended file, in the order appended: (sha256, name, n_estimates)."""
        if self._stored_version() < 2:
            return []
        rows = self._db.execute("SELECT sha256, name, n_estimates FROM appended_files ORDER BY rowid").fetchall()
        return [(str(sha), str(name), int(n)) for sha, name, n in rows]

    def appended_file_ids(self, sha256: str) -> list[int]:
        """Ids of the estimate rows of the appended file ``sha256`` (empty if there is none).

        An append records its estimates and then its file in one transaction, so the k-th file named N
        owns the k-th block of n_estimates rows of source N (rows of step NULL, by id).
        """
        offset, mine = 0, self.appended_file(sha256)
        for sha, name, n in self.appended_files():
            if sha == sha256:
                rows = self._db.execute(
                    "SELECT id FROM estimates WHERE step IS NULL AND source = ? ORDER BY id LIMIT ? OFFSET ?",
                    (name, n, offset),
                )
                return [int(r[0]) for r in rows]
            offset += n if name == mine else 0
        return []

    def withdrawn_ids(self) -> set[int]:
        """Ids of the estimate rows taken back."""
        if self._stored_version() < 3:
            return set()
        return {int(r[0]) for r in self._db.execute("SELECT estimate_id FROM withdrawn_estimates")}

    def _withdrawn_state(self) -> str:
        if self._stored_version() < 3:
            return ""
        n = int(self._db.execute("SELECT COUNT(*) FROM withdrawn_estimates").fetchone()[0])
        return f"-w{n}" if n else ""

    def appended_file(self, sha256: str) -> str | None:
        """The name under which a file of estimates with this checksum was appended, or None."""
        if self._stored_version() < 2:  # no file was appended with a checksum yet
            return None
        row = self._db.execute("SELECT name FROM appended_files WHERE sha256 = ?", (sha256,)).fetchone()
        return None if row is None else str(row[0])

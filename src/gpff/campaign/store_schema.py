"""The tables of a campaign store: its schema, the statements that upgrade an older one, and its version check.

:data:`SCHEMA_VERSION` is the schema this gpff writes; ``_UPGRADES[k]`` takes a
store from schema k to k + 1 (see :mod:`gpff.campaign.store` for what each
schema added). :mod:`gpff.campaign.store` re-exports :data:`SCHEMA_VERSION`.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from gpff.campaign.store_rows import StoreError

__all__ = ["SCHEMA_VERSION"]

SCHEMA_VERSION = 5

#: Statements that take a store from schema k to k + 1 (part of every new store too).
_UPGRADES = {
    1: """
CREATE TABLE IF NOT EXISTS appended_files (
    sha256 TEXT PRIMARY KEY,             -- file of estimates appended from normal operation
    name TEXT NOT NULL,
    n_estimates INTEGER NOT NULL
);
""",
    2: """
CREATE TABLE IF NOT EXISTS withdrawals (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    at TEXT NOT NULL,                    -- UTC time, ISO 8601
    what TEXT NOT NULL,                  -- e.g. 'file <sha256>'
    file_sha256 TEXT,                    -- the appended file taken back, if any
    n_estimates INTEGER NOT NULL,
    reason TEXT NOT NULL,
    gpff_version TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS withdrawn_estimates (
    estimate_id INTEGER PRIMARY KEY REFERENCES estimates(id),
    withdrawal INTEGER NOT NULL REFERENCES withdrawals(id)
);
""",
    3: """
CREATE INDEX IF NOT EXISTS estimates_row_key ON estimates(row_key);
CREATE TABLE IF NOT EXISTS position_statistics (
    position BLOB PRIMARY KEY,           -- d float64, little-endian (-0.0 as 0.0), m: one distinct position
    count INTEGER NOT NULL,              -- estimates at it (withdrawn ones left out)
    sums BLOB NOT NULL,                  -- (nθ,) Σ θ (schema 5: the exact sum, rounded once)
    sum_squares BLOB NOT NULL,           -- (nθ,) Σ (θ − mean)² (schema 5: from the exact sums, rounded once)
    minimum BLOB NOT NULL,               -- (nθ,) smallest θ
    maximum BLOB NOT NULL                -- (nθ,) largest θ
);
""",
    # JSON {"s": [...], "q": [...]}: S = Σ θ·2^1074 and Q = Σ (θ·2^1074)², exact integers in hex (no SQL
    # comment here: SQLite copies an added column's text, comment included, into the table's CREATE statement)
    4: """
ALTER TABLE position_statistics ADD COLUMN exact TEXT
""",
}

#: Column of schema 4 (added to table estimates by the upgrade from schema 3): the first 8 bytes of the
#: SHA-256 of the row's position and θ as float64 (a signed integer), the key of the repeated-row check.
_ROW_KEY_COLUMN = "ALTER TABLE estimates ADD COLUMN row_key INTEGER"

_SCHEMA = (
    """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE decisions (
    step INTEGER PRIMARY KEY,            -- 0-based index of the position in the campaign
    position TEXT NOT NULL,              -- JSON list, m
    candidate_index INTEGER,             -- index into the candidate set, NULL if off-grid
    strategy TEXT NOT NULL,
    deltas BLOB,                         -- δ(p) over the candidates at this step (NaN at chosen)
    gain REAL,                           -- ½ ln δ of the pick, nats
    hyperparameters TEXT NOT NULL        -- JSON
);
CREATE TABLE trials (
    step INTEGER NOT NULL REFERENCES decisions(step),
    trial INTEGER NOT NULL,              -- 0-based trial index at this position
    position TEXT NOT NULL,
    theta_before BLOB NOT NULL,
    theta_after BLOB NOT NULL,
    feedforward BLOB NOT NULL,           -- N
    error BLOB NOT NULL,                 -- m
    error_2norm REAL NOT NULL,
    error_peak REAL NOT NULL,
    source TEXT NOT NULL,                -- 'machine' or a file checksum source tag
    file_sha256 TEXT UNIQUE,             -- ingested measurement file, if any
    PRIMARY KEY (step, trial)
);
CREATE TABLE estimates (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    step INTEGER,                        -- NULL for estimates appended from normal operation
    position TEXT NOT NULL,
    theta BLOB NOT NULL,
    source TEXT NOT NULL
);
CREATE TABLE requests (
    request_id TEXT PRIMARY KEY,
    step INTEGER NOT NULL,
    trial INTEGER NOT NULL,
    path TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('pending', 'done'))
);
"""
    + "".join(_UPGRADES[k] for k in (1, 2))
    + _ROW_KEY_COLUMN
    + ";\n"
    + _UPGRADES[3]
    + _UPGRADES[4]
    + ";\n"
)

#: The cache of derived values (see the module docstring); not part of the record, so no schema version.
_DERIVED = """
CREATE TABLE IF NOT EXISTS derived (
    name TEXT PRIMARY KEY,
    tag TEXT NOT NULL,                   -- what the value was computed from: a caller's tag and Store.state()
    value TEXT NOT NULL                  -- JSON
)
"""


def _check_version(db: sqlite3.Connection, path: Path) -> None:
    """Refuse a file that is not a gpff store, or one written by a newer schema (read only)."""
    try:
        row = db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{path} is not a readable campaign store ({exc})") from None
    if row is None or not str(row[0]).isascii() or not str(row[0]).isdigit():
        raise StoreError(f"{path} has no valid schema version; it was not written by gpff")
    if int(row[0]) > SCHEMA_VERSION:
        raise StoreError(
            f"{path} was written with store schema {row[0]}, newer than this gpff's {SCHEMA_VERSION}; "
            "upgrade gpff to continue this campaign"
        )

"""``gpff campaign check``: is a campaign store whole? (read only; nothing is written)

Checked, in order: SQLite's own ``PRAGMA integrity_check``; the schema (every
table and column of the store's schema version present); the meta entries
(schema version, campaign configuration that parses and validates); then every
row of every table of the record, decoded as the commands read it: positions
(JSON lists of d finite numbers, m), array blobs (magic, header, checksum,
size), their shapes against the configuration (θ (nθ,), feedforward and error
(N,)) and finiteness, numbers and integers where the schema has them, request
states, that every appended file owns the estimate rows it records, and (schema 4) that every
estimate's ``row_key`` is its key and table ``position_statistics`` holds, bit for bit, the
statistics computed again from the estimates that are GP data.
Every problem names its table and row.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from gpff.campaign.exact_sums import decode_exact
from gpff.campaign.store import _SCHEMA, StoreError, _json_object
from gpff.campaign.store_stats import accumulate, row_key

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign

__all__ = ["CheckReport", "check_campaign"]

#: Tables added by a schema version (absent, rightly, from a store of an earlier one).
_ADDED_IN = {"appended_files": 2, "withdrawals": 3, "withdrawn_estimates": 3, "position_statistics": 4}


@dataclass(frozen=True)
class CheckReport:
    """What :func:`check_campaign` found: ``problems`` (one line each, naming table and row) and row counts."""

    path: str
    problems: tuple[str, ...]
    rows: dict[str, int] = field(default_factory=dict)

    @property
    def healthy(self) -> bool:
        """True if nothing is damaged."""
        return not self.problems


def _expected_schema() -> dict[str, list[str]]:
    db = sqlite3.connect(":memory:")
    try:
        for stmt in filter(str.strip, _SCHEMA.split(";")):
            db.execute(stmt)
        tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        return {t: [c[1] for c in db.execute(f'PRAGMA table_info("{t}")')] for t in tables if t != "sqlite_sequence"}
    finally:
        db.close()


def check_campaign(campaign: Campaign) -> CheckReport:
    """Check every part of ``campaign``'s store (opened read-only is enough); see the module docstring."""
    store = campaign.store
    db = store.connection()
    problems: list[str] = []
    rows: dict[str, int] = {}

    def guarded(where: str, call: Callable[..., Any], *args: Any) -> Any:
        try:
            return call(*args)
        except StoreError as exc:
            text = str(exc).split("; see 'gpff campaign check")[0]
            marker = f"{store.path} is damaged: "
            problems.append(text[len(marker) :] if text.startswith(marker) else text)
        except (ValueError, TypeError, OverflowError) as exc:
            problems.append(f"{where}: {' '.join(str(exc).split())}")
        return None

    integrity = [r[0] for r in db.execute("PRAGMA integrity_check").fetchall()]
    if integrity != ["ok"]:
        problems += [f"SQLite integrity check: {line}" for line in integrity[:20]]
    version = guarded("table meta, key 'schema_version'", store._stored_version) or 0
    present = {
        r[0]: [c[1] for c in db.execute(f'PRAGMA table_info("{r[0]}")')]
        for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
    }
    for table, columns in _expected_schema().items():
        if table not in present:
            if _ADDED_IN.get(table, 1) <= version:
                problems.append(f"table {table} is missing (schema {version})")
            continue
        if table == "estimates" and version < 4:
            columns = [c for c in columns if c != "row_key"]  # added by schema 4
        if table == "position_statistics" and version < 5:
            columns = [c for c in columns if c != "exact"]  # added by schema 5
        if present[table] != columns:
            problems.append(f"table {table} has columns {present[table]}, schema {version} has {columns}")
    if problems:  # rows of a broken schema cannot be read as the commands read them
        return CheckReport(str(store.path), tuple(problems), rows)

    config = guarded("table meta, key 'config'", lambda: campaign.config)
    if config is not None:
        guarded("table meta, key 'config'", campaign.check_kernels)
    shapes: dict[str, tuple[int, ...]] = {}
    if config is not None:
        found = guarded(
            "table meta, key 'config'",
            lambda: (config.domain.dim, campaign.basis.n_parameters, campaign.reference_signal.shape),
        )
        if found is not None:
            d, k, n = found
            shapes = {"position": (d,), "theta": (k,), "signal": tuple(n)}

    def check_shape(where: str, what: str, value: Any, kind: str) -> None:
        if value is None or kind not in shapes:
            return
        arr = np.asarray(value)
        if arr.shape != shapes[kind]:
            problems.append(f"{where}: {what} has shape {arr.shape}, the configuration's is {shapes[kind]}")
        elif arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            problems.append(f"{where}: {what} is not finite")

    for s, p, ci, _st, d, g, h in db.execute("SELECT * FROM decisions ORDER BY step"):
        where = f"table decisions, step {s!r}"
        check_shape(where, "position", guarded(where, store._position, p, where), "position")
        if d is not None:
            guarded(where, store._array, d, "decisions", where)
        if g is not None:
            guarded(where, store._real, g, where)
        if ci is not None:
            guarded(where, store._int, ci, where)
        guarded(where, store._damaged_if, _json_object, h, where)
    for s, t, p, tb, ta, f, e, n2, pk, *_ in db.execute(
        "SELECT step, trial, position, theta_before, theta_after, feedforward, error, error_2norm, error_peak, "
        "source FROM trials ORDER BY step, trial"
    ):
        where = f"table trials, step {s!r} trial {t!r}"
        check_shape(where, "position", guarded(where, store._position, p, where), "position")
        for name, blob, kind in (("theta_before", tb, "theta"), ("theta_after", ta, "theta")):
            check_shape(where, name, guarded(where, store._array, blob, "trials", f"{where}, {name}"), kind)
        for name, blob in (("feedforward", f), ("error", e)):
            check_shape(where, name, guarded(where, store._array, blob, "trials", f"{where}, {name}"), "signal")
        for name, x in (("error_2norm", n2), ("error_peak", pk)):
            value = guarded(where, store._real, x, f"{where}, {name}")
            if value is not None and not np.isfinite(value):
                problems.append(f"{where}: {name} is not finite")
    keyed = version >= 4
    withdrawn = guarded("table withdrawn_estimates", store.withdrawn_ids) or set()
    gp_rows: list[tuple[Any, Any, int]] = []  # (position, θ, id) of the GP data, for the position statistics
    for i, _s, p, th, _src, *key in db.execute(
        "SELECT id, step, position, theta, source" + (", row_key" if keyed else "") + " FROM estimates ORDER BY id"
    ):
        where = f"table estimates, id {i!r}"
        position = guarded(where, store._position, p, where)
        theta = guarded(where, store._array, th, "estimates", where)
        check_shape(where, "position", position, "position")
        check_shape(where, "theta", theta, "theta")
        if keyed and position is not None and theta is not None:
            if key[0] != row_key(position, theta):
                problems.append(f"{where}: row_key {key[0]!r} is not the key of its position and θ")
            if i not in withdrawn:
                gp_rows.append((position, theta, int(i)))
    if keyed:
        problems += _statistics_problems(store, gp_rows, guarded)
    for rid, _s, _t, _path, status in db.execute("SELECT * FROM requests"):
        if status not in ("pending", "done"):
            problems.append(f"table requests, request {rid!r}: status {status!r} is neither 'pending' nor 'done'")
    held = dict(db.execute("SELECT source, COUNT(*) FROM estimates WHERE step IS NULL GROUP BY source").fetchall())
    taken: dict[str, int] = {}
    for sha, name, n in guarded("table appended_files", store.appended_files) or []:
        # the k-th file named N owns the k-th block of n rows of source N (Store.appended_file_ids)
        owned = max(0, min(n, int(held.get(name, 0)) - taken.get(name, 0)))
        taken[name] = taken.get(name, 0) + n
        if owned != n:
            problems.append(
                f"table appended_files, file {sha[:12]}… ({name}): records {n} estimate(s), "
                f"table estimates holds {owned} of source {name!r}"
            )
    for table in present:
        if table not in ("sqlite_sequence", "derived"):
            rows[table] = int(db.execute(f'SELECT COUNT(*) FROM "{table}"').fetchone()[0])
    return CheckReport(str(store.path), tuple(problems), rows)


def _statistics_problems(store: Any, rows: list[tuple[Any, Any, int]], guarded: Callable[..., Any]) -> list[str]:
    """Differences between table position_statistics and the statistics of ``rows`` (position, θ, id)."""
    if any(np.shape(p) != np.shape(rows[0][0]) or np.shape(t) != np.shape(rows[0][1]) for p, t, _ in rows):
        return []  # rows of mixed shapes are reported above
    expected = accumulate([r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows]) if rows else {}
    stored = guarded("table position_statistics", store._stored_statistics, None, False)
    if stored is None:
        return []
    out = []
    found: dict[bytes, tuple[Any, ...]] = {r[0]: tuple(r[1:]) for r in stored}
    for key in sorted(set(expected) | set(found)):
        where = f"table position_statistics, position {np.frombuffer(key, dtype='<f8').tolist()} m"
        if key not in found:
            out.append(f"{where}: missing; the estimates hold {expected[key][0]} GP data there")
        elif key not in expected:
            out.append(f"{where}: records {found[key][0]} estimate(s), the estimates hold none that are GP data")
        else:
            wrong = _differing(found[key], expected[key])
            if wrong:
                out.append(f"{where}: {', '.join(wrong)} differ from those computed again from the estimates")
    return out


def _differing(stored: tuple[Any, ...], expected: tuple[Any, ...]) -> list[str]:
    """Names of the statistics of one position that differ: all bit for bit (the kept extremes as a prefix of
    those of the rows), but a schema-4 store's Σθ and Σ(θ − mean)², accumulated in floats row by row, to
    rounding (relative 1e-9 of their scale)."""
    count, sums, m2, lo, hi, exact = stored
    e_count, e_sums, e_m2, e_lo, e_hi, e_exact = expected
    if np.shape(sums) != np.shape(e_sums):
        return [f"the number of parameters ({np.size(sums)}, the estimates have {np.size(e_sums)})"]
    wrong = [
        n
        for n, a, b in (("count", count, e_count), ("minimum", lo, e_lo), ("maximum", hi, e_hi))
        if not np.array_equal(a, b)
    ]
    if exact is None:
        scale = e_count * np.maximum(np.abs(e_lo), np.abs(e_hi))
        close = [
            np.shape(sums) == np.shape(e_sums) and np.all(np.abs(sums - e_sums) <= 1e-9 * scale),
            np.shape(m2) == np.shape(e_m2)
            and np.all(np.abs(m2 - e_m2) <= 1e-9 * scale * np.maximum(np.abs(e_lo), np.abs(e_hi))),
        ]
        return wrong + [n for n, ok in zip(("sums", "sum_squares"), close) if not ok]
    wrong += [n for n, a, b in (("sums", sums, e_sums), ("sum_squares", m2, e_m2)) if not np.array_equal(a, b)]
    s, q, low, high = exact
    e_s, e_q, e_low, e_high = decode_exact(e_exact, len(s))
    if (s, q) != (e_s, e_q):
        wrong.append("exact sums")
    # kept extremes: withdrawals shorten them, so each is a prefix of the one computed from the rows
    for name, kept, full in (("kept smallest", low, e_low), ("kept largest", high, e_high)):
        if any(not k or k != f[: len(k)] for k, f in zip(kept, full)):
            wrong.append(name)
    return wrong

"""Continuous learning: estimates gathered during normal operation, appended to a campaign's GP data.

A machine in production can estimate θ at the positions it visits (e.g. an
ILC run alongside normal operation). :func:`append_estimates` adds such
estimates to the campaign's store (source ``"operation"``); the GPs refit on
them and a sequential design conditions on them. Files of
estimates (read by :mod:`gpff.campaign.estimates_io`) are appended by
:func:`append_file`, once: the same bytes again are refused, and so is a file
holding a row (position and estimates) bit-identical to one already stored.
:func:`unappend_file` takes a file's estimates (or a range of its rows) back: they stay in the store,
recorded as withdrawn in its history (when, why), and are no GP data from then
on.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.engine import CampaignError
from gpff.campaign.store import EstimateRecord
from gpff.validation import finite_array

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign

__all__ = [
    "MAX_RATIO_TO_DATA",
    "MIN_ABS_ESTIMATE",
    "append_estimates",
    "append_file",
    "check_magnitudes",
    "unappend_file",
]

#: Smallest nonzero |estimate| appended, in the parameter's unit: the GP squares the estimates and scales
#: its noise bounds down by 10⁻⁶ (1e-100² · 1e-6 = 1e-206 stays a normal float64; 1e-160 squared is
#: subnormal and its bounds underflow to 0). No feedforward parameter in SI units is that small.
MIN_ABS_ESTIMATE = 1e-100

#: An estimate more than this many times the largest |estimate| the parameter already has is refused:
#: six decades are a unit-prefix mistake (µ for the base unit) or garbage, not a change of the machine.
MAX_RATIO_TO_DATA = 1e6


def append_estimates(
    campaign: Campaign,
    positions: ArrayLike,
    estimates: ArrayLike,
    source: str = "operation",
    file_sha256: str | None = None,
) -> None:
    """Append estimates gathered during normal operation to ``campaign``'s GP data, in one transaction.

    Parameters
    ----------
    campaign
        An open campaign.
    positions
        Positions (n, d) (or (n,) for d = 1), m, inside the domain.
    estimates
        Estimates (n, nθ) (or (nθ,) for one), in the parameters' units.
    source
        Where they come from, recorded with every estimate.
    file_sha256
        Checksum of the file they came from, recorded in the same transaction.
    """
    cfg = campaign.config
    d, k = cfg.domain.dim, campaign.basis.n_parameters
    x = finite_array(positions, "positions", ndim=(1, 2)).reshape(-1, d)
    y = finite_array(estimates, "estimates", ndim=(1, 2)).reshape(-1, k)
    if x.shape[0] != y.shape[0]:
        raise CampaignError(f"{x.shape[0]} positions but {y.shape[0]} estimates")
    check_magnitudes(campaign, y)
    lo, hi = np.array(cfg.domain.lower), np.array(cfg.domain.upper)
    if np.any(x < lo) or np.any(x > hi):
        raise CampaignError("appended positions must lie inside the domain")
    store = campaign.store
    with store.transaction():
        store.add_estimates([EstimateRecord(None, p, t, source) for p, t in zip(x, y)])
        if file_sha256 is not None:
            store.add_appended_file(file_sha256, source, x.shape[0])


def append_file(campaign: Campaign, path: str | Path, allow_repeats: bool = False) -> int:
    """Append the estimates of a file (see :mod:`gpff.campaign.estimates_io`); returns their number.

    A file is appended once: the same bytes again (same SHA-256) are refused,
    and so is a file holding any row (position + estimates) bit-identical to
    one already stored (a cumulative export, a re-saved copy), unless
    ``allow_repeats``.
    """
    from gpff.campaign.estimates_io import read_estimates
    from gpff.signals_io import file_checksum

    path = Path(path)
    positions, estimates = read_estimates(path, campaign.config.domain.dim, campaign.basis.n_parameters)
    sha = file_checksum(path)
    earlier = campaign.store.appended_file(sha)
    if earlier is not None and _withdrawn_file(campaign, sha):
        raise CampaignError(
            f"{path} was appended (as {earlier!r}) and (some of) its estimates taken back with 'gpff campaign "
            "unappend'; a file is "
            "appended once: save the estimates you mean to add in a new file"
        )
    if earlier is not None:
        raise CampaignError(
            f"{path} was already appended (its contents are those of the estimates appended as "
            f"{earlier!r}); appending it again would count them twice, so nothing was added"
        )
    if not allow_repeats:
        check_new_rows(campaign, path, positions, estimates)
    append_estimates(campaign, positions, estimates, source=f"operation:{path.name}", file_sha256=sha)
    return int(positions.shape[0])


def check_magnitudes(campaign: Campaign, estimates: NDArray[np.float64], where: str = "estimate") -> None:
    """Refuse estimates (n, nθ) that the GPs, the design and the report cannot process.

    Limits, per parameter: |θ| at most :data:`gpff.gp.MAX_ABS_ESTIMATE` (its square, summed over the
    data, must stay finite), zero or at least :data:`MIN_ABS_ESTIMATE`, and, when the parameter
    already has nonzero data, at most :data:`MAX_RATIO_TO_DATA` times its largest |estimate|.
    The first estimates of a parameter (no data yet) are judged by the absolute limits only.

    Raises
    ------
    CampaignError
        Naming the row (1-based), the parameter, the value and the limit.
    """
    from gpff.validation import MAX_ABS_ESTIMATE

    names = campaign.basis.names
    stats = campaign.store.position_statistics()  # exact extremes, no estimate decoded (schema 4)
    if stats is not None:
        scale = np.maximum(np.abs(stats.minimum).max(axis=0), np.abs(stats.maximum).max(axis=0))
    else:
        stored = campaign.training_data()[1]
        scale = np.max(np.abs(stored), axis=0) if stored.shape[0] else np.zeros(estimates.shape[1])
    for col in range(estimates.shape[1]):
        values = np.abs(estimates[:, col])
        limit, why = MAX_ABS_ESTIMATE, "the largest magnitude the Gaussian process can hold (it squares and sums them)"
        if scale[col] > 0 and MAX_RATIO_TO_DATA * scale[col] < limit:
            limit = MAX_RATIO_TO_DATA * scale[col]
            why = f"{MAX_RATIO_TO_DATA:g} x the largest |estimate| this parameter already has ({scale[col]:.4g})"
        bad = np.flatnonzero(values > limit)
        if bad.size:
            row = int(bad[0])
            raise CampaignError(
                f"{where} row {row + 1}: {names[col]} = {estimates[row, col]:.4g} exceeds {limit:.4g}, "
                f"{why}; check the unit and scaling of that column (nothing was added)"
            )
        tiny = np.flatnonzero((values > 0) & (values < MIN_ABS_ESTIMATE))
        if tiny.size:
            row = int(tiny[0])
            raise CampaignError(
                f"{where} row {row + 1}: {names[col]} = {estimates[row, col]:.4g} is nonzero but below "
                f"{MIN_ABS_ESTIMATE:g}, whose square the Gaussian process cannot hold; write 0 or the "
                "estimate in the parameter's unit (nothing was added)"
            )


def check_new_rows(
    campaign: Campaign, path: Path, positions: NDArray[np.float64], estimates: NDArray[np.float64]
) -> None:
    """Refuse a file holding rows (position + estimates) bit-identical to rows already stored (GP data).

    A store of schema 4 looks the rows' keys up in its index (:func:`gpff.campaign.store_stats.row_key`)
    and decodes only the stored rows that match, to confirm them; an older store is read row by row.
    """

    def key(p: ArrayLike, t: ArrayLike) -> bytes:
        return np.concatenate([np.asarray(p, dtype=float).ravel(), np.asarray(t, dtype=float).ravel()]).tobytes()

    d, k = campaign.config.domain.dim, campaign.basis.n_parameters
    pairs = list(zip(np.reshape(positions, (-1, d)), np.reshape(estimates, (-1, k))))
    rows = [key(p, t) for p, t in pairs]
    store = campaign.store
    stored: dict[bytes, str] = {}
    if store._has_statistics():
        from gpff.campaign.store_stats import row_keys

        for i, _key, p, t, src in store.rows_with_keys(row_keys(positions, estimates)):
            where = f"table estimates, id {i!r}"
            stored.setdefault(key(store._position(p, where), store._array(t, "estimates", where, 1)), str(src))
    else:
        for r in store.estimates():
            stored.setdefault(key(r.position, r.theta), r.source)
    repeated = [i for i, r in enumerate(rows) if r in stored]
    if repeated:
        sources = ", ".join(repr(s) for s in sorted({stored[rows[i]] for i in repeated}))
        shown = ", ".join(str(i + 1) for i in repeated[:8]) + (" …" if len(repeated) > 8 else "")
        raise CampaignError(
            f"{path}: {len(repeated)} of its {len(rows)} estimate(s) (rows {shown}) were already "
            f"stored, bit for bit, from {sources}; appending them again would count them twice, so "
            "nothing was added. Remove those rows (a cumulative export holds the earlier ones), or "
            "pass --allow-repeats if they are new estimates that happen to be equal"
        )


def _withdrawn_file(campaign: Campaign, sha256: str) -> bool:
    return any(w["file_sha256"] == sha256 for w in campaign.store.withdrawals())


def _appended_match(campaign: Campaign, file: str | Path) -> tuple[str, str, int, list[int]]:
    """The appended file named by ``file`` (a SHA-256, a prefix of 8+ hex digits, or a path): its SHA-256,
    name, number of estimates and the ids of their rows."""
    from gpff.signals_io import file_checksum

    files = campaign.store.appended_files()
    text = str(file).strip().lower()
    is_hex = len(text) >= 8 and all(c in "0123456789abcdef" for c in text)
    if is_hex and not Path(file).is_file():
        matches = [f for f in files if f[0].startswith(text)]
        what = f"SHA-256 {text}"
    else:
        path = Path(file)
        if not path.is_file():
            raise CampaignError(
                f"--file {file!r} is neither the SHA-256 of an appended file (8 to 64 hex digits) nor a file"
            )
        sha = file_checksum(path)
        matches = [f for f in files if f[0] == sha]
        what = f"{path} (SHA-256 {sha})"
    if not matches:
        known = ", ".join(f"{f[0][:12]} ({f[1]}, {f[2]} estimate(s))" for f in files) or "none"
        raise CampaignError(f"no file {what} was appended to this campaign; appended files: {known}")
    if len(matches) > 1:
        raise CampaignError(f"SHA-256 prefix {text} names {len(matches)} appended files; give more digits")
    sha, name, n = matches[0]
    return sha, name, n, campaign.store.appended_file_ids(sha)


def _row_ids(name: str, ids: list[int], rows: tuple[int, int] | None) -> tuple[list[int], str]:
    """The estimate ids of the file's rows ``rows`` (1-based, inclusive; None: all) and how to name them."""
    if rows is None:
        return ids, "all rows"
    first, last = rows
    if not 1 <= first <= last <= len(ids):
        raise CampaignError(
            f"--rows {first}-{last} is outside {name}, whose estimates are rows 1-{len(ids)}; "
            "give FIRST-LAST with 1 <= FIRST <= LAST"
        )
    return ids[first - 1 : last], f"rows {first}-{last}"


def unappend_file(
    campaign: Campaign, file: str | Path, reason: str = "", *, rows: tuple[int, int] | None = None
) -> int:
    """Take back the estimates appended from one file, or some of its rows; returns their number.

    Parameters
    ----------
    campaign
        An open campaign.
    file
        The file's SHA-256 (64 hex digits, or a prefix of at least 8 that names
        one appended file), or the path of the file itself (its checksum is
        computed).
    reason
        Why, recorded in the store's history.
    rows
        ``(first, last)``: only the file's estimate rows first to last (1-based, inclusive, in
        the order of the file, the numbering of append's messages); None: all of them.

    The estimates are not deleted: one transaction records the withdrawal
    (time, file, rows, number, reason) and its estimate rows; from then on status,
    report and design no longer see them (and the kept status is computed
    again, the store's state having changed). A row is taken back once: a range
    overlapping rows already taken back is refused, naming them.
    """
    from datetime import UTC, datetime

    store = campaign.store
    sha, name, n, ids = _appended_match(campaign, file)
    if len(ids) != n:
        raise CampaignError(
            f"{store.path} is damaged: table appended_files records {n} estimate(s) of {name}, "
            f"table estimates holds {len(ids)}; see 'gpff campaign check'"
        )
    chosen, which = _row_ids(name, ids, rows)
    withdrawn, wanted = store.withdrawn_ids(), set(chosen)
    again = [k + 1 for k, i in enumerate(ids) if i in withdrawn and i in wanted]
    if again:
        shown = ", ".join(map(str, again[:8])) + (" …" if len(again) > 8 else "")
        what = "were already taken back" if len(again) == len(chosen) else f"include rows already taken back ({shown})"
        raise CampaignError(f"the estimates of {name} (SHA-256 {sha[:12]}…), {which}, {what}; nothing changed")
    at = datetime.now(UTC).isoformat(timespec="seconds")
    label = f"file {sha}" + ("" if rows is None else f" rows {rows[0]}-{rows[1]}")
    store.withdraw_estimates(chosen, label, sha, reason or "taken back with gpff campaign unappend", at)
    return len(chosen)

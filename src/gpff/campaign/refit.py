"""Refitting a large campaign's GPs: the hyperparameter search warm-started from the last fit, kept in the store.

Past :data:`gpff.campaign.engine.FIT_FROM_ROWS_LIMIT` estimates the GPs are fitted from the store's
per-position statistics (n_u distinct positions, whatever the number N of estimates), and the cost of a
refit is the hyperparameter search: L-BFGS-B on the exact log marginal likelihood (LML) from the initial
hyperparameters and from ``gp.n_restarts`` random points (:class:`gpff.gp.ParameterModel`). Estimates
appended during normal operation change the statistics a little at a time, so this module continues
the previous search instead of repeating it.

The rule
--------
Every fit from statistics is kept in the store (table ``derived``, a cache, no part of the record) with
the optimum of each of its starts and a summary of the data of the last *full* search (the distinct
positions, N and the number of withdrawn estimates). A refit is *warm* (:func:`warm_starts`) when

1. the fit's inputs are the same: GP configuration, domain, seed and gpff version;
2. the distinct positions are those of the last full search, bit for bit (a new position can open a
   basin of the LML that no start tracks);
3. no estimate was withdrawn since the last full search, and
4. N ≤ (1 + :data:`WARM_GROWTH`) · N_full: the data grew by at most 10 % since the last full search.

A warm refit starts each of the search's starts from the optimum it converged to in the previous fit,
instead of from the initial hyperparameters and the random points, and keeps the best. Why this finds
what a full search finds: the LML is a smooth function of the statistics (per-position means and
counts, the within-position sum of squares), which move by O(ΔN / N) when ΔN estimates are added to N;
near a nondegenerate maximum the maximiser moves continuously with them (implicit function theorem), so
each start's optimum is found again from where it was, in a few L-BFGS-B iterations rather than tens.
Conditions 2–4 bound the total change since the last full search, not the change per refit, so that
many small appends cannot drift away from what a full search would find: past them a full search is
made again (and becomes the reference of the next warm refits). The result of a warm refit is an LML
optimum to the optimiser's tolerance, the best of the tracked ones; a full search from the same data
finds the same one up to that tolerance (tests/gp, tests/campaign/test_scale.py). When the data are the
same as those of the kept fit (same statistics, e.g. a status after a request was written), each start
converges at once, in one or two evaluations.

Reproducibility: past the limit a design decision therefore depends on the kept fit (within the
optimiser's tolerance), not on the record alone; below it (every campaign of trials) nothing changes:
the GPs are fitted on the estimates by a full search, bit for bit as before.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any

import numpy as np

from gpff import __version__
from gpff.campaign.store import PositionStatistics

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign
    from gpff.gp import ParameterModel

__all__ = ["FIT_FORMAT", "WARM_GROWTH", "fit_inputs_digest", "refit", "statistics_digest", "warm_starts"]

#: A warm refit is allowed while the estimates have grown by at most this fraction since the last full search.
WARM_GROWTH = 0.1

#: Version of the kept fit's record; a record of another version is not used.
FIT_FORMAT = 1

#: Name of the kept fit in the store's table ``derived``.
KEPT_NAME = "gp-fit"


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def statistics_digest(stats: PositionStatistics) -> str:
    """SHA-256 of the statistics a fit depends on: positions, counts, Σθ and sums of squares, bit for bit."""
    return _digest(stats.positions, stats.counts, stats.sums, stats.sum_squares)


def fit_inputs_digest(campaign: Campaign) -> str:
    """SHA-256 of what a fit depends on besides the data: GP configuration, domain, seed, gpff version."""
    cfg = campaign.config
    text = repr((FIT_FORMAT, __version__, cfg.gp, cfg.domain, cfg.seed))
    return hashlib.sha256(text.encode()).hexdigest()


def _tag() -> str:
    return f"{KEPT_NAME}-{FIT_FORMAT}/gpff-{__version__}"


def warm_starts(
    record: dict[str, Any] | None, inputs: str, stats: PositionStatistics, withdrawn: int
) -> list[np.ndarray] | None:
    """The starts of a warm refit under the rule of this module, or None for a full search.

    Parameters
    ----------
    record
        The kept fit (see :func:`refit`), or None.
    inputs
        :func:`fit_inputs_digest` of the campaign.
    stats
        The statistics to fit.
    withdrawn
        Number of withdrawn estimates in the store.
    """
    if not isinstance(record, dict) or record.get("format") != FIT_FORMAT or record.get("inputs") != inputs:
        return None
    full = record.get("full")
    optima = record.get("optima")
    if not isinstance(full, dict) or not isinstance(optima, list):
        return None
    if full.get("positions") != _digest(stats.positions) or full.get("withdrawn") != withdrawn:
        return None
    n_full = full.get("n_total")
    if not isinstance(n_full, int) or n_full < 1 or stats.n_total > (1.0 + WARM_GROWTH) * n_full:
        return None
    try:
        starts = [np.array(o, dtype=float) for o in optima]
    except (TypeError, ValueError):
        return None
    if any(s.ndim != 2 or s.shape[0] < 1 or not np.all(np.isfinite(s)) for s in starts):
        return None
    return starts


def refit(campaign: Campaign, model: ParameterModel, stats: PositionStatistics) -> ParameterModel:
    """Fit ``model`` (hyperparameters optimised) from ``stats``, warm-started under the rule, and keep the fit.

    The kept fit is read from the campaign (this process) or its store, and written to both: to the
    store only when it can be written now (see :meth:`gpff.campaign.store.Store.keep_derived`).
    """
    from gpff.campaign.engine import repeated_measurements

    store = campaign.store
    inputs = fit_inputs_digest(campaign)
    withdrawn = store.withdrawn_count()
    record = campaign._kept_fit
    if record is None:
        kept = store.derived_latest(KEPT_NAME, _tag())
        record = kept if isinstance(kept, dict) else None
    starts = warm_starts(record, inputs, stats, withdrawn)
    if starts is not None and len(starts) != stats.sums.shape[1]:
        starts = None
    data = repeated_measurements(stats)
    try:
        model = model.fit_statistics(data, warm_start=starts)
    except ValueError:
        if starts is None:
            raise
        starts = None  # starts of another shape (e.g. a kernel of other hyperparameters): a full search
        model = model.fit_statistics(data)
    full = record["full"] if starts is not None and record is not None else None
    if full is None:
        full = {"positions": _digest(stats.positions), "n_total": stats.n_total, "withdrawn": withdrawn}
    new = {
        "format": FIT_FORMAT,
        "inputs": inputs,
        "data": statistics_digest(stats),
        "warm": starts is not None,
        "full": full,
        "optima": [o.tolist() for o in model.optima_],
    }
    campaign._kept_fit = new
    store.keep_derived(KEPT_NAME, _tag(), store.state(), new)
    return model

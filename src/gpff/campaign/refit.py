"""Refitting a large campaign's GPs: a fit kept in the store, reused while the statistics are the same.

Past :data:`gpff.campaign.engine.FIT_FROM_ROWS_LIMIT` estimates the GPs are fitted from the store's
per-position statistics (n_u distinct positions, whatever the number N of estimates), and a refit costs
the hyperparameter search: L-BFGS-B on the exact log marginal likelihood (LML) from the initial
hyperparameters and from ``gp.n_restarts`` seeded random points (:class:`gpff.gp.ParameterModel`).

The search is a deterministic function of the fit's inputs (GP configuration, domain, seed, gpff
version) and of the statistics (positions, counts, Σθ, sums of squares). Every fit from statistics is
therefore kept in the store (table ``derived``, a cache, no part of the record) with the SHA-256 of both
and the optimum each start converged to, and a refit whose inputs and statistics are those of the kept
fit, bit for bit, takes the kept optima instead of searching again
(``ParameterModel.fit_statistics(..., warm_start=optima, refine=False)``): the result is the search's,
bit for bit, at the cost of one likelihood evaluation per start. This is what a status, a report or a
decision computed after something other than estimates was recorded (a request written, a trial of a
position in progress), or in another process, finds. When the statistics changed (an append, a
withdrawal), the search runs in full.

Why not start the search from the previous optima when the data changed a little (a continuation)?
Measured on ``benchmarks/bench_continuous.py`` (10⁶ estimates at 100 positions, then two further files
of 1 % each): the full search's best optimum of the second parameter moved from a length scale of about
0.93 to one of about 3.0, while the starts continued from the previous optima stayed near 0.93, 2.9 nats
below the full search, with a posterior std 42 % different. A continuation is not guaranteed to find
what a full search finds, so it is not used here; ``ParameterModel``'s ``warm_start`` offers it to
callers that accept that.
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

__all__ = ["FIT_FORMAT", "fit_inputs_digest", "kept_optima", "refit", "statistics_digest"]

#: Version of the kept fit's record; a record of another version is not used.
FIT_FORMAT = 2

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


def kept_optima(record: dict[str, Any] | None, inputs: str, stats: PositionStatistics) -> list[np.ndarray] | None:
    """The kept fit's optima when it was made from these inputs and statistics, bit for bit; else None.

    Parameters
    ----------
    record
        The kept fit (see :func:`refit`), or None.
    inputs
        :func:`fit_inputs_digest` of the campaign.
    stats
        The statistics to fit.
    """
    if not isinstance(record, dict) or record.get("format") != FIT_FORMAT or record.get("inputs") != inputs:
        return None
    if record.get("data") != statistics_digest(stats):
        return None
    optima = record.get("optima")
    if not isinstance(optima, list) or len(optima) != stats.sums.shape[1]:
        return None
    try:
        starts = [np.array(o, dtype=float) for o in optima]
    except (TypeError, ValueError):
        return None
    if any(s.ndim != 2 or s.shape[0] < 1 or not np.all(np.isfinite(s)) for s in starts):
        return None
    return starts


def refit(campaign: Campaign, model: ParameterModel, stats: PositionStatistics) -> ParameterModel:
    """Fit ``model`` (hyperparameters optimised) from ``stats``: the kept fit if it is of these data, else a search.

    The kept fit is read from the campaign (this process) or its store; a new fit is kept in both, in the
    store only when it can be written now (see :meth:`gpff.campaign.store.Store.keep_derived`).
    """
    from gpff.campaign.engine import repeated_measurements

    store = campaign.store
    inputs = fit_inputs_digest(campaign)
    record = campaign._kept_fit
    if record is None:
        kept = store.derived_latest(KEPT_NAME, _tag())
        record = kept if isinstance(kept, dict) else None
    optima = kept_optima(record, inputs, stats)
    data = repeated_measurements(stats)
    if optima is not None:
        try:
            fitted = model.fit_statistics(data, warm_start=optima, refine=False)
            campaign._kept_fit = record
            return fitted
        except (ValueError, RuntimeError):  # optima of another shape or a damaged cache: search
            pass
    model = model.fit_statistics(data)
    new = {
        "format": FIT_FORMAT,
        "inputs": inputs,
        "data": statistics_digest(stats),
        "optima": [o.tolist() for o in model.optima_],
    }
    campaign._kept_fit = new
    store.keep_derived(KEPT_NAME, _tag(), store.state(), new)
    return model

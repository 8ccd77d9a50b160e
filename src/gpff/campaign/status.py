"""What a campaign reports: its status, kept in the store, and where its GPs extrapolate.

:func:`campaign_status` summarises a campaign (positions done, trials, next
position, whether it is finished and why, the GP hyperparameters, the
extrapolated regions). Computing it fits the GPs on the data; the result is
kept in the store (:meth:`~gpff.campaign.store.Store.keep_derived`) tagged with
the store's state, and while nothing was recorded since it is answered from
there: ``gpff campaign status`` of a finished campaign then imports neither
scikit-learn nor scipy nor python-control.

Extrapolated regions: far from every training position a GP falls back to its
prior, its mean tends to the prior mean and its std σ(p) grows, and the
feedforward computed there is extrapolated, not learned. A candidate p is
flagged for parameter l when

    σ_l(p) > EXTRAPOLATION_RATIO · s_l,

where s_l is the spread of that parameter's estimates (GP data): their range
max − min, or |mean| if they are all equal (e.g. one estimate). With the ratio
0.25 the posterior's ±2σ band (4σ wide) is wider there than the whole range the
data span.
"""

from __future__ import annotations

import builtins
import contextlib
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from gpff import __version__

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign

__all__ = [
    "EXTRAPOLATION_RATIO",
    "STATUS_FORMAT",
    "campaign_status",
    "compute_status",
    "extrapolated_regions",
    "spread",
]

#: Version of the status a store keeps; a kept status of another version (or gpff version) is recomputed.
STATUS_FORMAT = 3


def campaign_status(campaign: Campaign, *, keep: bool = True) -> dict[str, Any]:
    """The status of ``campaign`` (see :func:`compute_status`), from the store if it kept it at its current state.

    ``keep``: use and keep the status in the store; False for a campaign whose
    configuration is not the one its store records (e.g. changed in memory).
    """
    tag = f"status-{STATUS_FORMAT}/gpff-{__version__}"
    if keep:
        kept = campaign.store.derived("status", tag)
        if kept is not None:
            warn_again(kept["warnings"])
            return dict(kept["status"])
    state = campaign.store.state()
    cached = campaign.fit_warnings()  # a fit made earlier in this process warned then, not during the status
    with recorded_warnings() as fresh:
        status = compute_status(campaign)
    if keep:  # the kept status holds both, so that answering it from the store warns as the fit did
        notes = [*cached, *(n for n in fresh if n not in cached)]
        campaign.store.keep_derived("status", tag, state, {"status": status, "warnings": notes})
    warn_again(fresh)  # each warning once in this process
    return status


@contextlib.contextmanager
def recorded_warnings() -> Iterator[list[dict[str, str]]]:
    """Record every warning issued inside (none is shown) as ``{"category", "message"}`` notes, JSON-able.

    The notes fill the yielded list when the block ends; :func:`warn_again` issues them, under the
    caller's filters.
    """
    notes: list[dict[str, str]] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # every warning is kept; the caller's filters apply when they are issued
        try:
            yield notes
        finally:
            notes.extend({"category": w.category.__name__, "message": str(w.message)} for w in caught)


def warn_again(notes: Sequence[dict[str, str]]) -> None:
    """Issue the warnings a status computation gave (kept with it), so that a kept status warns as a computed one.

    The category is looked up by name — Python's warnings, gpff's campaign warning, scikit-learn's when it
    is loaded — and otherwise is a UserWarning of that name (the command line tells warnings by name);
    scikit-learn is not imported for it, as a kept status needs no fit.
    """
    for note in notes:
        name = str(note["category"])
        known = [getattr(builtins, name, None), getattr(sys.modules.get("sklearn.exceptions"), name, None)]
        if name == "CampaignWarning":
            from gpff.campaign.trials import CampaignWarning

            known.insert(0, CampaignWarning)
        found = next((c for c in known if isinstance(c, type) and issubclass(c, Warning)), None)
        category = found if found is not None else type(name, (UserWarning,), {})
        warnings.warn(str(note["message"]), category, stacklevel=2)


def compute_status(campaign: Campaign) -> dict[str, Any]:
    """The status of ``campaign``, computed (JSON-able; nothing is recorded).

    Returns
    -------
    dict
        ``positions_done`` (m, the positions whose trials are all recorded),
        ``trials``, ``next_position`` (m; None when finished),
        ``finished``, ``stop_reason`` (None, or the rule that holds: see
        :meth:`~gpff.campaign.engine.Campaign.stop_reason`),
        ``hyperparameters`` of the GPs on the current data,
        ``pending_requests``, ``parameter_names`` and ``extrapolation``
        (:func:`extrapolated_regions` over the candidates; None before any
        GP data).
    """
    from gpff.campaign.decisions import hyperparameters, jsonable

    current = campaign.next_decision()
    store = campaign.store
    decisions = store.decisions()
    model = campaign.parameter_model()
    stats = campaign.gp_statistics()  # past the limit: the extremes of the data, for their spread
    y = campaign.training_data()[1] if stats is None else np.vstack([stats.minimum.min(0), stats.maximum.max(0)])
    extrapolation = None
    if y.shape[0]:
        _, std = model.predict(campaign.candidates, return_std=True)
        extrapolation = extrapolated_regions(campaign.candidates, std, y, campaign.basis.names)
    status = {
        "positions_done": [d.position.tolist() for d in decisions[: campaign.completed_steps()]],
        "trials": store.trial_count(),
        "next_position": None if current is None else current.position.tolist(),
        "finished": current is None,
        "stop_reason": None if current is not None else campaign.stop_reason(),
        "hyperparameters": hyperparameters(model, campaign.basis.n_parameters),
        "pending_requests": [r.request_id for r in store.requests("pending")],
        "parameter_names": list(campaign.basis.names),
        "extrapolation": extrapolation,
    }
    return dict(jsonable(status))


#: A candidate is extrapolated for a parameter where its posterior std exceeds this fraction of the
#: spread of that parameter's data (0.25: the ±2σ band is wider than the range of the data).
EXTRAPOLATION_RATIO = 0.25


def spread(estimates: ArrayLike) -> float:
    """Spread of one parameter's estimates (n,): max − min, or |mean| if all are equal; 0.0 for none."""
    y = np.asarray(estimates, dtype=float).ravel()
    if y.size == 0:
        return 0.0
    width = float(np.max(y) - np.min(y))
    return width if width > 0.0 else abs(float(np.mean(y)))


def _runs(x: np.ndarray, flagged: np.ndarray) -> list[list[float]]:
    """[first, last] position of every run of consecutive flagged points of the sorted 1-D positions ``x``."""
    runs: list[list[float]] = []
    start = None
    for i, f in enumerate(flagged):
        if f and start is None:
            start = i
        if start is not None and (not f or i == flagged.size - 1):
            end = i if f else i - 1
            runs.append([float(x[start]), float(x[end])])
            start = None
    return runs


def extrapolated_regions(
    candidates: ArrayLike,
    std: ArrayLike,
    estimates: ArrayLike,
    names: Sequence[str],
    ratio: float = EXTRAPOLATION_RATIO,
) -> dict[str, Any]:
    """The extrapolated candidates of every parameter (plain data, JSON-ready).

    Parameters
    ----------
    candidates
        Candidate positions (n̄, d), m.
    std
        Posterior std at the candidates (n̄, nθ), each column in its parameter's unit.
    estimates
        The GP data (n, nθ).
    names
        Parameter names (nθ).
    ratio
        Flag where σ_l(p) > ``ratio`` × spread of parameter l's data.

    Returns
    -------
    dict
        ``ratio`` and ``parameters``: per parameter its ``name``, ``spread``
        s_l, ``threshold`` (ratio · s_l, the parameter's unit), ``flagged``
        (number of flagged candidates) of ``candidates`` (n̄), the flagged
        ``intervals`` ([first, last] positions of each run of consecutive
        flagged candidates, m; 1-D domains, else None), their bounding ``box``
        ([lower, upper] corner, m; None if none is flagged), and ``worst``:
        the candidate of largest σ_l / s_l with its ``position`` (m), ``std``
        and ``ratio`` (None where s_l = 0: nothing to compare with).
    """
    x = np.asarray(candidates, dtype=float)
    x = x.reshape(x.shape[0], -1)
    sd = np.asarray(std, dtype=float).reshape(x.shape[0], -1)
    y = np.asarray(estimates, dtype=float).reshape(-1, sd.shape[1])
    order = np.lexsort(x.T[::-1])  # sorted positions, so that 1-D runs are intervals
    x, sd = x[order], sd[order]
    out = []
    for l in range(sd.shape[1]):
        s = spread(y[:, l])
        worst = int(np.argmax(sd[:, l]))
        rel = sd[:, l] / s if s > 0.0 else np.zeros(x.shape[0])
        flagged = rel > ratio if s > 0.0 else np.zeros(x.shape[0], dtype=bool)
        out.append(
            {
                "name": str(names[l]),
                "spread": s,
                "threshold": ratio * s,
                "flagged": int(np.count_nonzero(flagged)),
                "candidates": int(x.shape[0]),
                "intervals": _runs(x[:, 0], flagged) if x.shape[1] == 1 else None,
                "box": [x[flagged].min(axis=0).tolist(), x[flagged].max(axis=0).tolist()] if flagged.any() else None,
                "worst": {
                    "position": x[worst].tolist(),
                    "std": float(sd[worst, l]),
                    "ratio": float(rel[worst]) if s > 0.0 else None,
                },
            }
        )
    return {"ratio": float(ratio), "parameters": out}

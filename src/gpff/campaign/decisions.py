"""Where a campaign learns next: its design decisions (docs/method.md 'Campaigns').

A decision is the position of one step of the campaign: listed (strategy
``"positions"``), given (``design.initial``), or chosen by mutual information
on the campaign's GPs, either all at once from the prior (``"a_priori_mi"``,
the article's Algorithm 1) or one at a time with the GPs refitted on the data
so far (``"sequential_mi"``). The MI design floors the GPs' measurement noise
itself (:data:`gpff.design.NOISE_FLOOR_RATIO`). Every decision records δ(p) over the
candidates, the gain ½ ln δ of its pick and the hyperparameters it used.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.store import DecisionRecord

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign
    from gpff.gp import ParameterModel

__all__ = ["POSITION_ATOL", "candidate_index", "compute_decision", "hyperparameters"]

Array = NDArray[np.float64]
#: Positions closer than this (m) count as the same candidate.
POSITION_ATOL = 1e-9


def hyperparameters(model: ParameterModel, n_parameters: int) -> dict[str, Any]:
    """Hyperparameters in use (JSON-able); ``optimized`` says whether they were fitted to data."""
    optimized = model.optimizer is not None and hasattr(model, "hyperparameters_")
    params: Any = [
        {"kernel": str(model.current_kernel(i)), "noise_variance": float(model.current_noise_variance(i))}
        for i in range(n_parameters)
    ]
    if hasattr(model, "hyperparameters_"):
        params = jsonable(model.hyperparameters_)
    return {"optimized": optimized, "parameters": params}


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON data (arrays become lists, anything else unknown its str)."""
    return json.loads(json.dumps(value, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))


def candidate_index(candidates: Array, position: ArrayLike) -> int | None:
    """Index of the candidate (n̄, d) within POSITION_ATOL of ``position`` (m), None if off the grid."""
    dist = np.max(np.abs(candidates - np.asarray(position, dtype=float).reshape(1, -1)), axis=1)
    idx = int(np.argmin(dist))
    return idx if float(dist[idx]) <= POSITION_ATOL else None


def compute_decision(campaign: Campaign, step: int) -> DecisionRecord:
    """The decision of ``step``, the next one not recorded, computed from the campaign's store (not recorded)."""
    design = campaign.config.design
    if design.strategy == "positions":
        pos = np.array(design.positions[step])
        return DecisionRecord(step, pos, candidate_index(campaign.candidates, pos), "positions", None, None, {})
    if step < len(design.initial):
        pos = np.array(design.initial[step])
        index = candidate_index(campaign.candidates, pos)
        return DecisionRecord(step, pos, index, f"{design.strategy}:initial", None, None, {})
    if design.strategy == "a_priori_mi":
        return _a_priori(campaign, step)
    return _sequential(campaign, step)


def _initial_indices(campaign: Campaign) -> list[int]:
    idx = [candidate_index(campaign.candidates, p) for p in campaign.config.design.initial]
    if any(i is None for i in idx):
        from gpff.campaign.engine import CampaignError

        raise CampaignError("design.initial positions must lie on the candidate grid for MI designs")
    return [int(i) for i in idx]  # type: ignore[arg-type]


def _a_priori(campaign: Campaign, step: int) -> DecisionRecord:
    """Step ``step`` of the a-priori MI design over the prior GPs (all picks computed, one returned)."""
    from gpff.design import a_priori_design

    cfg = campaign.config
    model = campaign._prior_model()
    initial = _initial_indices(campaign)
    n_new = cfg.stop.n_positions - len(initial)
    plan = a_priori_design(model, campaign.candidates, n_new, initial, list(cfg.design.parameters))
    k = step - len(initial)
    idx = int(plan.indices[step])
    return DecisionRecord(
        step,
        campaign.candidates[idx],
        idx,
        "a_priori_mi",
        plan.result.deltas[k],
        float(plan.result.gains[k]),
        hyperparameters(model, campaign.basis.n_parameters),
    )


def _sequential(campaign: Campaign, step: int) -> DecisionRecord:
    """One sequential MI step with the GPs refitted on the campaign's data."""
    from gpff.design import sequential_step

    model = campaign.parameter_model()
    x = campaign.training_positions()
    params = list(campaign.config.design.parameters)
    # measured positions on the grid form the selected set; any others (estimates appended from
    # normal operation) are conditioned on
    res = sequential_step(model, campaign.candidates, x, params, atol=POSITION_ATOL)
    idx = int(res.new_indices[0])
    hyper = hyperparameters(model, campaign.basis.n_parameters)
    return DecisionRecord(
        step, campaign.candidates[idx], idx, "sequential_mi", res.deltas[0], float(res.gains[0]), hyper
    )

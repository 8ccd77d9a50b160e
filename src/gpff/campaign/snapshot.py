"""What a campaign's report shows, read from the campaign into plain data (SI units).

:func:`campaign_snapshot` reads a :class:`~gpff.campaign.engine.Campaign` (its
store and configuration, read only) into a :class:`CampaignSnapshot`, which
:func:`gpff.campaign.report.render_campaign_report` draws; the rendering never
touches the engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from gpff.report.figures import format_position

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign

__all__ = ["CampaignSnapshot", "StepView", "campaign_snapshot"]

Array = NDArray[np.float64]

#: Unit positions are shown in (the article's).
POSITION_UNIT = "mm"
#: A 1-D posterior is drawn on at least this many points (a coarse candidate grid would look jagged).
MIN_BAND_POINTS = 201


@dataclass(frozen=True)
class StepView:
    """One position of the campaign as the report shows it.

    Attributes
    ----------
    step : int
        0-based step (shown 1-based).
    position : ndarray, shape (d,)
        Position, m.
    strategy : str
        How it was chosen (``"sequential_mi"``, ``"sequential_mi:initial"``, …).
    candidate_index : int or None
        Index into the candidates, None if off-grid.
    deltas : ndarray, shape (n̄,), or None
        δ(p) over the candidates before this pick (NaN at earlier picks); None
        for given positions.
    gain : float or None
        ½ ln δ of the pick, nats.
    hyperparameters : dict
        The GP hyperparameters the decision used (``{}`` for given positions).
    error_2norms : ndarray, shape (n_k,)
        ‖e‖₂ of every recorded trial, m.
    thetas : ndarray, shape (n_k + 1, nθ)
        θ before the first trial, then after each trial.
    """

    step: int
    position: Array
    strategy: str
    candidate_index: int | None
    deltas: Array | None
    gain: float | None
    hyperparameters: dict[str, Any]
    error_2norms: Array
    thetas: Array

    @property
    def given(self) -> bool:
        """True if the position was given (initial or listed), not chosen by MI."""
        return self.deltas is None and (self.strategy == "positions" or self.strategy.endswith(":initial"))


@dataclass(frozen=True)
class CampaignSnapshot:
    """Everything the report shows, as plain data (SI units).

    Attributes
    ----------
    title : str
        Page title.
    summary : tuple of (str, str)
        Configuration essentials and progress, as table rows.
    names : tuple of str
        Parameter names with unit (nθ).
    design_parameters : tuple of int
        Parameters whose GPs drive the design.
    domain : ndarray, shape (d, 2)
        ``[lower, upper]`` per position axis, m.
    candidates : ndarray, shape (n̄, d)
        Candidate positions, m.
    trials_per_position : int
        Trials per position.
    data_trials : (int, int)
        1-based first and last trial whose θ becomes GP data.
    steps : tuple of StepView
        Every decided position, in order (the last may be in progress).
    completed_steps : int
        Positions whose trials are all recorded.
    finished : bool
        Whether the stopping rule holds.
    train_x : ndarray, shape (n, d)
        GP training positions, m.
    train_y : ndarray, shape (n, nθ)
        GP training estimates.
    train_means : bool
        True past :data:`gpff.campaign.engine.FIT_FROM_ROWS_LIMIT` estimates: then ``train_x`` holds
        each distinct position once and ``train_y`` the mean of its estimates (read from the store's
        statistics, no estimate decoded).
    query : ndarray, shape (n_q, d)
        Positions of the posterior below, m.
    mean, std : ndarray, shape (n_q, nθ), or None
        GP posterior at ``query`` (None before any data).
    hyperparameters : dict
        Hyperparameters of the current GP model.
    extrapolation : dict or None
        Where each parameter's posterior std is large against the spread of
        its data, over the candidates
        (:func:`gpff.campaign.status.extrapolated_regions`); None before any data.
    """

    title: str
    summary: tuple[tuple[str, str], ...]
    names: tuple[str, ...]
    design_parameters: tuple[int, ...]
    domain: Array
    candidates: Array
    trials_per_position: int
    data_trials: tuple[int, int]
    steps: tuple[StepView, ...]
    completed_steps: int
    finished: bool
    train_x: Array
    train_y: Array
    query: Array
    mean: Array | None
    std: Array | None
    hyperparameters: dict[str, Any]
    extrapolation: dict[str, Any] | None = None
    train_means: bool = False

    @property
    def dim(self) -> int:
        """Number of position coordinates d."""
        return int(self.domain.shape[0])

    @property
    def trials(self) -> int:
        """Trials recorded."""
        return int(sum(s.error_2norms.size for s in self.steps))


# -- reading the campaign ----------------------------------------------------------------------
def campaign_snapshot(campaign: Campaign) -> CampaignSnapshot:
    """Read what the report shows from a campaign (nothing is written to its store).

    Parameters
    ----------
    campaign
        An open campaign, finished, unfinished or just initialised.
    """
    cfg = campaign.config
    store = campaign.store
    names = tuple(campaign.basis.names)
    steps = tuple(_step_view(d, store.trials(d.step), len(names)) for d in store.decisions())
    status = campaign.status()
    stats = campaign.gp_statistics()
    if stats is None:
        train_x, train_y = campaign.training_data()
        n_estimates = train_x.shape[0]
    else:  # past FIT_FROM_ROWS_LIMIT: each distinct position once, with the mean of its estimates (none decoded)
        train_x, train_y, n_estimates = stats.positions, stats.means, stats.n_total
    domain = np.column_stack([cfg.domain.lower, cfg.domain.upper]).astype(float)
    candidates = np.asarray(campaign.candidates, dtype=float)
    query = _query_positions(candidates, domain)
    mean = std = None
    if train_x.shape[0]:
        mean, std = campaign.parameter_model().predict(query, return_std=True)
    n_operation = store.operation_count()
    completed = campaign.completed_steps()
    summary = _summary_rows(campaign, status, steps, completed, n_estimates, n_operation)
    return CampaignSnapshot(
        title=f"gpff campaign report: {Path(campaign.directory).resolve().name}",
        summary=tuple(summary),
        names=names,
        design_parameters=tuple(cfg.design.parameters),
        domain=domain,
        candidates=candidates,
        trials_per_position=cfg.ilc.trials,
        data_trials=(cfg.ilc.data_first, cfg.ilc.data_last),
        steps=steps,
        completed_steps=completed,
        finished=bool(status["finished"]),
        train_x=train_x,
        train_y=train_y,
        train_means=stats is not None,
        query=query,
        mean=mean,
        std=std,
        hyperparameters=status["hyperparameters"],
        extrapolation=status.get("extrapolation"),
    )


def _step_view(decision: Any, trials: list[Any], n_theta: int) -> StepView:
    errors = np.array([t.error_2norm for t in trials], dtype=float)
    thetas = np.array([trials[0].theta_before] + [t.theta_after for t in trials]) if trials else np.zeros((1, n_theta))
    return StepView(
        decision.step,
        np.asarray(decision.position, dtype=float),
        decision.strategy,
        decision.candidate_index,
        decision.deltas,
        decision.gain,
        dict(decision.hyperparameters),
        errors,
        thetas,
    )


def _query_positions(candidates: Array, domain: Array) -> Array:
    """Where to draw the posterior: the candidates (densified in 1-D if the grid is coarse)."""
    if candidates.shape[1] == 1 and candidates.shape[0] < MIN_BAND_POINTS:
        dense = np.linspace(domain[0, 0], domain[0, 1], MIN_BAND_POINTS)
        return np.union1d(dense, candidates[:, 0]).reshape(-1, 1)
    return candidates


def _data_trials(first: int, last: int) -> str:
    if first == last:
        return f"θ after trial {first} becomes GP data"
    return f"θ after trials {first}–{last} become GP data"


def _mm_range(lo: float, hi: float) -> str:
    return f"[{lo * 1e3:.4g}, {hi * 1e3:.4g}] mm"


def _summary_rows(
    campaign: Campaign,
    status: dict[str, Any],
    steps: tuple[StepView, ...],
    completed: int,
    n_estimates: int,
    n_operation: int,
) -> list[tuple[str, str]]:
    cfg = campaign.config
    names = campaign.basis.names
    machine = cfg.machine.describe()
    dom = cfg.domain
    domain = "; ".join(
        f"axis {i + 1}: {_mm_range(lo, hi)}, step {st * 1e3:.4g} mm"
        for i, (lo, hi, st) in enumerate(zip(dom.lower, dom.upper, dom.step))
    )
    stop = f"after {cfg.stop.n_positions} positions"
    if cfg.design.strategy == "positions":
        stop += f" (or when the {len(cfg.design.positions)} listed positions are done)"
    if cfg.stop.std_tolerance is not None:
        stop += f", or when the posterior std of the design GP(s) is below {cfg.stop.std_tolerance:.3g} everywhere"
    in_progress = len(steps) - completed
    done = f"{completed} of {cfg.stop.n_positions}" + (" (+1 in progress)" if in_progress else "")
    nxt = status.get("next_position")
    estimates = str(n_estimates) + (f" ({n_operation} from normal operation)" if n_operation else "")
    return [
        ("campaign directory", str(campaign.directory)),
        ("machine", machine),
        ("reference", _reference_line(cfg.reference)),
        ("basis (parameters)", ", ".join(names)),
        ("design strategy", cfg.design.strategy),
        ("design driven by", ", ".join(names[i] for i in cfg.design.parameters)),
        ("trials per position", f"{cfg.ilc.trials} ({_data_trials(cfg.ilc.data_first, cfg.ilc.data_last)})"),
        ("domain", f"{domain} ({len(campaign.candidates)} candidates)"),
        ("stopping rule", stop),
        ("positions done", done),
        ("trials", str(status["trials"])),
        ("GP estimates", estimates),
        ("finished", "yes" if status["finished"] else "no"),
        ("next position", "—" if nxt is None else format_position(nxt, POSITION_UNIT)),
    ]


def _reference_line(ref: Any) -> str:
    """``fourth_order, 0.5 mm, ts = 0.001 s``; several axes: ``fifth_order, x 7.5 mm, y 21.3 mm, ts = …``."""
    distances = ref.per_axis("distance")
    if len(distances) == 1:
        moves = f"{distances[0] * 1e3:.4g} mm"
    else:
        moves = ", ".join(f"{name} {d * 1e3:.4g} mm" for name, d in zip(ref.axis_names, distances))
    return f"{ref.kind}, {moves}, ts = {ref.ts:.3g} s"

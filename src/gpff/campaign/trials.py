"""The trials of a campaign: planning the next trial at the current position, and committing a measured one.

A trial's plan (:class:`TrialPlan`) is computed from the store alone; a measured
trial, its ILC update (model based or data driven) and, after the last trial of
a position, the position's GP estimates are committed in one transaction (see
:mod:`gpff.campaign.engine`, which mixes these methods into
:class:`~gpff.campaign.engine.Campaign` and re-exports every public name here).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign.store import DecisionRecord, EstimateRecord, TrialRecord
from gpff.validation import finite_array

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.config import CampaignConfig
    from gpff.campaign.store import Store
    from gpff.machines.base import Machine

__all__ = ["CampaignError", "CampaignWarning", "TrialPlan"]

Array = NDArray[np.float64]
#: Characters of the campaign id that prefix its request ids (32 random bits: two campaigns
#: sharing an outbox clash with probability ~1e-9).
TAG_LENGTH = 8


class CampaignError(ValueError):
    """A campaign operation cannot proceed (bad measurement, nothing requested …)."""


class CampaignWarning(UserWarning):
    """A campaign operation succeeded, but its input looks suspicious (e.g. an all-zero error)."""


@dataclass(frozen=True)
class TrialPlan:
    """The next trial to run: where, with which feedforward."""

    step: int
    trial: int
    position: Array  # (d,), m
    theta_before: Array  # (nθ,)
    reference: Array  # (N,) for one axis, (N, n_axes) for several, m
    feedforward: Array  # same shape as reference, N
    campaign_tag: str = ""  # short campaign id, "" for a store written before campaign ids

    @property
    def request_id(self) -> str:
        """Identifier of this trial in request/measurement files: ``<tag>-s<step>-t<trial>``."""
        trial = f"s{self.step:03d}-t{self.trial:02d}"
        return f"{self.campaign_tag}-{trial}" if self.campaign_tag else trial


class _Trials:
    """Planning, recording and running the trials of a campaign (mixed into the Campaign, whose state it uses)."""

    if TYPE_CHECKING:  # pragma: no cover
        store: Store

        @property
        def config(self) -> CampaignConfig: ...

        @property
        def reference_signal(self) -> Array: ...

        @property
        def basis(self) -> Any: ...

        @property
        def psi(self) -> Array: ...

        @property
        def jpsi(self) -> Array: ...

        @property
        def campaign_id(self) -> str | None: ...

        def finished(self) -> bool: ...

        def decide(self, step: int) -> DecisionRecord: ...

    # -- trials -----------------------------------------------------------------------------------
    def _current_decision(self, *, record: bool) -> DecisionRecord | None:
        """The position whose trials come next: the unfinished last step, else a new decision (None: finished)."""
        decisions = self.store.decisions()
        if decisions and self.store.trials_per_step().get(decisions[-1].step, 0) < self.config.ilc.trials:
            return decisions[-1]
        if self.finished():
            return None
        decision = self.decide(len(decisions))
        if record:
            self.store.add_decision(decision)
        return decision

    def next_decision(self) -> DecisionRecord | None:
        """The decision whose trials come next, without recording it; None when finished."""
        return self._current_decision(record=False)

    def next_trial(self) -> TrialPlan | None:
        """The next trial to run (recording its position's decision), or None when finished."""
        planned = self.plan_next_trial()
        if planned is None:
            return None
        plan, new_decision = planned
        if new_decision is not None:
            self.store.add_decision(new_decision)
        return plan

    def plan_next_trial(self) -> tuple[TrialPlan, DecisionRecord | None] | None:
        """The next trial to run and the decision to record with it (None if recorded already); nothing recorded.

        None when finished. A caller that writes something for the trial (a
        request file) records the decision with it, in one transaction.
        """
        from gpff.ilc import is_diverging

        decision = self._current_decision(record=False)
        if decision is None:
            return None
        new = None if decision.step < self.store.decision_count() else decision
        trials = self.store.trials(decision.step)
        norms = [t.error_2norm for t in trials]
        if is_diverging(norms):
            raise CampaignError(
                f"ILC diverges at position {decision.position.tolist()} m: error 2-norm over the last trials "
                f"{', '.join(f'{x:.3g}' for x in norms[-4:])} m; no further trial is planned there. Increase ilc.wf "
                "or use a model SĜ closer to the machine at this position, then start a new campaign."
            )
        theta = trials[-1].theta_after if trials else np.zeros(self.basis.n_parameters)
        tag = (self.campaign_id or "")[:TAG_LENGTH]
        plan = TrialPlan(
            decision.step, len(trials), decision.position, theta, self.reference_signal, self.psi @ theta, tag
        )
        return plan, new

    def record(
        self,
        plan: TrialPlan,
        error: ArrayLike,
        *,
        source: str = "machine",
        file_sha256: str | None = None,
        request_done: str | None = None,
    ) -> TrialRecord:
        """Commit a measured trial (and, after the last trial of a position, its GP data).

        ``error``: the measured error, the shape of ``plan.reference`` ((N,) or (N, n_axes)), m;
        its 2-norm and peak are taken over every axis.
        """
        # C order: a file reader may hand over (N, n_axes) in Fortran order, whose norm would sum in another order
        e = np.ascontiguousarray(finite_array(error, "error", ndim=(1, 2)))
        if e.shape != plan.reference.shape:
            if e.shape[0] != plan.reference.shape[0]:
                raise CampaignError(f"measured error has {e.shape[0]} samples, the trial {plan.reference.shape[0]}")
            raise CampaignError(f"measured error has shape {e.shape}, the trial's signals {plan.reference.shape}")
        theta_after = self._theta_after(plan, e)
        self._check_theta(plan, theta_after, float(np.max(np.abs(e))))
        rec = TrialRecord(
            plan.step,
            plan.trial,
            plan.position,
            plan.theta_before,
            theta_after,
            plan.feedforward,
            e,
            float(np.linalg.norm(e)),
            float(np.max(np.abs(e))),
            source,
        )
        with self.store.transaction():
            self.store.add_trial(rec, file_sha256)
            if request_done is not None:
                self.store.mark_request_done(request_done)
            if plan.trial + 1 == self.config.ilc.trials:
                self.store.add_estimates(self._estimates(plan.step, plan.position, theta_after))
        return rec

    def _check_theta(self, plan: TrialPlan, theta: Array, peak: float) -> None:
        """Refuse a trial whose updated θ the GPs could not hold: beyond gpff.gp.MAX_ABS_ESTIMATE, or nonzero but tiny.

        θ after the trial is stored, feeds the next trial and (for the data trials) becomes GP
        data, which the GP squares: it must be zero or within [MIN_ABS_ESTIMATE, MAX_ABS_ESTIMATE].
        """
        from gpff.campaign.appended import MIN_ABS_ESTIMATE
        from gpff.validation import MAX_ABS_ESTIMATE

        mag = np.abs(theta)
        bad = np.flatnonzero(~np.isfinite(theta) | (mag > MAX_ABS_ESTIMATE) | ((mag > 0) & (mag < MIN_ABS_ESTIMATE)))
        if bad.size:
            col = int(bad[0])
            raise CampaignError(
                f"trial {plan.trial + 1} at position {np.round(plan.position, 12).tolist()} m: its ILC update "
                f"gives {self.basis.names[col]} = {theta[col]:.4g}, outside what the Gaussian process can hold "
                f"(0 or |θ| in [{MIN_ABS_ESTIMATE:g}, {MAX_ABS_ESTIMATE:g}]); the measured error (peak "
                f"{peak:.4g} m) is not in the declared unit, or the ILC diverged (reduce ilc.we or check the "
                "model); nothing was recorded"
            )

    def _theta_after(self, plan: TrialPlan, error: Array) -> Array:
        """The ILC update after a trial: model based, or data driven from this position's trials."""
        from gpff.ilc import update
        from gpff.ilc.datadriven import data_driven_update

        ilc = self.config.ilc
        if ilc.update == "model":
            return update(plan.theta_before, error, self.jpsi, self.psi, ilc.we, ilc.wf, names=self.basis.names)
        past = self.store.trials(plan.step)
        thetas = np.array([t.theta_before for t in past] + [plan.theta_before])
        errors = np.array([t.error for t in past] + [error])
        return data_driven_update(
            thetas, errors, self.jpsi, self.psi, ilc.we, ilc.wf, probe=ilc.probe, names=self.basis.names
        )

    def _estimates(self, step: int, position: Array, last_theta: Array) -> list[EstimateRecord]:
        ilc = self.config.ilc
        thetas = [t.theta_after for t in self.store.trials(step)] + [last_theta]
        return [EstimateRecord(step, position, thetas[k - 1], "ilc") for k in range(ilc.data_first, ilc.data_last + 1)]

    def run(self, machine: Machine, progress: Callable[[TrialPlan, TrialRecord], None] | None = None) -> None:
        """Run trials on ``machine`` until the stopping rule holds.

        The machine is checked against the :class:`~gpff.machines.Machine` protocol before the first
        trial, and every answer against the planned reference (:func:`gpff.machines.base.measured_error`);
        an error raised inside the machine is re-raised naming the step, trial and position.
        """
        from gpff.machines.base import check_machine, machine_failure, measured_error

        check_machine(machine)
        while (plan := self.next_trial()) is not None:
            where = [float(f"{x:.9g}") for x in plan.position]
            context = f"step {plan.step + 1}, trial {plan.trial + 1} of {self.config.ilc.trials} at position {where} m"
            try:
                trial = machine.run_trial(plan.position, plan.reference, plan.feedforward)
            except Exception as exc:
                raise machine_failure(exc, f"the machine failed in {context}") from exc
            rec = self.record(plan, measured_error(trial, plan.reference.shape, context))
            if progress is not None:
                progress(plan, rec)

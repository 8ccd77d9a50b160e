"""The file-exchange workflow of a campaign: a real machine's trials as request and measurement files.

A real machine runs its trials on its real-time target. ``gpff campaign next``
writes the request of the campaign's next trial into the outbox
(:meth:`FileExchange.next_request`); the engineer runs it and drops the
measured file into the inbox; ``gpff campaign ingest`` takes it
(:meth:`FileExchange.ingest`) and records the trial through
:meth:`gpff.campaign.engine.Campaign.record`. The files are written and read by
the campaign's :class:`~gpff.machines.file_exchange.FileExchangeMachine`.

This module is the only place a measurement is checked against the campaign's
plan: the trial the store plans (:meth:`~gpff.campaign.engine.Campaign.next_trial`),
never the request file in the outbox, which may have been edited or deleted.
Checked, in order: the file answers the pending request (request id, whose
prefix is the campaign's id); if the trial's request file is in the outbox, it
holds exactly the plan (a measurement of an edited request is refused); the
measurement's campaign id (if echoed), configured error unit
(``machine.error_unit``), sampling time and number of samples are the plan's;
and its peak |error| (over every axis) is at most ``--max-error`` (this file
only), else ``machine.max_error``, else ``reference.distance`` (the longest
axis' distance for several axes). A multi-axis campaign's requests and
measurements hold (N, n_axes) signals with the axes named by ``reference.axes``.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from gpff.campaign.engine import TAG_LENGTH, CampaignError, CampaignWarning, TrialPlan
from gpff.campaign.store import RequestRecord, StoreError, TrialRecord
from gpff.validation import positive_scalar

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign
    from gpff.machines.file_exchange import FileExchangeMachine
    from gpff.signals_io import TrialRequest

__all__ = ["FileExchange", "KIND", "MAX_ERROR_PER_DISTANCE", "check_request_file", "serves"]

#: ``--max-error`` may be at most this multiple of ``reference.distance``: a servo error a thousand times
#: the move itself is no tracking error but a unit or scaling mistake, and the ILC update learned from it
#: (θ moves in proportion to the error) would put estimates into the GP data that no later fit can hold.
MAX_ERROR_PER_DISTANCE = 1e3

#: The ``[machine] kind`` whose trials this workflow exchanges through files.
KIND = "file-exchange"


def serves(config: Any) -> bool:
    """True if the campaign configuration's machine is reached through files (this workflow)."""
    return bool(config.machine.kind == KIND)


class FileExchange:
    """The next request and the ingest of a measurement, for one campaign and its file-exchange machine.

    Build it with :meth:`of`; :meth:`gpff.campaign.engine.Campaign.next_request`
    and :meth:`~gpff.campaign.engine.Campaign.ingest` do.
    """

    def __init__(self, campaign: Campaign, machine: FileExchangeMachine) -> None:
        from gpff.machines.registry import FileExchangeMachineConfig

        settings = campaign.config.machine
        if not isinstance(settings, FileExchangeMachineConfig):  # pragma: no cover - `of` checks the kind
            raise CampaignError(f"[machine] kind = {settings.kind!r} takes no measurement files")
        self.campaign = campaign
        self.machine = machine
        #: The ``[machine]`` table (outbox, inbox, format, error_unit, max_error).
        self.settings = settings

    @classmethod
    def of(cls, campaign: Campaign, refusal: str) -> FileExchange:
        """The workflow of ``campaign``; ``refusal`` says what to do instead if its machine takes no files."""
        from gpff.machines.file_exchange import FileExchangeMachine

        if not serves(campaign.config):
            raise CampaignError(f"this campaign's machine is simulated; {refusal}")
        try:
            machine = campaign.machine()  # makes the outbox and inbox if missing
        except OSError as exc:
            settings = campaign.config.machine
            outbox, inbox = getattr(settings, "outbox", "?"), getattr(settings, "inbox", "?")
            raise CampaignError(
                f"the exchange folders machine.outbox = {str(outbox)!r} and machine.inbox = "
                f"{str(inbox)!r} (relative to {campaign.directory}) cannot be used: "
                f"{exc.strerror or exc} ({exc.filename}); nothing was recorded"
            ) from None
        if not isinstance(machine, FileExchangeMachine):  # pragma: no cover - the factory builds one for KIND
            raise CampaignError(f"[machine] kind = {KIND!r} built a {type(machine).__name__}; {refusal}")
        return cls(campaign, machine)

    def planned_request(self, plan: TrialPlan) -> TrialRequest:
        """The request of ``plan`` as the machine writes it (its ts, axes and the campaign id)."""
        return self.machine.trial_request(plan.position, plan.reference, plan.feedforward, plan.request_id)

    def next_request(self) -> Path | None:
        """Write (or re-point to) the request file of the next trial; None when finished.

        An existing file of the trial's request id is returned only if it holds
        exactly the campaign's plan for the trial; otherwise it is refused. The
        request file is written first (atomically), then the trial's decision
        and request are recorded in one transaction: a request that cannot be
        written (``machine.outbox`` missing, not a folder, not writable)
        changes nothing in the store, and a file written by a command that
        failed later is removed again.
        """
        store = self.campaign.store
        pending = store.requests("pending")
        planned = self.campaign.plan_next_trial()
        if planned is None:
            return None
        plan, decision = planned
        if pending and pending[0].request_id != plan.request_id:  # pragma: no cover - store invariant
            raise StoreError(f"pending request {pending[0].request_id!r} is not the campaign's next trial")
        path = self.machine.find_request(plan.request_id)
        written = path is None
        if path is None:  # first time, or deleted since: (re)write it
            path = self._write_request(plan)
        else:  # a request file exists (maybe written by a process killed before it recorded it)
            check_request_file(path, self.planned_request(plan))
        try:
            with store.transaction():
                if decision is not None:
                    store.add_decision(decision)
                if not pending:
                    store.add_request(RequestRecord(plan.request_id, plan.step, plan.trial, str(path), "pending"))
        except BaseException:
            if written and not pending:  # no record names this file: take it back
                Path(path).unlink(missing_ok=True)
            raise
        return Path(path)

    def _write_request(self, plan: TrialPlan) -> Path:
        """Write the request of ``plan`` into the outbox; a failure names machine.outbox, not a temporary file."""
        outbox = self.machine.outbox
        if not outbox.is_dir():
            what = "is not a folder" if outbox.exists() else "does not exist"
            raise CampaignError(
                f"machine.outbox = {str(outbox)!r} {what}, so the request of trial {plan.request_id!r} was not "
                "written and nothing was recorded: create the folder (or fix machine.outbox) and run "
                "'gpff campaign next' again"
            )
        try:
            return Path(self.machine.request(plan.position, plan.reference, plan.feedforward, plan.request_id))
        except OSError as exc:
            raise CampaignError(
                f"cannot write the request of trial {plan.request_id!r} into machine.outbox = {str(outbox)!r} "
                f"({exc.strerror or type(exc).__name__}); nothing was recorded: make the folder writable "
                "and run 'gpff campaign next' again"
            ) from None

    def ingest(self, path: str | Path, max_error: float | None = None) -> TrialRecord:
        """Take a measured trial file: check it fully against the plan, then commit it (or change nothing).

        See the module docstring for the checks; ``max_error`` (m) bounds the
        peak |error| of this file only, instead of ``machine.max_error``. Warns
        (:class:`~gpff.campaign.engine.CampaignWarning`) if the error is
        identically zero.
        """
        from gpff.signals_io import file_checksum, peek_request_id, read_measurement

        if max_error is not None:
            try:
                max_error = positive_scalar(max_error, "max_error")
            except ValueError:
                raise CampaignError(
                    f"--max-error must be a positive, finite number of metres, got {max_error!r}"
                ) from None
            ceiling = MAX_ERROR_PER_DISTANCE * self.campaign.config.reference.longest_distance
            if max_error > ceiling:
                raise CampaignError(
                    f"--max-error = {max_error:g} m is more than {MAX_ERROR_PER_DISTANCE:g} x reference.distance "
                    f"= {ceiling:g} m: an error that large is a unit or scaling mistake, not a servo error; "
                    "check the file's unit (machine.error_unit) instead"
                )
        path = Path(path)
        if not path.is_file():
            raise CampaignError(f"measurement file {path} " + ("is not a file" if path.exists() else "does not exist"))
        campaign = self.campaign
        sha = file_checksum(path)
        if campaign.store.has_file(sha):
            raise CampaignError(f"{path} was already ingested")
        request_id = peek_request_id(path)
        self._check_requested(path, request_id)
        plan = campaign.next_trial()
        if plan is None or plan.request_id != request_id:  # pragma: no cover - store invariant
            raise CampaignError(f"request {request_id!r} is not the campaign's next trial")
        expected = self.planned_request(plan)
        request = self.machine.find_request(plan.request_id)
        if request is not None:  # the machine may have run the request as edited, not as planned
            check_request_file(
                request,
                expected,
                fix=f"{path} may answer the edited request, so it was not "
                "ingested: remove the request, run 'gpff campaign next' and run the trial again",
            )
        measurement = read_measurement(path, expected, expected_unit=self.settings.error_unit)
        self._check_plausible(path, measurement.error, max_error)
        rec = campaign.record(plan, measurement.error, source="file", file_sha256=sha, request_done=request_id)
        if rec.error_peak == 0.0:
            warnings.warn(
                f"{path}: the measured error is identically zero, so this trial left θ unchanged; "
                "was the right signal logged?",
                CampaignWarning,
                stacklevel=3,
            )
        return rec

    def _check_requested(self, path: Path, request_id: str) -> None:
        """The file must answer the pending request."""
        store = self.campaign.store
        if request_id in {r.request_id for r in store.requests("pending")}:
            return
        done = {r.request_id for r in store.requests("done")}
        own = (self.campaign.campaign_id or "")[:TAG_LENGTH]
        tag, sep, _ = request_id.rpartition("-s")
        if request_id not in done and sep and tag and tag != own:
            # request ids are "<campaign tag>-s<step>-t<trial>": another tag is another campaign's trial
            raise CampaignError(
                f"{path}: measurement for trial {request_id!r}, which belongs to campaign {tag!r}, "
                f"not this one ({own or 'no id'!r}): ingest it into the campaign that requested it"
            )
        why = "was already ingested" if request_id in done else "was never requested (run 'gpff campaign next')"
        raise CampaignError(f"{path}: measurement for trial {request_id!r}, which {why}")

    def _check_plausible(self, path: Path, error: NDArray[np.float64], max_error: float | None = None) -> None:
        """Refuse a peak |error| above ``max_error``, else machine.max_error (m; default reference.distance)."""
        cfg = self.campaign.config
        machine = self.settings
        if max_error is not None:
            bound, name = max_error, "--max-error"
        else:
            bound = machine.max_error if machine.max_error is not None else cfg.reference.longest_distance
            name = "machine.max_error" + ("" if machine.max_error is not None else " (default: reference.distance)")
        peak = float(np.max(np.abs(error)))
        if peak > bound:
            raise CampaignError(
                f"{path}: peak |error| = {peak:.4g} m exceeds {name} = {bound:g} m, which no "
                f"servo error of this trial should: check that the values are in the declared unit "
                f"({machine.error_unit!r}) and not scaled; if the error is real, ingest this file with "
                f"'gpff campaign ingest DIR FILE --max-error X' (X in m, at least {peak:.4g})"
            )


def check_request_file(
    path: Path,
    expected: TrialRequest,
    fix: str = "remove it, and 'gpff campaign next' writes the campaign's request again",
) -> None:
    """An existing request file must hold exactly the trial the campaign plans (``fix``: what to do if not)."""
    from gpff.signals_io import SignalFileError, read_request

    try:
        found = read_request(path)
    except SignalFileError as exc:
        raise CampaignError(f"{path} is not a readable request ({exc.problem}); {fix}") from None
    differ = expected.differences(found)
    if differ:
        raise CampaignError(
            f"{path} is not this campaign's request {expected.request_id!r}: its "
            f"{', '.join(differ)} differ from the campaign's plan (edited, or written by another "
            f"campaign?); {fix}"
        )

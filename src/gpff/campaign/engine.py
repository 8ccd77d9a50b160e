"""The learning loop of the article's Fig. 4, docs/method.md 'Campaigns' as a persistent, resumable campaign.

estimate θ at p (ILCBF) → add to data → refit GPs → choose the next p (MI) →
repeat, until n positions, the posterior std is below a tolerance, or the
information the next position would add is below a bound.

The engine is a deterministic function of its configuration and its store:
all state (decisions, trials, estimates) is re-read from the SQLite store, so
a process killed at any moment resumes exactly where it stopped. A trial and
everything it implies (its θ update, and after the last trial of a position
the GP data) are committed in one transaction. The engine knows no machine
kind: :meth:`Campaign.run` drives any :class:`~gpff.machines.Machine`.
:meth:`Campaign.next_request` and :meth:`Campaign.ingest` are the same loop
split in two for a real machine reached through files; they hand over to
:mod:`gpff.campaign.exchange`, and appending estimates from normal operation
to :mod:`gpff.campaign.appended`; planning and recording a trial live in
:mod:`gpff.campaign.trials`. Each campaign has a random id (store meta
``campaign_id``); its request ids start with the id's first TAG_LENGTH hex
digits.

Only the standard library, numpy and the store are imported with this module;
the configuration's schema (pydantic) when the configuration is first read, and
the numerical stack when first needed, so that a status the store has kept
(:meth:`Campaign.status`) is answered without either.
"""

from __future__ import annotations

import uuid
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from gpff import __version__
from gpff.campaign.store import DecisionRecord, PositionStatistics, Store, StoreError, TrialRecord
from gpff.campaign.trials import TAG_LENGTH, Array, CampaignError, CampaignWarning, TrialPlan, _Trials

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.config import CampaignConfig
    from gpff.feedforward import PositionDependentFeedforward
    from gpff.gp import ParameterModel, RepeatedMeasurements
    from gpff.machines.base import Machine

__all__ = [
    "FIT_FROM_ROWS_LIMIT",
    "TAG_LENGTH",
    "Campaign",
    "CampaignError",
    "CampaignWarning",
    "TrialPlan",
    "repeated_measurements",
]

#: Up to this many estimates (GP data) the GPs are fitted on the estimates, decoded from the store (a
#: campaign of trials stays bit for bit as it was); beyond, on the store's per-position statistics
#: (:meth:`gpff.campaign.store.Store.position_statistics`), which give the same likelihood to rounding at
#: the cost of the distinct positions, not of the estimates.
FIT_FROM_ROWS_LIMIT = 10_000


def repeated_measurements(stats: PositionStatistics) -> RepeatedMeasurements:
    """The GPs' sufficient statistics (:class:`gpff.gp.RepeatedMeasurements`) from a store's position statistics.

    Means Σθ/m_u and counts per position, the within-position sum of squares summed over the positions,
    and ``inverse`` = each position's index repeated m_u times (N entries).
    """
    from gpff.gp import RepeatedMeasurements

    counts = stats.counts
    inverse = np.repeat(np.arange(counts.size, dtype=np.int64), counts)
    return RepeatedMeasurements(stats.positions, stats.means, counts, stats.sum_squares.sum(axis=0), inverse)


class Campaign(_Trials):
    """A campaign: configuration plus store.

    Use :meth:`init` to create one in a directory and :meth:`open` to continue
    it; close it with :meth:`close` (or ``with``).
    """

    def __init__(self, config: CampaignConfig, store: Store, directory: Path) -> None:
        self._config: CampaignConfig | None = config
        self._stored_text: str | None = None  # open(): the configuration is parsed from it when first needed
        self._kernels_checked = False
        self._keeps_status = False  # whether the status may be kept in the store (config = the stored one)
        self.store = store
        self.directory = directory
        # (Store.data_state(), GPs fitted on those data, the warnings of that fit)
        self._model: tuple[str, ParameterModel, list[dict[str, str]]] | None = None
        self._stats: tuple[str, PositionStatistics | None] | None = None  # (Store.data_state(), gp_statistics())
        self._kept_fit: dict[str, Any] | None = None  # the last fit from statistics (gpff.campaign.refit)
        self._pending: tuple[tuple[int, str], DecisionRecord] | None = None  # ((step, data state), decision)

    # -- lifecycle ----------------------------------------------------------------------
    @classmethod
    def init(cls, directory: str | Path, config: CampaignConfig | str | Path, *, header: str = "") -> Campaign:
        """Validate ``config`` and create the store in ``directory``.

        ``header`` is written as ``#`` comment lines above the stored configuration record
        (``config.text``), e.g. to say which program made the campaign.
        """
        from gpff.campaign.config import CampaignConfig, dumps_toml, load_config

        directory = Path(directory)
        if directory.exists() and not directory.is_dir():
            raise CampaignError(f"{directory} is a file, not a directory: give a new directory for the campaign")
        cfg = config if isinstance(config, CampaignConfig) else load_config(config)
        cfg.machine.check_directory(directory)  # e.g. exchange folders that would be the campaign's own files
        # build everything once so that a bad configuration fails before the store exists
        cls(cfg, None, directory)._check_buildable()  # type: ignore[arg-type]
        record = dumps_toml({}, header) + cfg.text
        meta = {"config": record, "gpff_version": __version__, "campaign_id": uuid.uuid4().hex}
        store = Store.create(directory, meta)
        campaign = cls(cfg, store, directory)
        campaign._keeps_status = _is_stored_text(cfg)
        return campaign

    @classmethod
    def open(cls, directory: str | Path, *, readonly: bool = False) -> Campaign:
        """Open an existing campaign (its configuration is read from the store, and parsed when first needed).

        ``readonly``: for commands that only read (status, report, check): the
        store is opened read-only and never written (:meth:`Store.open`).
        """
        directory = Path(directory)
        store = Store.open(directory, readonly=readonly)
        try:
            text = store.meta().get("config")
            if not isinstance(text, str):
                raise StoreError(
                    f"{store.path} holds no campaign configuration; it was not written by 'gpff campaign init'"
                )
        except BaseException:
            store.close()
            raise
        campaign = cls(None, store, directory)  # type: ignore[arg-type]
        campaign._stored_text, campaign._keeps_status = text, True
        return campaign

    @property
    def config(self) -> CampaignConfig:
        """The configuration (of an opened campaign: parsed from the store, and validated, on first use).

        An opened campaign's kernels are validated when its GPs are first used
        (:meth:`check_kernels`): building them imports scikit-learn, which a command that
        records estimates only does not need.
        """
        if self._config is None:
            self._config = self._parse_stored(defer_kernels=True)
        return self._config

    def check_kernels(self) -> None:
        """Validate the stored configuration in full, kernels included (once; a no-op for a new campaign)."""
        if self._stored_text is not None and not self._kernels_checked:
            self._parse_stored(defer_kernels=False)
            self._kernels_checked = True

    def _parse_stored(self, defer_kernels: bool) -> CampaignConfig:
        from gpff.campaign.config import ConfigError, parse_config

        try:
            return parse_config(self._stored_text or "", stored=True, defer_kernels=defer_kernels)
        except (ConfigError, ValueError) as exc:  # the record, not the user's file: say so
            raise StoreError(
                f"the stored configuration in {self.store.path} is damaged (table meta, key 'config'): "
                f"{' '.join(str(exc).split())[:300]}; restore the store from a backup"
            ) from None

    def close(self) -> None:
        """Close the store."""
        self.store.close()

    def __enter__(self) -> Campaign:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_buildable(self) -> None:
        """Build every ingredient once, so that a bad configuration fails before the store exists."""
        from gpff.campaign import exchange, factory
        from gpff.campaign.config import ConfigError
        from gpff.ilc import learning_matrices

        cfg = self.config
        _ = self.reference, self.psi, self.jpsi, self.candidates
        try:  # a basis the reference cannot excite fails now, not after the first trial
            learning_matrices(self.jpsi, self.psi, cfg.ilc.we, cfg.ilc.wf)
        except ValueError as exc:
            key = cfg.basis.key_name
            listed: list[Any] = (
                [t.model_dump(exclude_none=True) for t in cfg.basis.columns]
                if key == "terms"
                else list(cfg.basis.derivatives or ())
            )
            raise ConfigError(f"basis.{key} = {listed}: {exc}") from None
        if not exchange.serves(cfg):  # built once to check its table; a file machine would make its folders
            factory.build_machine(cfg, self.directory, 0, None)
        self._check_prior()
        if cfg.design.strategy == "positions":
            return
        if cfg.stop.n_positions > self.candidates.shape[0]:
            raise ConfigError(
                f"stop.n_positions = {cfg.stop.n_positions} exceeds the {self.candidates.shape[0]} "
                "candidates of the domain grid; refine domain.step or lower stop.n_positions"
            )
        off_grid = [list(p) for p in cfg.design.initial if self._candidate_index(p) is None]
        if cfg.design.strategy == "a_priori_mi" and off_grid:
            raise ConfigError(
                f"design.initial positions {off_grid} are not on the candidate grid "
                "(domain.lower + k * domain.step), as strategy = 'a_priori_mi' needs"
            )

    def _prior_model(self) -> ParameterModel:
        """The GPs with the configured hyperparameters, no data."""
        from gpff.campaign import factory

        self.check_kernels()
        cfg = self.config
        return factory.build_parameter_model(cfg.gp, cfg.domain, cfg.seed, optimize=False)

    def _check_prior(self) -> None:
        """The prior measurement covariance must be computable at the candidates (kernel fits the domain)."""
        from gpff.campaign.config import ConfigError

        cfg = self.config
        model = self._prior_model()
        for i in range(self.basis.n_parameters):
            try:
                cov = model.measurement_cov(self.candidates[:2], parameter=i)
            except ValueError as exc:
                raise ConfigError(f"gp.kernels[{i}] does not fit the {cfg.domain.dim}-D domain: {exc}") from None
            if not np.all(np.isfinite(cov)):
                raise ConfigError(f"gp.kernels[{i}] gives a non-finite prior covariance on the domain")

    # -- fixed ingredients (derived from the configuration) -------------------------------
    @cached_property
    def reference(self) -> Any:
        """The motion profile."""
        from gpff.campaign import factory

        return factory.build_reference(self.config.reference)

    @cached_property
    def reference_signal(self) -> Array:
        """Sampled reference (N,) for one axis, (N, n_axes) for several, m."""
        from gpff.basis import sample_reference

        return sample_reference(self.reference, self.config.reference.ts)

    @cached_property
    def basis(self) -> Any:
        """The feedforward basis."""
        from gpff.campaign import factory

        return factory.build_basis(self.config)

    @cached_property
    def psi(self) -> Array:
        """Ψ (N, nθ) for one axis, (N, n_axes, nθ) for several."""
        return self.basis.matrix(self.reference, ts=self.config.reference.ts)

    @cached_property
    def jpsi(self) -> Array:
        """J = SĜΨ (N, nθ) or (N, n_axes, nθ) with the position-independent model."""
        from gpff.campaign import factory

        ref = self.config.reference
        loop = factory.build_model_loop(self.config.model, ref.ts, ref.n_axes)
        return loop.process_sensitivity(self.psi)

    @cached_property
    def candidates(self) -> Array:
        """Candidate positions (n̄, d), m."""
        from gpff.campaign import factory

        return factory.candidate_grid(self.config.domain)

    @cached_property
    def campaign_id(self) -> str | None:
        """Random identifier of this campaign (32 hex digits), None for a store written before campaign ids."""
        return self.store.meta().get("campaign_id")

    def machine(self) -> Machine:
        """The machine named in the configuration, resuming its trial counter."""
        from gpff.campaign import factory

        return factory.build_machine(self.config, self.directory, self.store.trial_count(), self.campaign_id)

    # -- derived state ------------------------------------------------------------------------
    def completed_steps(self) -> int:
        """Positions whose trials are all recorded."""
        n = self.config.ilc.trials
        return sum(1 for count in self.store.trials_per_step().values() if count == n)

    def training_data(self) -> tuple[Array, Array]:
        """GP data: positions (n, d) in m and estimates (n, nθ)."""
        est = self.store.estimates()
        d, k = self.config.domain.dim, self.basis.n_parameters
        if not est:
            return np.zeros((0, d)), np.zeros((0, k))
        return np.array([e.position for e in est]), np.array([e.theta for e in est])

    def gp_statistics(self) -> PositionStatistics | None:
        """The per-position statistics the GPs are fitted from, or None while they are fitted on the estimates.

        More than :data:`FIT_FROM_ROWS_LIMIT` estimates in a store of schema 4: the store's
        :meth:`~gpff.campaign.store.Store.position_statistics` (no estimate is decoded); else None.
        """
        key = self.store.data_state()  # estimates are appended or withdrawn, never changed
        if self._stats is not None and self._stats[0] == key:
            return self._stats[1]
        stats = None if self.store.gp_data_count() <= FIT_FROM_ROWS_LIMIT else self.store.position_statistics()
        if stats is not None and stats.sums.shape[1:] != (self.basis.n_parameters,):
            raise StoreError(
                f"{self.store.path} is damaged: table position_statistics holds {stats.sums.shape[1]} parameters "
                f"per position, the campaign has {self.basis.n_parameters}; see 'gpff campaign check'"
            )
        if stats is not None and stats.positions.shape[1:] != (self.config.domain.dim,):
            raise StoreError(
                f"{self.store.path} is damaged: table position_statistics holds positions of "
                f"{stats.positions.shape[1]} coordinate(s), the domain has {self.config.domain.dim}; "
                "see 'gpff campaign check'"
            )
        self._stats = (key, stats)
        return stats

    def training_positions(self) -> Array:
        """Positions of the GP data (n, d), m: every estimate's, or each distinct one's once past the limit."""
        stats = self.gp_statistics()
        return self.training_data()[0] if stats is None else stats.positions

    def parameter_model(self) -> ParameterModel:
        """GPs on the current data (hyperparameters fixed until enough positions).

        Fitted on the estimates, or, past :data:`FIT_FROM_ROWS_LIMIT` of them, on the store's
        per-position statistics (:meth:`gp_statistics`: the same likelihood, to rounding); such a fit
        is kept in the store and taken again while the statistics are the same (:mod:`gpff.campaign.refit`).
        The fit warns once; :meth:`fit_warnings` keeps what it said.
        """
        from gpff.campaign.status import recorded_warnings, warn_again

        key = self.store.data_state()  # estimates are appended or withdrawn, never changed
        if self._model is not None and self._model[0] == key:
            return self._model[1]
        with recorded_warnings() as notes:
            model = self._fit_model()
        self._model = (key, model, notes)
        warn_again(notes)
        return model

    def fit_warnings(self) -> list[dict[str, str]]:
        """The warnings of the fit of :meth:`parameter_model` on the current data (``{"category", "message"}``);
        empty when the model was not fitted in this process at the current data."""
        if self._model is not None and self._model[0] == self.store.data_state():
            return list(self._model[2])
        return []

    def _fit_model(self) -> ParameterModel:
        """:meth:`parameter_model`'s fit on the current data (no cache)."""
        from gpff.campaign import factory

        self.check_kernels()
        gp = self.config.gp
        stats = self.gp_statistics()
        if stats is None:
            x, y = self.training_data()
            n_unique = len({tuple(p) for p in x})
        else:
            n_unique = stats.positions.shape[0]
        optimize = gp.optimize and n_unique >= gp.min_positions_to_fit
        model = factory.build_parameter_model(gp, self.config.domain, self.config.seed, optimize=optimize)
        if stats is not None and optimize:
            from gpff.campaign.refit import refit

            model = refit(self, model, stats)
        elif stats is not None:
            model = model.fit_statistics(repeated_measurements(stats))
        elif x.shape[0]:
            model = model.fit(x, y)
        return model

    def feedforward(self) -> PositionDependentFeedforward:
        """The learned feedforward f = Ψ(r) θ(p) for any task (:class:`gpff.feedforward.PositionDependentFeedforward`).

        Built from :meth:`parameter_model` on the current data, the campaign's basis, its domain
        (positions outside are refused) and ``reference.ts``; K_mfc is 1 (the learned θ includes it).
        CampaignError while the campaign holds no estimates.
        """
        from gpff.feedforward import PositionDependentFeedforward

        model = self.parameter_model()
        if not hasattr(model, "kernels_"):
            raise CampaignError(
                "the campaign holds no estimates yet, so there is no learned feedforward: "
                "run trials ('gpff campaign run' or 'next'/'ingest') or append estimates first"
            )
        cfg = self.config
        return PositionDependentFeedforward(
            model,
            self.basis,
            domain=np.column_stack([cfg.domain.lower, cfg.domain.upper]),
            ts=cfg.reference.ts,
            campaign_id=self.campaign_id,
        )

    def stop_reason(self) -> str | None:
        """The stopping rule that holds, None while none does.

        ``"n_positions"`` (stop.n_positions positions done), ``"positions"``
        (every listed position done), ``"std_tolerance"`` (the design GPs'
        posterior std below stop.std_tolerance on every candidate) or
        ``"min_gain"`` (the next MI pick would add less than stop.min_gain
        nats, ½ ln δ of the pick; checked when no position is in progress).
        """
        done = self.completed_steps()
        cfg = self.config
        if done >= cfg.stop.n_positions:
            return "n_positions"
        if cfg.design.strategy == "positions" and done >= len(cfg.design.positions):
            return "positions"
        if cfg.stop.std_tolerance is not None and done > 0:
            _, std = self.parameter_model().predict(self.candidates, return_std=True)
            if np.max(std[:, list(cfg.design.parameters)]) < cfg.stop.std_tolerance:
                return "std_tolerance"
        min_gain = getattr(cfg.stop, "min_gain", None)
        if min_gain is not None and self.store.decision_count() == done:
            gain = self.decide(done).gain  # None for given positions: they are always learned
            if gain is not None and gain < min_gain:
                return "min_gain"
        return None

    def finished(self) -> bool:
        """True when a stopping rule holds (see :meth:`stop_reason`)."""
        return self.stop_reason() is not None

    # -- design decisions -------------------------------------------------------------------
    def _candidate_index(self, position: ArrayLike) -> int | None:
        from gpff.campaign.decisions import candidate_index

        return candidate_index(self.candidates, position)

    def decide(self, step: int) -> DecisionRecord:
        """The decision for ``step``: recorded, or computed (without recording)."""
        recorded = self.store.decision_count()
        if step < recorded:
            return self.store.decisions()[step]
        if step != recorded:
            raise CampaignError(f"step {step} cannot be decided before step {recorded}")
        key = (step, self.store.data_state())  # the data a decision depends on
        if self._pending is not None and self._pending[0] == key:
            return self._pending[1]
        from gpff.campaign.decisions import compute_decision

        decision = compute_decision(self, step)
        self._pending = (key, decision)
        return decision

    # -- handed over: real machines through files, estimates from normal operation ------------------
    def next_request(self) -> Path | None:
        """Write (or re-point to) the request file of the next trial; None when finished.

        See :meth:`gpff.campaign.exchange.FileExchange.next_request`.
        """
        from gpff.campaign.exchange import FileExchange

        return FileExchange.of(self, "use 'gpff campaign run'").next_request()

    def ingest(self, path: str | Path, max_error: float | None = None) -> TrialRecord:
        """Take a measured trial file: check it fully against the plan, then commit it (or change nothing).

        See :meth:`gpff.campaign.exchange.FileExchange.ingest`.
        """
        from gpff.campaign.exchange import FileExchange

        return FileExchange.of(self, "it takes no measurement files").ingest(path, max_error)

    def append_estimates(
        self, positions: ArrayLike, estimates: ArrayLike, source: str = "operation", file_sha256: str | None = None
    ) -> None:
        """Append estimates gathered during normal operation; see :func:`gpff.campaign.appended.append_estimates`."""
        from gpff.campaign.appended import append_estimates

        append_estimates(self, positions, estimates, source, file_sha256)

    def append_file(self, path: str | Path, allow_repeats: bool = False) -> int:
        """Append the estimates of a file, once; see :func:`gpff.campaign.appended.append_file`."""
        from gpff.campaign.appended import append_file

        return append_file(self, path, allow_repeats)

    def unappend_file(self, file: str | Path, reason: str = "", rows: tuple[int, int] | None = None) -> int:
        """Take back the estimates of an appended file (or some of its rows); see :func:`gpff.campaign.appended.unappend_file`."""
        from gpff.campaign.appended import unappend_file

        return unappend_file(self, file, reason, rows=rows)

    # -- summary ----------------------------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        """Positions done, trials, next position, finished and why, hyperparameters, extrapolated regions.

        See :func:`gpff.campaign.status.campaign_status`: a status once computed is kept in the
        store and answered from there, without a GP fit, while nothing was recorded since.
        """
        from gpff.campaign.status import campaign_status

        return campaign_status(self, keep=self._keeps_status)


def _is_stored_text(config: CampaignConfig) -> bool:
    """True if ``config`` is what its TOML text parses to (then a status computed from it may be kept)."""
    from gpff.campaign.config import ConfigError, parse_config

    try:
        return bool(parse_config(config.text) == config)
    except ConfigError:
        return False

"""CS2's learning as campaigns: each design driver is one :class:`~gpff.campaign.Campaign` on the wirebonder twin.

:func:`campaign_config` builds the campaign of a driver from the study configuration (the
``"wirebonder"`` machine and model kinds, the two-axis fifth-order reference, the eq. (37) block
basis as ``[basis] terms``, the stated GP prior and the candidate grid of
:mod:`gpff.cases.cs2.training`, sequential MI on the driver's GPs); :func:`learn_campaign` runs it
through the engine, exactly as ``gpff campaign run`` would, and reads what it learned and decided
back from its store as a :class:`~gpff.cases.cs2.training.Training`. The direct loop
:func:`gpff.cases.cs2.training.learn` makes the same decisions in the same order; the tests run
both on a noise-free twin and compare them.

The machine's noise follows the campaign's trial counter (trial k of a campaign draws from
``SeedSequence(seed, k)``), so both drivers see the same noise at the centre, their first position.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

from gpff.campaign.config import (
    BasisConfig,
    CampaignConfig,
    CampaignSection,
    DesignConfig,
    FifthOrderReferenceConfig,
    ILCConfig,
    StopConfig,
    TermConfig,
)
from gpff.campaign.engine import Campaign
from gpff.cases._stores import basis_time_shift, open_or_init, run_keeping_warnings
from gpff.cases.cs2.choices import DESIGN_PARAMETERS, DESIGNS
from gpff.cases.cs2.config import CS2Config
from gpff.cases.cs2.training import Training, domain_section, gp_section
from gpff.machines.wirebonder_sections import WirebonderFields, WirebonderMachineConfig, WirebonderModelConfig

__all__ = ["campaign_config", "learn_campaign"]


def _fields(config: CS2Config) -> WirebonderFields:  # type: ignore[valid-type]
    params = config.twin
    return WirebonderFields(**{f.name: getattr(params, f.name) for f in dataclasses.fields(params) if f.name != "ts"})


def campaign_config(config: CS2Config, driver: str) -> CampaignConfig:
    """The campaign of one design driver (``"y_acceleration"`` or ``"joint"``)."""
    if driver not in DESIGNS:
        raise ValueError(f"driver must be one of {DESIGNS}, got {driver!r}")
    params, motion = config.twin, config.motion
    fields = _fields(config)
    first, last = config.data_trials
    terms = ((0, 2), (0, 1), (1, 2), (1, 1), (1, 4))  # eq. (37): gpff.machines.wirebonder.cs2_basis
    return CampaignConfig(
        campaign=CampaignSection(seed=int(config.seed)),
        machine=WirebonderMachineConfig(noise=bool(config.noise), wirebonder=fields),
        reference=FifthOrderReferenceConfig(
            axes=("x", "y"),
            distance=(motion.distance_x * params.half_range_x, motion.distance_y * params.half_range_y),
            vmax=motion.vmax,
            amax=motion.amax,
            jmax=motion.jmax,
            smax=motion.smax,
            cmax=motion.cmax,
            ts=params.ts,
            settle_time=motion.settle_time,
        ),
        basis=BasisConfig(
            terms=tuple(TermConfig(axis=a, order=n) for a, n in terms),
            time_shift=basis_time_shift(config.basis_time_shift, config.twin.ts),
        ),
        model=WirebonderModelConfig(wirebonder=fields),
        ilc=ILCConfig(trials=int(config.n_trials), data_trials=(int(first), int(last))),
        domain=domain_section(config),
        gp=gp_section(config),
        design=DesignConfig(
            strategy="sequential_mi",
            initial=(tuple(float(v) for v in config.start_m),),
            parameters=DESIGN_PARAMETERS[driver],
        ),
        stop=StopConfig(n_positions=int(config.n_positions)),
    )


class _TimedMachine:
    """The campaign's machine, timing its trials (the rest of a run is GP fits and design)."""

    def __init__(self, machine: object) -> None:
        self.machine, self.seconds = machine, 0.0

    def run_trial(self, position: object, reference: object, feedforward: object) -> object:
        started = time.perf_counter()
        try:
            return self.machine.run_trial(position, reference, feedforward)  # type: ignore[attr-defined]
        finally:
            self.seconds += time.perf_counter() - started


def learn_campaign(
    config: CS2Config,
    driver: str,
    directory: str | Path | None = None,
    *,
    progress: Callable[[int], None] | None = None,
) -> Training:
    """Run the campaign of ``driver`` on the twin and return what it learned and decided.

    Parameters
    ----------
    config
        The study configuration.
    driver
        ``"y_acceleration"`` or ``"joint"``.
    directory
        Where the campaign store is kept (``gpff campaign status/report`` work on it; a store of an
        earlier ``gpff cs2`` with the same settings is resumed, one with other settings replaced);
        None: a temporary folder, removed afterwards.
    progress
        Called with the number of positions learned after each one.
    """
    cfg = campaign_config(config, driver)
    n_trials = cfg.ilc.trials

    def count(plan: Any, _record: Any) -> None:
        if progress is not None and plan.trial + 1 == n_trials:
            progress(plan.step + 1)

    with ExitStack() as stack:
        where = (
            Path(stack.enter_context(tempfile.TemporaryDirectory())) / driver if directory is None else Path(directory)
        )
        started = time.perf_counter()
        campaign = stack.enter_context(open_or_init(where, cfg, f"gpff cs2: the {driver} design", "cs2"))
        machine = _TimedMachine(campaign.machine())
        messages = run_keeping_warnings(campaign, machine, count)
        training = _read(config, driver, campaign)
        fitted = time.perf_counter()
        hyper = [dict(h) for h in campaign.parameter_model().hyperparameters_]
        final_fit = time.perf_counter() - fitted
        total = time.perf_counter() - started
    timings = {
        "trials": machine.seconds,
        "gp_fits_and_design": total - machine.seconds - final_fit,
        "final_fit": final_fit,
    }
    return dataclasses.replace(training, hyperparameters=hyper, warnings=messages, timings_s=timings)


def _read(config: CS2Config, driver: str, campaign: Campaign) -> Training:
    """The Training of a finished campaign, from its store."""
    store = campaign.store
    decisions = store.decisions()
    first, last = config.data_trials
    positions, theta, errors, estimates = [], [], [], []
    for d in decisions:
        trials = store.trials(d.step)
        positions.append(np.asarray(d.position, dtype=float))
        theta.append(np.array([t.theta_before for t in trials] + [trials[-1].theta_after]))
        errors.append(np.array([np.linalg.norm(np.asarray(t.error).reshape(-1, 2), axis=0) for t in trials]))
        estimates.append(np.array([t.theta_after for t in trials[first - 1 : last]]))
    picked = decisions[1:]
    pos = np.array(positions)
    n_candidates = campaign.candidates.shape[0]
    return Training(
        driver=driver,
        parameters=DESIGN_PARAMETERS[driver],
        positions_m=pos,
        positions=np.round(config.twin.to_normalised(pos), 9),
        estimates=np.array(estimates),
        theta=np.array(theta),
        error_2norm=np.array(errors),
        gains=np.array([float(d.gain) for d in picked if d.gain is not None]),
        deltas=np.array([np.asarray(d.deltas, dtype=float) for d in picked]).reshape(len(picked), n_candidates),
        decision_hyperparameters=[d.hyperparameters for d in picked],
    )

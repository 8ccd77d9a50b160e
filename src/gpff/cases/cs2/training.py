"""CS2's learning loop (the article's Fig. 4) with sequential MI: :func:`learn` for one design driver.

The order of operations is the campaign engine's (:mod:`gpff.campaign.engine`,
:mod:`gpff.campaign.decisions`; docs/campaigns.md): step 0 learns at the given start (the
centre); every later step fits the parameter GPs on the estimates so far — the stated prior
(fixed hyperparameters) while fewer than ``min_positions_to_fit`` distinct positions have data,
the maximum-likelihood hyperparameters after — then one greedy MI step
(:func:`gpff.design.sequential_step`) on the driver's GP(s) picks the next candidate, where
ILCBF runs ``n_trials`` trials and θ after trials ``data_trials`` become its GP data. The GPs and
the candidate grid are built by the campaign's own factory from a ``[gp]`` and ``[domain]``
section (:func:`gp_section`, :func:`domain_section`), so a campaign with these sections makes
the same decisions.

Every ILC run at a position is seeded by that position alone (:func:`position_seed`): the two
designs see the same noise wherever they learn at the same position (the centre first), and a
local ILCBF run at a training position reproduces its training run.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.campaign import factory
from gpff.campaign.config import DomainConfig, GPConfig
from gpff.campaign.decisions import POSITION_ATOL, hyperparameters
from gpff.cases.cs2.choices import DESIGN_PARAMETERS, DESIGNS
from gpff.cases.cs2.config import CS2Config
from gpff.design import sequential_step
from gpff.gp import ParameterModel
from gpff.ilc import ILCBF, ILCHistory
from gpff.machines.wirebonder import WirebonderTwin, cs2_basis, cs2_reference

__all__ = [
    "CALIBRATE",
    "EVALUATE",
    "LEARN",
    "Training",
    "decide",
    "domain_section",
    "final_model",
    "gp_section",
    "learn",
    "parameter_model",
    "position_seed",
    "run_ilc",
    "seeded_twin",
]

Array = NDArray[np.float64]

#: Purposes of a noise draw (the first entry of :func:`position_seed`'s key).
LEARN, EVALUATE, CALIBRATE = 0, 1, 2


@dataclass(frozen=True, eq=False)
class Training:
    """What one design learned and decided, as plain data (n positions, k = data trials, nθ = 5).

    Attributes
    ----------
    driver : str
        The design driver (:data:`~gpff.cases.cs2.choices.DESIGNS`).
    parameters : tuple of int
        The parameter GPs whose summed information drove the design.
    positions_m : ndarray, shape (n, 2)
        Training positions in design order, m.
    positions : ndarray, shape (n, 2)
        The same, normalised.
    estimates : ndarray, shape (n, k, nθ)
        θ after trials ``data_trials`` at each position (the GP data).
    theta : ndarray, shape (n, n_trials + 1, nθ)
        The ILC histories: θ used in trial j is ``theta[:, j]``, ``theta[:, -1]`` the last update.
    error_2norm : ndarray, shape (n, n_trials, 2)
        Measured error 2-norm of each trial per axis (x, y), m.
    gains : ndarray, shape (n - 1,)
        ½ ln δ of each MI pick (summed over the driver's GPs), nats.
    deltas : ndarray, shape (n - 1, n̄)
        δ(p) over the candidates before each pick (NaN at measured ones; the product over the
        driver's GPs for a joint design).
    decision_hyperparameters : list of dict
        The hyperparameters each pick used (:func:`gpff.campaign.decisions.hyperparameters`).
    hyperparameters : list of dict
        Those of the GPs fitted on all n positions (per parameter, ``ParameterModel.hyperparameters_``).
    warnings : tuple of str
        Warnings raised by the fits and designs, each once.
    timings_s : dict
        Where the time went, s: ``trials`` (the ILC runs on the twin), ``gp_fits`` (the GP fits before
        every decision and the final one), ``design`` (the MI steps).
    """

    driver: str
    parameters: tuple[int, ...]
    positions_m: Array
    positions: Array
    estimates: Array
    theta: Array
    error_2norm: Array
    gains: Array
    deltas: Array
    decision_hyperparameters: list[dict[str, Any]] = field(default_factory=list)
    hyperparameters: list[dict[str, Any]] = field(default_factory=list)
    warnings: tuple[str, ...] = ()
    timings_s: dict[str, float] = field(default_factory=dict)

    def data(self) -> tuple[Array, Array]:
        """GP data: positions (n·k, 2) m and estimates (n·k, nθ), position after position."""
        n, k, n_theta = self.estimates.shape
        return np.repeat(self.positions_m, k, axis=0), self.estimates.reshape(n * k, n_theta)


def position_seed(seed: int, position_norm: ArrayLike, purpose: int) -> int:
    """Seed of the twin used at a normalised position for one purpose: a pure function of its arguments.

    The key is (purpose, both coordinates in millionths with their signs), so learning at a position
    does not depend on the order or process in which positions are visited, and the measured
    evaluation (:data:`EVALUATE`) and the calibration (:data:`CALIBRATE`) draw noise distinct from
    learning (:data:`LEARN`).
    """
    p = np.round(np.asarray(position_norm, dtype=float).reshape(2) * 1e6).astype(np.int64)
    key = (int(purpose), int(p[0] < 0), abs(int(p[0])), int(p[1] < 0), abs(int(p[1])))
    return int(np.random.SeedSequence(int(seed), spawn_key=key).generate_state(1)[0])


def seeded_twin(template: WirebonderTwin, seed: int, *, noise: bool | None = None) -> WirebonderTwin:
    """A fresh twin like ``template`` (parameters, switches, simulation settings) with its own seed."""
    return WirebonderTwin(
        template.params,
        seed=seed,
        noise=template.noise if noise is None else noise,
        friction=template.friction,
        ripple=template.ripple,
        tol=template.tol,
        max_iterations=template.max_iterations,
    )


def gp_section(config: CS2Config) -> GPConfig:
    """The ``[gp]`` section of CS2: one SE-ARD GP per parameter with the stated prior (positions in m)."""
    half = config.twin.half_range
    scales = [float(s) * float(h) for s, h in zip(config.prior_length_scale, half)]
    kernels = tuple({"type": "rbf", "length_scale": scales, "variance": float(s) ** 2} for s in config.prior_signal_std)
    return GPConfig(
        kernels=kernels,
        noise_variance=tuple(float(s) ** 2 for s in config.prior_noise_std),
        optimize=True,
        min_positions_to_fit=config.min_positions_to_fit,
        n_restarts=config.gp_restarts,
        mean="constant" if config.gp_mean == "constant" else "zero",
    )


def domain_section(config: CS2Config) -> DomainConfig:
    """The ``[domain]`` section: the stroke in m with ``grid_points`` candidates per axis."""
    half = config.twin.half_range
    step = tuple(float(repr(2.0 * float(h) / (config.grid_points - 1))) for h in half)
    try:
        return DomainConfig(lower=tuple(-float(h) for h in half), upper=tuple(float(h) for h in half), step=step)
    except ValueError as exc:
        raise ValueError(
            f"CS2Config.grid_points = {config.grid_points} does not divide the stroke into a decimal grid ({exc}); "
            "choose e.g. 11, 21, 41 or 81"
        ) from None


def parameter_model(config: CS2Config, positions: Array, estimates: Array) -> ParameterModel:
    """The GPs on the data so far, as the campaign fits them (prior until enough distinct positions)."""
    gp = gp_section(config)
    n_unique = len({tuple(p) for p in np.asarray(positions)})
    optimize = n_unique >= gp.min_positions_to_fit
    model = factory.build_parameter_model(gp, domain_section(config), config.seed, optimize=optimize)
    return model.fit(positions, estimates) if positions.shape[0] else model


def final_model(config: CS2Config, training: Training) -> ParameterModel:
    """The GPs fitted on all of a design's data (what the study interpolates with)."""
    return parameter_model(config, *training.data())


def run_ilc(config: CS2Config, template: WirebonderTwin, position_m: Array) -> ILCHistory:
    """ILCBF with the nominal model SĜ at ``position_m`` (2,) m, on a twin seeded for learning there."""
    params = template.params
    reference = cs2_reference(params.ts, params, config.motion)
    ilc = ILCBF(cs2_basis(time_shift=config.basis_time_shift), template.nominal_loop(), n_trials=config.n_trials)
    seed = position_seed(config.seed, params.to_normalised(position_m), LEARN)
    return ilc.run(seeded_twin(template, seed), position_m, reference)


def decide(
    config: CS2Config,
    driver: str,
    candidates: Array,
    positions: Array,
    estimates: Array,
    timings: dict[str, float] | None = None,
) -> tuple[int, float, Array, dict[str, Any]]:
    """One sequential MI decision: the GPs fitted on the data so far, then the driver's greedy step.

    Parameters
    ----------
    config
        The study configuration.
    driver
        A design driver (:data:`~gpff.cases.cs2.choices.DESIGN_PARAMETERS` names its GPs).
    candidates : ndarray, shape (n̄, 2)
        Candidate positions, m.
    positions, estimates : ndarray, shapes (K, 2) and (K, nθ)
        The GP data so far (m; θ's units).
    timings : dict, optional
        Seconds spent are added to its ``gp_fits`` and ``design`` entries.

    Returns
    -------
    index : int
        The pick among ``candidates``.
    gain : float
        Its information gain ½ ln δ summed over the driver's GPs, nats.
    deltas : ndarray, shape (n̄,)
        δ(p) over the candidates (the product over the driver's GPs; NaN at measured ones).
    hyperparameters : dict
        The hyperparameters used (:func:`gpff.campaign.decisions.hyperparameters`).
    """
    clock = {} if timings is None else timings
    started = time.perf_counter()
    model = parameter_model(config, positions, estimates)
    fitted = time.perf_counter()
    res = sequential_step(model, candidates, positions, list(DESIGN_PARAMETERS[driver]), atol=POSITION_ATOL)
    clock["gp_fits"] = clock.get("gp_fits", 0.0) + fitted - started
    clock["design"] = clock.get("design", 0.0) + time.perf_counter() - fitted
    used = hyperparameters(model, estimates.shape[1])
    return int(res.new_indices[0]), float(res.gains[0]), np.asarray(res.deltas[0], dtype=float), used


def learn(
    config: CS2Config,
    driver: str,
    twin: WirebonderTwin | None = None,
    *,
    progress: Callable[[int], None] | None = None,
) -> Training:
    """Learn with sequential MI driven by ``driver``'s GP(s): ``n_positions`` positions from ``start``.

    Parameters
    ----------
    config
        The study configuration.
    driver
        ``"y_acceleration"`` (the article's: MI on the y acceleration GP) or ``"joint"`` (summed over
        both acceleration GPs).
    twin
        Template of the machine (parameters and switches); each position runs on a fresh copy seeded by
        :func:`position_seed`. None: ``WirebonderTwin(config.twin, noise=config.noise)``.
    progress
        Called with the number of positions learned after each one.

    Returns
    -------
    Training
    """
    if driver not in DESIGNS:
        raise ValueError(f"driver must be one of {DESIGNS}, got {driver!r}")
    template = WirebonderTwin(config.twin, noise=config.noise) if twin is None else twin
    params = DESIGN_PARAMETERS[driver]
    candidates = factory.candidate_grid(domain_section(config))
    first, last = config.data_trials
    positions: list[Array] = []
    histories: list[ILCHistory] = []
    gains: list[float] = []
    deltas: list[Array] = []
    decided: list[dict[str, Any]] = []
    x = np.zeros((0, 2))
    y = np.zeros((0, len(config.prior_signal_std)))
    timings = {"trials": 0.0, "gp_fits": 0.0, "design": 0.0}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for step in range(config.n_positions):
            if step == 0:
                position = np.asarray(config.start_m, dtype=float)
            else:
                index, gain, delta, used = decide(config, driver, candidates, x, y, timings)
                position = candidates[index].copy()
                gains.append(gain)
                deltas.append(delta)
                decided.append(used)
            started = time.perf_counter()
            history = run_ilc(config, template, position)
            timings["trials"] += time.perf_counter() - started
            positions.append(position)
            histories.append(history)
            x = np.vstack([x, np.tile(position, (last - first + 1, 1))])
            y = np.vstack([y, history.estimates(first, last)])
            if progress is not None:
                progress(step + 1)
        started = time.perf_counter()
        final = parameter_model(config, x, y)
        timings["gp_fits"] += time.perf_counter() - started
    pos = np.array(positions)
    errors = np.array([np.linalg.norm(h.errors, axis=1) for h in histories])  # (n, trials, 2)
    return Training(
        driver=driver,
        parameters=params,
        positions_m=pos,
        positions=np.round(template.params.to_normalised(pos), 9),
        estimates=np.array([h.estimates(first, last) for h in histories]),
        theta=np.array([h.theta for h in histories]),
        error_2norm=errors,
        gains=np.array(gains),
        deltas=np.array(deltas).reshape(len(deltas), candidates.shape[0]),
        decision_hyperparameters=decided,
        hyperparameters=[dict(h) for h in final.hyperparameters_],
        warnings=tuple(dict.fromkeys(str(w.message) for w in caught)),
        timings_s=timings,
    )

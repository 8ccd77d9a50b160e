"""One Monte-Carlo run of the design study: learn (with noise), design, fit, predict the snap parameter.

Run r of a study with root seed s draws everything random from ``SeedSequence(s).spawn(R)[r]``
(:func:`run_sequence`; the same as ``SeedSequence(s, spawn_key=(r,))``, so a run does not depend
on R, on the other runs or on where it is computed):

* the measurement noise of the ILC at position p is seeded by the child with spawn key
  ``(r, 0, p < 0, |p| in µm)`` (:func:`noise_seed`), and each trial then by
  :class:`~gpff.machines.SimulatedMachine` — so in one run every variant that learns at p uses the
  same noise draws, hence the same estimate (the run learns each distinct position once), and the
  centre ILC that gives k_fa is the symmetric grid's datum at 0;
* the GP optimiser's random restarts are seeded by the child ``(r, 1)`` (:func:`gp_seed`), the same
  for every variant.

A run returns the GP mean of k_fs at the evaluation positions (and the k_fa of the centre), not
errors: the noise-free error of any θ is computed from the one evaluation sweep by the caller
(:mod:`gpff.cases.study.design.study`), so a task and its result stay small.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gpff.cases.cs1.interpolation import ilc_estimate_covariance
from gpff.cases.cs1.setup import Setup
from gpff.cases.study.design.choices import DESIGNS, KERNEL_KINDS
from gpff.cases.study.design.config import DesignStudyConfig
from gpff.cases.study.design.designs import design_positions, fit_snap_gp, hyperparameters, stated_noise_variance
from gpff.gp import ParameterModel
from gpff.machines import SimulatedMachine

__all__ = ["RunResult", "RunTask", "gp_seed", "noise_seed", "run_one", "run_sequence"]

Array = NDArray[np.float64]


def run_sequence(seed: int, run: int) -> np.random.SeedSequence:
    """``SeedSequence(seed).spawn(run + 1)[run]``: the seed sequence of run ``run``."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(run),))


def _micrometres(position: float) -> int:
    return int(round(float(position) * 1e6))


def noise_seed(seed: int, run: int, position: float) -> int:
    """Seed (32 bit) of the measurement noise of run ``run`` at ``position`` (m): child ``(run, 0, sign, µm)``."""
    um = _micrometres(position)
    child = np.random.SeedSequence(int(seed), spawn_key=(*run_sequence(seed, run).spawn_key, 0, int(um < 0), abs(um)))
    return int(child.generate_state(1)[0])


def gp_seed(seed: int, run: int) -> int:
    """Seed (32 bit) of the GP optimiser's restarts in run ``run``: child ``(run, 1)``."""
    child = np.random.SeedSequence(int(seed), spawn_key=(*run_sequence(seed, run).spawn_key, 1))
    return int(child.generate_state(1)[0])


@dataclass(frozen=True)
class RunTask:
    """The unit of parallel work: the study configuration and the run index (small to send)."""

    config: DesignStudyConfig
    index: int


@dataclass(frozen=True)
class RunResult:
    """What one run learned and predicted.

    Attributes
    ----------
    index : int
        The run.
    acceleration : float
        k_fa learned at the centre (kg), used by every variant.
    snap : ndarray, shape (n_variants, n)
        GP mean of k_fs at the evaluation positions per variant (order of ``config.variants``), kg s².
    positions : ndarray, shape (n_variants, n_positions)
        Each variant's training positions in the order chosen, m.
    hyperparameters : ndarray, shape (n_kernels, 3)
        Per kernel (order of :data:`~gpff.cases.study.design.choices.KERNEL_KINDS`): σ_f ((kg s²)²),
        ℓ (m) fitted on the grid data, and the stated noise variance σ² ((kg s²)²).
    """

    index: int
    acceleration: float
    snap: Array
    positions: Array
    hyperparameters: Array


class _Learner:
    """Local ILCBF at a position with run ``run``'s noise there; each distinct position learned once."""

    def __init__(self, config: DesignStudyConfig, setup: Setup, run: int) -> None:
        self._config, self._setup, self._run = config, setup, run
        self._theta: dict[int, Array] = {}

    def theta(self, position: float) -> Array:
        key = _micrometres(position)
        if key not in self._theta:
            setup, cs1 = self._setup, self._config.cs1
            loop = setup.loop(float(position))
            machine = SimulatedMachine(
                lambda _p: loop, noise_std=cs1.noise_std, seed=noise_seed(self._config.seed, self._run, position)
            )
            self._theta[key] = setup.ilc.run(machine, [float(position)], setup.profile).theta[-1]
        return self._theta[key]

    def snap(self, positions: Array) -> Array:
        column = self._config.snap_column
        return np.array([self.theta(p)[column] for p in positions])


def run_one(task: RunTask) -> RunResult:
    """Run ``task.index`` of the study: ILC with noise at every design's positions, the designs, the GP fits.

    Per kernel, CS1's policy (:mod:`gpff.cases.study.design.designs`): the grid GP's σ_f and ℓ by
    marginal likelihood on the grid data (noise variance stated), the max-variance and MI designs a
    priori with those hyperparameters, and their GPs keep them (``cs1.refit_mi_hyperparameters``:
    refit on the design's data instead). BLAS runs single-threaded, so the result is the same in any
    process.
    """
    config, run = task.config, int(task.index)
    cs1 = config.cs1
    x = config.evaluation_positions.reshape(-1, 1)
    with threadpool_limits(limits=1, user_api="blas"):
        setup = Setup(cs1)
        learn = _Learner(config, setup, run)
        acceleration = float(learn.theta(0.0)[config.acceleration_column])
        restarts = gp_seed(config.seed, run)
        k = config.snap_column
        snap: dict[str, Array] = {}
        positions: dict[str, Array] = {}
        hyper = []
        for kind in KERNEL_KINDS:
            grid = config.grid(kind)
            values = learn.snap(grid)
            ilc_var = max(
                float(ilc_estimate_covariance(setup, setup.loop(float(p)), cs1.noise_std, cs1.n_trials)[k, k])
                for p in grid
            )
            noise, _ = stated_noise_variance(kind, values, config.candidates, ilc_var)
            grid_model = fit_snap_gp(cs1, kind, grid, values, noise, restarts)
            models: dict[str, ParameterModel] = {"grid": grid_model}
            positions[f"grid_{kind}"] = grid
            for design in DESIGNS[1:]:
                picks = design_positions(design, grid_model, config.candidates, cs1.design_start, cs1.n_positions)
                data = learn.snap(picks)
                if cs1.refit_mi_hyperparameters:
                    refit_noise = stated_noise_variance(kind, data, config.candidates, ilc_var)[0]
                    models[design] = fit_snap_gp(cs1, kind, picks, data, refit_noise, restarts)
                else:
                    models[design] = fit_snap_gp(cs1, kind, picks, data, noise, restarts, fixed_from=grid_model)
                positions[f"{design}_{kind}"] = picks
            for design, model in models.items():
                snap[f"{design}_{kind}"] = np.asarray(model.predict(x), dtype=float)[:, 0]
            hyper.append((*hyperparameters(grid_model), noise))
    names = config.variants
    return RunResult(
        index=run,
        acceleration=acceleration,
        snap=np.array([snap[v] for v in names]),
        positions=np.array([positions[v] for v in names]),
        hyperparameters=np.array(hyper, dtype=float),
    )

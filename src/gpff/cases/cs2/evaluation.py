"""CS2 evaluation at the test positions: every method's θ, run on the twin measured and noise free.

At a test position p the methods are parameter vectors of the eq. (37) basis:

* ``position_independent``: the centre's θ (mean of its data trials, the first training position);
* ``gp:<design>``: the GP posterior means at p of the design's GPs (``gp`` in metrics.json is the
  default design's);
* ``local_ilcbf``: ILCBF run at p with the same nominal model and trials, its estimate taken as the
  GP data are (mean of θ after the data trials);
* ``optimum``: the basis's best with the true plant at p. Its closed form
  ``θ*₀ = argmin_θ ‖S r − SGΨ θ‖`` over both axes (least squares on the loop frozen at p,
  :meth:`gpff.machines.wirebonder.WirebonderTwin.frozen_loop`) leaves out what the linearisation
  does not hold — the Coulomb friction and the ripple during the move — and measured 19–24 %
  above the best of the basis on the noise-free twin, so it is refined by :data:`OPTIMUM_STEPS`
  Gauss–Newton steps on the noise-free twin, ``θ ← θ + J⁺ e(θ)`` with the frozen loop's J = SGΨ
  (``optimum_closed_form`` keeps θ*₀; ``optimum_refinement`` the error 2-norm through the steps,
  whose last ratio shows the refinement has converged).

Each θ is run ``eval_trials`` times on the noisy twin (the experiment: measurement noise and
trial-varying disturbances; every method at p sees the same draws, seeded for evaluation at p) and
once on the noise-free twin (diagnosis; the twin's ripple during the move and its friction stay).

Positions are independent and seeded by themselves, so they may run in worker processes or on a Dask
cluster (:func:`gpff.parallel.map_tasks`); BLAS runs single-threaded, and the results do not depend on
the number of jobs or where they ran.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gpff.basis import sample_reference
from gpff.cases.cs2.config import CS2Config
from gpff.cases.cs2.training import EVALUATE, position_seed, run_ilc, seeded_twin
from gpff.machines.wirebonder import WirebonderTwin, cs2_basis, cs2_reference
from gpff.parallel import map_tasks

__all__ = ["METHODS", "PositionResult", "evaluate_positions", "optimum_theta", "run_theta"]

Array = NDArray[np.float64]

#: Methods of metrics.json's error tables, in display order.
METHODS = ("position_independent", "gp", "local_ilcbf", "optimum")
#: Gauss–Newton steps that refine the closed-form optimum on the noise-free twin.
OPTIMUM_STEPS = 6


@dataclass(frozen=True)
class PositionResult:
    """Everything measured at one test position (m methods, N samples).

    Attributes
    ----------
    position_m : ndarray, shape (2,)
    theta : dict
        Method → θ (nθ,).
    measured_2norm, measured_peak : dict
        Method → (2,) per axis: error 2-norm and peak |e| averaged over the repeated trials, m.
    measured_trials_2norm : dict
        Method → (eval_trials, 2), m.
    noise_free_2norm, noise_free_peak : dict
        Method → (2,), m.
    noise_free_error : dict
        Method → (N, 2), the noise-free error over time, m.
    local_error_2norm : ndarray, shape (n_trials, 2)
        Measured error 2-norm of every local ILCBF trial per axis, m.
    optimum_refinement : ndarray, shape (OPTIMUM_STEPS + 1,)
        Noise-free error 2-norm (both axes) from the closed-form θ*₀ through the refinement steps, m.
    """

    position_m: Array
    theta: dict[str, Array]
    measured_2norm: dict[str, Array]
    measured_peak: dict[str, Array]
    measured_trials_2norm: dict[str, Array]
    noise_free_2norm: dict[str, Array]
    noise_free_peak: dict[str, Array]
    noise_free_error: dict[str, Array]
    local_error_2norm: Array
    optimum_refinement: Array


class _Setup:
    """Reference, Ψ and the twin template of one process."""

    def __init__(self, config: CS2Config) -> None:
        self.config = config
        self.template = WirebonderTwin(config.twin, noise=config.noise)
        params = config.twin
        self.profiles = cs2_reference(params.ts, params, config.motion)
        self.reference = sample_reference(self.profiles, params.ts)
        self.psi = cs2_basis(time_shift=config.basis_time_shift).matrix(self.profiles, ts=params.ts)  # (N, 2, nθ)
        self.noise_free = seeded_twin(self.template, 0, noise=False)


def optimum_theta(config: CS2Config, position_m: Array, setup: _Setup | None = None) -> tuple[Array, Array, Array]:
    """θ* at ``position_m`` with the frozen true loop: (θ* (nθ,), S r (N, 2), J = SGΨ (N, 2, nθ))."""
    work = _Setup(config) if setup is None else setup
    loop = work.template.frozen_loop(position_m)
    sr = loop.sensitivity(work.reference)
    j = loop.process_sensitivity(work.psi)
    n_theta = j.shape[-1]
    theta = scipy.linalg.lstsq(j.reshape(-1, n_theta), sr.reshape(-1), lapack_driver="gelsd")[0]
    return theta, sr, j


def run_theta(
    twin: WirebonderTwin, position_m: Array, reference: Array, psi: Array, theta: Array, trials: int
) -> Array:
    """Errors (trials, N, 2) of ``trials`` trials with feedforward Ψθ at ``position_m`` on ``twin``."""
    f = psi @ np.asarray(theta, dtype=float)
    return np.array([twin.run_trial(position_m, reference, f).error for _ in range(trials)])


def _one_position(setup: _Setup, position_m: Array, given: Mapping[str, Array]) -> PositionResult:
    config = setup.config
    first, last = config.data_trials
    history = run_ilc(config, setup.template, position_m)
    closed, _, j = optimum_theta(config, position_m, setup)
    pinv = np.linalg.pinv(j.reshape(-1, j.shape[-1]))
    optimum, path = closed, []
    for step in range(OPTIMUM_STEPS + 1):
        clean = run_theta(setup.noise_free, position_m, setup.reference, setup.psi, optimum, 1)[0]
        path.append(float(np.linalg.norm(clean)))
        if step < OPTIMUM_STEPS:
            optimum = optimum + pinv @ clean.reshape(-1)
    thetas = {**{k: np.asarray(v, dtype=float) for k, v in given.items()}}
    thetas["local_ilcbf"] = history.estimates(first, last).mean(axis=0)
    thetas["optimum"] = optimum
    thetas["optimum_closed_form"] = closed
    seed = position_seed(config.seed, config.twin.to_normalised(position_m), EVALUATE)
    m2, mp, mt, n2, npk, ne = {}, {}, {}, {}, {}, {}
    for name, theta in thetas.items():
        errors = run_theta(
            seeded_twin(setup.template, seed), position_m, setup.reference, setup.psi, theta, config.eval_trials
        )
        norms = np.linalg.norm(errors, axis=1)  # (trials, 2)
        mt[name], m2[name] = norms, norms.mean(axis=0)
        mp[name] = np.max(np.abs(errors), axis=1).mean(axis=0)
        clean = run_theta(setup.noise_free, position_m, setup.reference, setup.psi, theta, 1)[0]
        ne[name], n2[name], npk[name] = clean, np.linalg.norm(clean, axis=0), np.max(np.abs(clean), axis=0)
    local = np.linalg.norm(history.errors, axis=1)
    return PositionResult(position_m, thetas, m2, mp, mt, n2, npk, ne, local, np.array(path))


def _position_task(task: tuple[CS2Config, Array, dict[str, Array], _Setup | None]) -> PositionResult:
    """One test position of :func:`evaluate_positions` (a task of :func:`gpff.parallel.map_tasks`)."""
    config, position_m, given, setup = task
    with threadpool_limits(limits=1, user_api="blas"):
        return _one_position(_Setup(config) if setup is None else setup, position_m, given)


def evaluate_positions(
    config: CS2Config,
    positions_m: Array,
    given: list[dict[str, Array]],
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    scheduler: str | None = None,
) -> list[PositionResult]:
    """Evaluate every method at every position, here, in ``jobs`` worker processes or on a Dask cluster.

    Parameters
    ----------
    config
        The study configuration.
    positions_m : ndarray, shape (n, 2)
        Test positions, m.
    given
        Per position, method → θ of the methods known beforehand (position independent, the GPs);
        local ILCBF and the optimum are added here.
    jobs
        Worker processes (>= 1; joblib, :func:`gpff.parallel.map_tasks`); the results do not depend on it.
    progress
        Called with the number of positions done.
    scheduler
        Address of a Dask scheduler (``tcp://host:port``; the ``dask`` extra): the positions run on its
        workers, ``jobs`` is then not used; the results are the same.

    Returns
    -------
    list of PositionResult
        In the order of ``positions_m``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer number of processes, got {jobs!r}")
    pos = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    setup = None
    if jobs == 1 and scheduler is None:  # in this process: one set-up for every position
        with threadpool_limits(limits=1, user_api="blas"):
            setup = _Setup(config)
    tasks = [(config, p, g, setup) for p, g in zip(pos, given)]
    return map_tasks(_position_task, tasks, jobs=int(jobs), scheduler=scheduler, progress=progress)

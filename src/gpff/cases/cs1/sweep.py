"""Per-position work of CS1: local ILCBF (noisy learning) and the noise-free loop data.

At each position p the sweep records, from the true loop at p,

* ``S r`` (N,) and ``J = SG Ψ`` (N, nθ): with them the noise-free error of *any*
  parameter vector is ``e(θ) = S r − J θ`` (the loop is linear), so every
  feedforward method is evaluated exactly without another simulation;
* the local ILCBF run (same position-independent model, same trials, with
  measurement noise seeded by position): θ after the last trial and the
  measured error 2-norm per trial;
* the optimum of this basis, ``θ* = argmin_θ ‖S r − J θ‖`` (least squares).

Positions are independent, so they are computed in chunks, here, in worker
processes or on a Dask cluster (:func:`gpff.parallel.map_tasks`); BLAS runs
single-threaded inside the sweep, so the results are bit-identical for any
number of jobs and on any cluster.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.setup import Setup
from gpff.parallel import map_tasks

__all__ = ["SweepData", "run_sweep", "sweep_chunk"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SweepData:
    """Loop data and local learning at n positions.

    Attributes
    ----------
    positions : ndarray, shape (n,)
        m.
    sr : ndarray, shape (n, N)
        ``S r`` at each position, m (the feedback-only error).
    j : ndarray, shape (n, N, nθ)
        ``SG Ψ`` with the true loop, m per θ unit.
    theta_local : ndarray, shape (n, nθ)
        Local ILCBF: θ after the last trial.
    local_trial_2norm : ndarray, shape (n, n_trials)
        Measured (noisy) error 2-norm per local ILCBF trial, m.
    theta_optimum : ndarray, shape (n, nθ)
        ``argmin_θ ‖S r − J θ‖``.
    theta_fixed_point : ndarray, shape (n, nθ)
        Where ILCBF with the model converges, ``θ∞ = (P J)⁻¹ P S r`` with
        ``P = J_m⁺`` (noise free): the biased fixed point of docs/method.md, 'ILCBF'.
    contraction : ndarray, shape (n,)
        Spectral radius of ``I − P J``: how fast ILCBF approaches θ∞ (0 at the
        model position, < 1 where it converges).
    """

    positions: Array
    sr: Array
    j: Array
    theta_local: Array
    local_trial_2norm: Array
    theta_optimum: Array
    theta_fixed_point: Array
    contraction: Array

    def error(self, theta: Array) -> Array:
        """Noise-free errors ``S r − J θ`` for θ per position (n, nθ) or one θ (nθ,): (n, N), m."""
        th = np.broadcast_to(np.asarray(theta, dtype=float), (self.positions.size, self.j.shape[2]))
        return self.sr - np.einsum("pnk,pk->pn", self.j, th)

    def error_2norm(self, theta: Array) -> Array:
        """‖S r − J θ‖₂ per position, shape (n,), m."""
        return np.linalg.norm(self.error(theta), axis=1)

    def index(self, position: float) -> int:
        """Index of ``position`` (m) among :attr:`positions` (to 1 nm)."""
        hit = np.flatnonzero(np.abs(self.positions - position) <= 1e-9)
        if hit.size == 0:
            raise ValueError(f"position {position} m was not swept")
        return int(hit[0])

    @staticmethod
    def concatenate(parts: Sequence[SweepData]) -> SweepData:
        """Join chunks in the given order."""
        return SweepData(*(np.concatenate([getattr(p, f) for p in parts]) for f in SweepData.__dataclass_fields__))


def sweep_chunk(config: CS1Config, positions: Iterable[float], setup: Setup | None = None) -> SweepData:
    """Evaluate a chunk of positions (m) in this process (the unit of parallel work).

    Parameters
    ----------
    config
        The study configuration.
    positions
        Positions, m.
    setup
        A :class:`Setup` of ``config`` to reuse (built here if None).

    Returns
    -------
    SweepData
        For the given positions, in order.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        work = Setup(config) if setup is None else setup
        rows = [_one_position(work, float(p)) for p in positions]
    return SweepData(*(np.array(col) for col in zip(*rows)))


def _one_position(setup: Setup, position: float) -> tuple[Any, ...]:
    loop = setup.loop(position)
    history = setup.ilc.run(setup.machine(loop, position), [position], setup.profile)
    sr = loop.sensitivity(setup.reference)
    j = loop.process_sensitivity(setup.psi)
    optimum = scipy.linalg.lstsq(j, sr, lapack_driver="gelsd")[0]
    # fixed point of θ ← θ + P (S r − J θ): P (S r − J θ∞) = 0
    pj = setup.model_pinv @ j
    fixed = np.linalg.solve(pj, setup.model_pinv @ sr)
    rho = float(np.max(np.abs(np.linalg.eigvals(np.eye(pj.shape[0]) - pj))))
    return position, sr, j, history.theta[-1], history.error_2norm, optimum, fixed, rho


#: Chunks of a sweep on a Dask cluster (whose size is not known here): enough for a few dozen workers,
#: few enough that building a :class:`Setup` per chunk (0.1 s; a position takes 35 ms) stays small.
CLUSTER_CHUNKS = 40


def _sweep_task(task: tuple[CS1Config, Array, Setup | None]) -> SweepData:
    """One chunk of :func:`run_sweep` (a task of :func:`gpff.parallel.map_tasks`)."""
    config, chunk, setup = task
    return sweep_chunk(config, chunk, setup)


def run_sweep(
    config: CS1Config,
    positions: Array,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    scheduler: str | None = None,
) -> SweepData:
    """Evaluate every position, here, in ``jobs`` worker processes or on a Dask cluster.

    Parameters
    ----------
    config
        The study configuration.
    positions : ndarray, shape (n,)
        Positions, m.
    jobs
        Worker processes (joblib, :func:`gpff.parallel.map_tasks`), >= 1; 1 runs here.
    progress
        Called with the number of positions done after every chunk (e.g.
        :meth:`gpff.progress.ProgressBar.update_to`).
    scheduler
        Address of a Dask scheduler (``tcp://host:port``; the ``dask`` extra): the chunks run on its
        workers, ``jobs`` is then not used.

    Returns
    -------
    SweepData
        In the order of ``positions``; identical for every ``jobs`` and on a cluster.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer number of processes, got {jobs!r}")
    pos = np.asarray(positions, dtype=float)
    # ~20 chunks for a smooth progress display, at least 4 per worker for balance
    n_chunks = CLUSTER_CHUNKS if scheduler is not None else max(20, 4 * int(jobs))
    size = max(1, math.ceil(pos.size / n_chunks))
    chunks = [pos[i : i + size] for i in range(0, pos.size, size)]
    report = progress or (lambda _done: None)
    setup = None
    if jobs == 1 and scheduler is None:  # in this process: one Setup for every chunk
        with threadpool_limits(limits=1, user_api="blas"):
            setup = Setup(config)
    parts = map_tasks(
        _sweep_task,
        [(config, chunk, setup) for chunk in chunks],
        jobs=int(jobs),
        scheduler=scheduler,
        progress=lambda done: report(min(done * size, pos.size)),  # chunks are of `size`, the last one shorter
    )
    return SweepData.concatenate(parts)

"""The design study end to end: the evaluation sweep once, the runs, the errors, the summaries (metrics.json).

Keys of ``DesignStudyResult.metrics`` (SI units; arrays as lists; R runs, n evaluation positions):

- ``variants`` (names, in order) and ``labels``; ``positions_m`` (n,);
- ``variant``: per variant ``worst_case_error_m`` (max over position of ‖e‖₂), ``end_error_m``
  (the larger of ‖e‖₂ at the two ends of the evaluation range, ±250 mm), ``mean_error_m``
  (mean over position), each ``{"runs": (R,), "summary": {median, q1, q3, mean, min, max, std,
  runs}}``; ``minus_end_error_m``, ``plus_end_error_m``, ``worst_case_position_m`` (R,);
  ``design_positions_m`` (R, n_positions) and ``designs`` (the distinct designs with their run
  counts); ``error_2norm_m``: ``median``, ``q1``, ``q3`` over the runs at every position (n,);
- ``winner``: per metric (``worst_case_error_m``, ``end_error_m``, ``mean_error_m``) the
  :func:`~gpff.cases.study.design.summary.winner` record (its ``statement`` is the verdict);
  ``winner_by_kernel``: the same among the three designs of each kernel (the article's question:
  which design, for a given kernel);
- ``hyperparameters``: per kernel ``signal_variance``, ``length_scale_m``, ``noise_variance`` (R,)
  and ``length_scale_at_bound`` (fraction of runs with ℓ on a bound of AutoBounds);
- ``acceleration_parameter_kg`` (R,); ``reference``: the optimum of the basis and local ILCBF
  (CS1's seed), noise free, with their worst-case, end and mean errors;
- ``findings``: ``identical_designs`` (pairs of variants of one kernel that learn at the same
  positions in every run, hence tie exactly), ``worst_case_at_an_end`` (per variant, the fraction of
  runs whose worst case is at an end of the range), ``length_scale_at_bound`` (per kernel);
- ``config``, ``seed``, ``runs``, ``runtime_s``, ``timings_s``, ``gpff_version``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gpff import __version__
from gpff.cases._shared import jsonable
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.sweep import SweepData, sweep_chunk
from gpff.cases.study.design.choices import KERNEL_KINDS, variant_label
from gpff.cases.study.design.config import DesignStudyConfig
from gpff.cases.study.design.runs import RunResult, RunTask, run_one
from gpff.cases.study.design.summary import summary_statistics, winner
from gpff.gp import AutoBounds
from gpff.parallel import map_tasks

__all__ = ["METRICS", "DesignStudyResult", "evaluation_sweep", "run_design_study", "sweep_task"]

Array = NDArray[np.float64]
#: The per-run metrics, each summarised per variant and judged by :func:`~gpff.cases.study.design.summary.winner`.
METRICS = ("worst_case_error_m", "end_error_m", "mean_error_m")


@dataclass(frozen=True, eq=False)
class DesignStudyResult:
    """Outcome of :func:`run_design_study`.

    Attributes
    ----------
    config : DesignStudyConfig
    metrics : dict
        JSON-compatible results, the content of metrics.json (keys in this module's docstring).
    sweep : SweepData
        The noise-free loop data at the evaluation positions (computed once).
    errors : ndarray, shape (R, n_variants, n)
        ‖e‖₂ of every run's GP feedforward of every variant at every evaluation position, m.
    runs : list of RunResult
    """

    config: DesignStudyConfig
    metrics: dict[str, Any]
    sweep: SweepData
    errors: Array
    runs: list[RunResult]


def sweep_task(task: tuple[CS1Config, tuple[float, ...]]) -> SweepData:
    """One chunk of the evaluation sweep (:func:`gpff.cases.cs1.sweep.sweep_chunk`): (config, positions in m)."""
    config, positions = task
    return sweep_chunk(config, positions)


def evaluation_sweep(
    config: CS1Config,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> SweepData:
    """CS1's evaluation sweep (S r, J = SGΨ, the optimum, local ILCBF) at every evaluation position, via map_tasks.

    ``progress`` is called with the number of positions done. The result does not depend on
    ``jobs`` or ``scheduler``.
    """
    x = config.evaluation_positions
    size = max(1, math.ceil(x.size / 20))
    chunks = [tuple(float(p) for p in x[i : i + size]) for i in range(0, x.size, size)]
    sizes = np.cumsum([len(c) for c in chunks])
    report = progress or (lambda _done: None)
    parts = map_tasks(
        sweep_task,
        [(config, c) for c in chunks],
        jobs=jobs,
        scheduler=scheduler,
        progress=lambda done: report(int(sizes[done - 1])),
    )
    return SweepData.concatenate(parts)


def run_design_study(
    config: DesignStudyConfig | None = None,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
    sweep_progress: Callable[[int], None] | None = None,
) -> DesignStudyResult:
    """Run the design study: the sweep once, then ``config.runs`` runs through :func:`gpff.parallel.map_tasks`.

    Parameters
    ----------
    config
        None: ``DesignStudyConfig()`` (CS1's set-up, the default number of runs, seed 0).
    jobs
        Local worker processes (1: this process); the results do not depend on it.
    scheduler
        Address of a Dask scheduler (passed to :func:`gpff.parallel.map_tasks`).
    progress
        Called with the number of runs done.
    sweep_progress
        Called with the number of evaluation positions done.

    Returns
    -------
    DesignStudyResult
    """
    config = DesignStudyConfig() if config is None else config
    started = time.perf_counter()
    sweep = evaluation_sweep(config.cs1, jobs=jobs, scheduler=scheduler, progress=sweep_progress)
    swept = time.perf_counter()
    tasks = [RunTask(config, r) for r in range(config.runs)]
    runs = map_tasks(run_one, tasks, jobs=jobs, scheduler=scheduler, progress=progress)
    ran = time.perf_counter()
    errors = run_errors(config, sweep, runs)
    metrics = _metrics(config, sweep, runs, errors)
    metrics["runtime_s"] = time.perf_counter() - started
    metrics["timings_s"] = {
        "evaluation_sweep": swept - started,
        "runs": ran - swept,
        "per_run": (ran - swept) / config.runs,
        "summaries": time.perf_counter() - ran,
        "jobs": int(jobs),
        "scheduler": scheduler,
        "evaluation_positions": int(sweep.positions.size),
    }
    return DesignStudyResult(config, jsonable(metrics), sweep, errors, runs)


def run_errors(config: DesignStudyConfig, sweep: SweepData, runs: list[RunResult]) -> Array:
    """‖S r − J θ‖₂ at every position for every run and variant, shape (R, n_variants, n), m.

    θ at p is the run's centre k_fa with the variant's GP mean of k_fs at p (as CS1's GP feedforward).
    """
    acc, snap = config.acceleration_column, config.snap_column
    n = sweep.positions.size
    out = np.empty((len(runs), len(config.variants), n))
    for i, run in enumerate(runs):
        for v in range(len(config.variants)):
            theta = np.zeros((n, sweep.j.shape[2]))
            theta[:, acc] = run.acceleration
            theta[:, snap] = run.snap[v]
            out[i, v] = sweep.error_2norm(theta)
    return out


def _per_run(errors: Array) -> dict[str, Array]:
    """The metrics of one variant per run from its error curves (R, n)."""
    ends = errors[:, [0, -1]]
    return {
        "worst_case_error_m": np.max(errors, axis=1),
        "end_error_m": np.max(ends, axis=1),
        "mean_error_m": np.mean(errors, axis=1),
        "minus_end_error_m": ends[:, 0],
        "plus_end_error_m": ends[:, 1],
    }


def _designs(positions: Array) -> list[dict[str, Any]]:
    """The distinct designs (rows of positions, m, to 1 µm) with the number of runs that made each, most frequent first."""
    keys = [tuple(int(round(p * 1e6)) for p in row) for row in positions]
    counts: dict[tuple[int, ...], int] = {}
    for k in keys:
        counts[k] = counts.get(k, 0) + 1
    ordered = sorted(counts.items(), key=lambda kv: (-kv[1], keys.index(kv[0])))
    return [{"positions_m": [p * 1e-6 for p in k], "runs": c} for k, c in ordered]


def _reference(sweep: SweepData, theta: Array) -> dict[str, float]:
    err = sweep.error_2norm(theta)
    return {
        "worst_case_error_m": float(np.max(err)),
        "end_error_m": float(max(err[0], err[-1])),
        "mean_error_m": float(np.mean(err)),
    }


def _findings(
    config: DesignStudyConfig, runs: list[RunResult], per_variant: dict[str, Any], hyper: dict[str, Any]
) -> dict[str, Any]:
    """What explains the numbers: identical designs, where the worst case sits, fits at a bound."""
    names = config.variants
    identical = [
        [a, b]
        for i, a in enumerate(names)
        for b in names[i + 1 :]
        if a.rpartition("_")[2] == b.rpartition("_")[2]
        and all(
            np.allclose(np.sort(r.positions[i]), np.sort(r.positions[names.index(b)]), rtol=0.0, atol=1e-9)
            for r in runs
        )
    ]
    x = np.asarray(config.evaluation_positions)
    at_ends = {
        v: float(np.mean(np.isin(np.asarray(per_variant[v]["worst_case_position_m"]), [x[0], x[-1]]))) for v in names
    }
    return {
        "identical_designs": identical,
        "worst_case_at_an_end": at_ends,
        "length_scale_at_bound": {k: hyper[k]["length_scale_at_bound"] for k in KERNEL_KINDS},
    }


def _metrics(config: DesignStudyConfig, sweep: SweepData, runs: list[RunResult], errors: Array) -> dict[str, Any]:
    x = sweep.positions
    names = config.variants
    labels = {v: variant_label(v) for v in names}
    per_variant: dict[str, Any] = {}
    values: dict[str, dict[str, Array]] = {}
    for v, name in enumerate(names):
        e = errors[:, v, :]
        metrics = _per_run(e)
        values[name] = metrics
        positions = np.array([r.positions[v] for r in runs])
        q1, median, q3 = np.percentile(e, [25.0, 50.0, 75.0], axis=0)
        per_variant[name] = {
            **{m: {"runs": metrics[m], "summary": summary_statistics(metrics[m])} for m in METRICS},
            "minus_end_error_m": metrics["minus_end_error_m"],
            "plus_end_error_m": metrics["plus_end_error_m"],
            "worst_case_position_m": x[np.argmax(e, axis=1)],
            "design_positions_m": positions,
            "designs": _designs(positions),
            "error_2norm_m": {"median": median, "q1": q1, "q3": q3},
        }
    what = {
        "worst_case_error_m": "worst-case error",
        "end_error_m": "error at the beam ends",
        "mean_error_m": "mean error",
    }
    verdicts = {m: winner({n: values[n][m] for n in names}, names, labels, what[m]) for m in METRICS}
    by_kernel = {
        kind: {
            m: winner({n: values[n][m] for n in names if n.endswith(f"_{kind}")}, None, labels, what[m])
            for m in METRICS
        }
        for kind in KERNEL_KINDS
    }
    hyper = np.array([r.hyperparameters for r in runs])  # (R, kernels, 3)
    bounds = AutoBounds().length_scale
    dom_lo, dom_hi = config.cs1.beam.domain
    length = float(dom_hi - dom_lo)  # AutoBounds scales the length-scale bounds by the domain width
    lo, hi = bounds[0] * length, bounds[1] * length
    hyperparameters = {
        kind: {
            "signal_variance": hyper[:, k, 0],
            "length_scale_m": hyper[:, k, 1],
            "noise_variance": hyper[:, k, 2],
            "length_scale_bounds_m": [lo, hi],
            "length_scale_at_bound": float(
                np.mean((hyper[:, k, 1] <= lo * (1 + 1e-6)) | (hyper[:, k, 1] >= hi * (1 - 1e-6)))
            ),
        }
        for k, kind in enumerate(KERNEL_KINDS)
    }
    return {
        "findings": _findings(config, runs, per_variant, hyperparameters),
        "variants": list(names),
        "labels": labels,
        "positions_m": x,
        "variant": per_variant,
        "winner": verdicts,
        "winner_by_kernel": by_kernel,
        "hyperparameters": hyperparameters,
        "acceleration_parameter_kg": np.array([r.acceleration for r in runs]),
        "reference": {
            "optimum": _reference(sweep, sweep.theta_optimum),
            "local_ilcbf": _reference(sweep, sweep.theta_local),
        },
        "config": config.describe(),
        "seed": config.seed,
        "runs": config.runs,
        "gpff_version": __version__,
    }

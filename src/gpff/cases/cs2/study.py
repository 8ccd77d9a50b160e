"""Run case study 2 end to end and collect its results as plain data (metrics.json; docs/cs2.md lists the keys).

Positions in metrics.json are normalised, (x, y) ∈ [−1, 1]²; errors in m, θ in its units
(kg, N s/m, kg s²); per-axis tables are ``{"x": [...], "y": [...]}`` over the test positions.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gpff import __version__
from gpff.cases._shared import jsonable
from gpff.cases.cs2.campaigns import learn_campaign
from gpff.cases.cs2.choices import DESIGNS, PARAMETER_NAMES
from gpff.cases.cs2.claims import claim_numbers, judge
from gpff.cases.cs2.config import CS2Config
from gpff.cases.cs2.evaluation import METHODS, PositionResult, _Setup, evaluate_positions, optimum_theta, run_theta
from gpff.cases.cs2.training import Training, final_model
from gpff.cases.cs2.validation import gp_maps, kmfc_validation, ripple_peak_to_peak, y_variation_ratio
from gpff.machines.wirebonder import kmfc
from gpff.parallel import map_tasks

__all__ = ["CS2Result", "run_cs2"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CS2Result:
    """Outcome of :func:`run_cs2`: the configuration, metrics.json's content, and the raw results."""

    config: CS2Config
    metrics: dict[str, Any]
    trainings: dict[str, Training]
    positions: list[PositionResult]


#: ``progress(phase, done, total)``: the phase's name and how far it is.
Progress = Callable[[str, int, int], None]


def _learn_one(
    config: CS2Config, driver: str, campaign_dir: Path | None, progress: Callable[[int], None] | None = None
) -> Training:
    where = None if campaign_dir is None else campaign_dir / driver
    with threadpool_limits(limits=1, user_api="blas"):
        return learn_campaign(config, driver, where, progress=progress)


def _learn_task(task: tuple[CS2Config, str, Path | None, Callable[[int], None] | None]) -> Training:
    """One design's campaign (a task of :func:`gpff.parallel.map_tasks`)."""
    return _learn_one(*task)


def learn_designs(
    config: CS2Config, jobs: int = 1, progress: Progress | None = None, campaign_dir: Path | None = None
) -> dict[str, Training]:
    """Both designs' learning, each a campaign on the twin (:func:`~gpff.cases.cs2.campaigns.learn_campaign`).

    The two campaigns run in parallel processes when ``jobs`` > 1; their stores are kept in
    ``campaign_dir/<driver>`` (None: temporary). They run on this machine (their stores are written
    where the command's output is), also when the evaluation goes to a Dask cluster.

    ``progress("learning", done, total)`` counts positions (per position with one job, per design with more).
    """
    report = progress or (lambda _phase, _done, _total: None)
    n, total = config.n_positions, config.n_positions * len(DESIGNS)
    tasks: list[tuple[CS2Config, str, Path | None, Callable[[int], None] | None]]
    if jobs == 1:

        def counter(offset: int) -> Callable[[int], None]:
            return lambda done: report("learning", offset + done, total)

        tasks = [(config, d, campaign_dir, counter(k * n)) for k, d in enumerate(DESIGNS)]
    else:  # worker processes: no callback inside the tasks, progress per design
        tasks = [(config, d, campaign_dir, None) for d in DESIGNS]
    trainings = map_tasks(
        _learn_task,
        tasks,
        jobs=int(jobs),
        progress=None if jobs == 1 else lambda done: report("learning", n * done, total),
    )
    return dict(zip(DESIGNS, trainings))


def run_cs2(
    config: CS2Config | None = None,
    jobs: int = 1,
    progress: Progress | None = None,
    campaign_dir: Path | None = None,
    scheduler: str | None = None,
) -> CS2Result:
    """Run CS2: both sequential-MI designs, the GPs, the evaluation at the test positions, the calibration, the claims.

    Parameters
    ----------
    config
        Study configuration; None: ``CS2Config()``, the article's set-up (docs/cs2.md).
    jobs
        Worker processes (the two designs' learning, the test positions); results do not depend on it.
    progress
        ``progress(phase, done, total)``: ``"learning"`` (positions of both designs), ``"evaluation"``
        (test positions), ``"validation"`` (0 of 1, then 1).
    campaign_dir
        Where the two design campaigns keep their stores (``<dir>/joint``, ``<dir>/y_acceleration``;
        ``gpff campaign status/report`` work on them; a repeated run with the same settings resumes
        them); None: temporary folders.
    scheduler
        Address of a Dask scheduler (``tcp://host:port``; the ``dask`` extra): the evaluation at the test
        positions runs on its workers; the learning stays here, in ``jobs`` processes (its campaigns write
        their stores into ``campaign_dir``). None: everything here. Results do not depend on it.

    Returns
    -------
    CS2Result
    """
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer number of processes, got {jobs!r}")
    config = CS2Config() if config is None else config
    say = progress or (lambda _phase, _done, _total: None)
    started = time.perf_counter()
    trainings = learn_designs(config, jobs, say, campaign_dir)
    learned = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        models = {d: final_model(config, t) for d, t in trainings.items()}
        main = trainings[config.default_design]
        centre = main.estimates[0].mean(axis=0)
        tests = config.test_positions_m
        given = []
        for p in tests:
            row = {"position_independent": centre}
            row.update({f"gp:{d}": m.predict(p.reshape(1, 2))[0] for d, m in models.items()})
            given.append(row)
    n_tests = tests.shape[0]
    say("evaluation", 0, n_tests)
    results = evaluate_positions(
        config, tests, given, jobs=jobs, progress=lambda done: say("evaluation", done, n_tests), scheduler=scheduler
    )
    evaluated = time.perf_counter()
    say("validation", 0, 1)
    with threadpool_limits(limits=1, user_api="blas"):
        setup = _Setup(config)
        theta_c_opt = optimum_theta(config, np.zeros(2), setup)[0]
        validation = kmfc_validation(config, models)
        maps = gp_maps(config, models, (0, 2))
        stds = {d: m.predict(tests, return_std=True)[1] for d, m in models.items()}
        metrics = _metrics(config, trainings, results, theta_c_opt, validation, maps, stds)
        metrics["time_domain"] = _time_domain(config, setup, results, models[config.default_design], metrics)
    validated = time.perf_counter()
    say("validation", 1, 1)
    metrics["runtime_s"] = validated - started
    inside = {
        k: sum(t.timings_s.get(k, 0.0) for t in trainings.values())
        for k in ("trials", "gp_fits_and_design", "final_fit")
    }
    metrics["timings_s"] = {
        "learning": learned - started,
        "learning_trials": inside["trials"],
        "learning_gp_fits_and_design": inside["gp_fits_and_design"],
        "learning_final_fits": inside["final_fit"],
        "evaluation": evaluated - learned,
        "validation": validated - evaluated,
        "jobs": int(jobs),
        "scheduler": "local" if scheduler is None else scheduler,
    }
    plain = jsonable(metrics)
    plain["claims"] = jsonable(claim_numbers(plain))
    plain["claims"].update(jsonable(judge(plain)))
    return CS2Result(config, plain, trainings, results)


def _table(results: list[PositionResult], field: str, method: str) -> dict[str, Array]:
    values = np.array([getattr(r, field)[method] for r in results])  # (n, 2)
    return {"x": values[:, 0], "y": values[:, 1]}


def _metrics(
    config: CS2Config,
    trainings: dict[str, Training],
    results: list[PositionResult],
    theta_c_opt: Array,
    validation: dict[str, Any],
    maps: dict[str, Any],
    stds: dict[str, Array],
) -> dict[str, Any]:
    default = config.default_design
    main = trainings[default]
    ptp = ripple_peak_to_peak(config, theta_c_opt)
    fields = {
        "error_2norm": "measured_2norm",
        "error_2norm_noise_free": "noise_free_2norm",
        "error_peak": "measured_peak",
        "error_peak_noise_free": "noise_free_peak",
    }

    def name(method: str, design: str = default) -> str:
        return f"gp:{design}" if method == "gp" else method

    out: dict[str, Any] = {
        "training_positions": main.positions,
        "training_positions_by_design": {d: t.positions for d, t in trainings.items()},
        "test_positions": np.array(config.test_positions),
        **{key: {m: _table(results, f, name(m)) for m in METHODS} for key, f in fields.items()},
    }
    optimum = np.array([r.theta["optimum"] for r in results])
    out["theta"] = {m: np.array([r.theta[name(m)] for r in results]) for m in METHODS}
    out["theta_names"] = list(PARAMETER_NAMES)
    out["ripple_peak_to_peak"] = ptp
    out["parameter_error_rel"] = {m: np.abs(out["theta"][m] - optimum) / ptp for m in METHODS}
    local = out["theta"]["local_ilcbf"]
    out["by_design"] = {}
    for d in trainings:
        theta = np.array([r.theta[f"gp:{d}"] for r in results])
        out["by_design"][d] = {
            **{key: _table(results, f, f"gp:{d}") for key, f in fields.items()},
            "theta": theta,
            "parameter_error_rel": np.abs(theta - optimum) / ptp,
            "interpolation_error_rel": np.abs(theta - local) / ptp,
            "gp_std_rel": stds[d] / ptp,
            "interpolation_error_in_std": np.abs(theta - local) / stds[d],
        }
    k = kmfc(config.test_positions_m, config.twin)
    out["kmfc_change_at_test"] = k / kmfc(np.zeros(2), config.twin)[None, :] - 1.0
    out["optimum_refinement"] = np.array([r.optimum_refinement for r in results])
    out["theta_optimum_closed_form"] = np.array([r.theta["optimum_closed_form"] for r in results])
    out["error_2norm_noise_free_optimum_closed_form"] = _table(results, "noise_free_2norm", "optimum_closed_form")
    out["local_ilcbf_trial_2norm"] = np.array([r.local_error_2norm for r in results])
    out["kmfc_validation"] = validation
    out["gp_maps"] = maps
    out["gp_x_y_variation_ratio"] = y_variation_ratio(maps[default]["0"]["mean"])
    centre = main
    out["ilc_center"] = {
        "position": centre.positions[0],
        "error_2norm": {"x": centre.error_2norm[0, :, 0], "y": centre.error_2norm[0, :, 1]},
        "theta": centre.theta[0, 1:],
        "theta_names": list(PARAMETER_NAMES),
    }
    out["designs"] = {
        d: {
            "parameters": list(t.parameters),
            "positions": t.positions,
            "gains_nats": t.gains,
            "hyperparameters": t.hyperparameters,
            "decision_hyperparameters": t.decision_hyperparameters,
            "warnings": list(t.warnings),
            "training_error_2norm_last": t.error_2norm[:, -1, :],
        }
        for d, t in trainings.items()
    }
    out["reference"] = {"n_samples": int(_Setup(config).reference.shape[0]), "ts_s": config.twin.ts}
    out["config"] = config.describe()
    out["seed"] = config.seed
    out["gpff_version"] = __version__
    return out


def _time_domain(
    config: CS2Config, setup: _Setup, results: list[PositionResult], model: Any, metrics: dict[str, Any]
) -> dict[str, Any]:
    """Noise-free errors over time at the test position with the largest measured gain, with GP mean ± σ."""
    pi = np.column_stack([metrics["error_2norm"]["position_independent"][a] for a in ("x", "y")])
    gp = np.column_stack([metrics["error_2norm"]["gp"][a] for a in ("x", "y")])
    gain = np.mean(pi / gp, axis=1)
    i = int(np.argmax(gain))
    r = results[i]
    p = r.position_m.reshape(1, 2)
    mean, std = model.predict(p, return_std=True)
    errors = {m: r.noise_free_error[f"gp:{config.default_design}" if m == "gp" else m] for m in METHODS}
    band = {}
    for label, sign in (("plus_sigma", 1.0), ("minus_sigma", -1.0)):
        theta = mean[0] + sign * std[0]
        band[label] = run_theta(setup.noise_free, r.position_m, setup.reference, setup.psi, theta, 1)[0]
    n = setup.reference.shape[0]
    return {
        "index": i,
        "position": np.array(config.test_positions[i]),
        "gain": gain,
        "time_s": np.arange(n) * config.twin.ts,
        "error": {m: {"x": e[:, 0], "y": e[:, 1]} for m, e in errors.items()},
        "gp_band": {k: {"x": e[:, 0], "y": e[:, 1]} for k, e in band.items()},
        "gp_theta_mean": mean[0],
        "gp_theta_std": std[0],
    }

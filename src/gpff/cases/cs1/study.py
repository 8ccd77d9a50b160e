"""Run case study 1 end to end and collect its results as plain data (metrics.json).

Keys of ``CS1Result.metrics`` (SI units; arrays as lists; n = evaluation positions):

- ``positions_m`` (n,); ``error_2norm_m``: method → (n,) noise-free ‖e‖₂, m, for
  :data:`~gpff.cases.cs1.evaluation.METHODS`;
- ``training_positions_m``: ``grid`` and ``mi`` (order chosen, default kernel);
- ``snap_parameter``: ``positions_m``, ``gp_{grid,mi}_{mean,std}``, ``local_ilcbf``,
  ``optimum``, ``ilcbf_fixed_point``, ``minus_m2_compliance`` (n,) in kg s², and the
  ``training`` data of both GPs;
- ``acceleration_parameter_kg`` and ``centre_theta`` (nθ,): the centre ILC's θ;
- ``ilc_center``: ``error_2norm_m`` per trial, ``theta`` after each trial,
  ``theta_used`` in each trial, ``parameter_names``;
- ``beam``: ``mass_kg``, ``natural_frequencies_hz``, ``excited``, ``damping``,
  ``compliance_m_per_n`` (n,), ``compliance_nodes_m``;
- ``bode``, ``time_domain`` (focus position), ``local_ilcbf_trial_2norm_m`` (n, trials),
  ``ilcbf_fixed_point``;
- ``kernels``: per kernel the design (picks, gains, δ per step), hyperparameters,
  GP curves and error summaries; ``gp``: the reported kernel and noise handling;
- ``claims``: the numbers behind every claim of the article, the thresholds, the
  ``verdicts`` and the ``findings`` (:mod:`gpff.cases.cs1.claims`); ``reference``; ``config``;
- ``seed``, ``runtime_s``, ``timings_s``, ``gpff_version``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from gpff import __version__
from gpff.campaign.config import CampaignConfig
from gpff.cases._shared import jsonable
from gpff.cases.cs1 import evaluation as ev
from gpff.cases.cs1.campaigns import TrainingResult, kernel_spec, run_training_campaign, training_config
from gpff.cases.cs1.claims import claim_numbers, judge
from gpff.cases.cs1.config import CS1Config
from gpff.cases.cs1.interpolation import KernelStudy, design_and_fit, fit_snap_gp, ilc_estimate_covariance
from gpff.cases.cs1.setup import Setup
from gpff.cases.cs1.sweep import SweepData, run_sweep, sweep_chunk
from gpff.gp import ParameterModel
from gpff.ilc import ILCHistory

__all__ = ["CS1Result", "jsonable", "run_cs1"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CS1Result:
    """Outcome of :func:`run_cs1`.

    Attributes
    ----------
    config : CS1Config
        The configuration used.
    metrics : dict
        JSON-compatible results (lists, floats, strings; SI units), the content
        of metrics.json; docs/cs1.md lists the keys.
    sweep : SweepData
        Raw loop data at the evaluation positions (S r, J, θ's) for checks.
    kernels : dict
        Kernel name → :class:`~gpff.cases.cs1.interpolation.KernelStudy` (fitted models).
    """

    config: CS1Config
    metrics: dict[str, Any]
    sweep: SweepData
    kernels: dict[str, KernelStudy]


def run_cs1(
    config: CS1Config | None = None,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    campaign_dir: Path | None = None,
    scheduler: str | None = None,
) -> CS1Result:
    """Run CS1: centre ILC, grid and MI training campaigns, GPs, the evaluation sweep, the claims.

    Parameters
    ----------
    config
        Study configuration; None: ``CS1Config()``, the article's set-up (docs/cs1.md).
    jobs
        Worker processes for the evaluation sweep; results do not depend on it.
    progress
        Called with the number of evaluation positions done.
    campaign_dir
        Folder for the training campaigns' stores (``grid/``, ``mi-<kernel>/``);
        None runs them in a temporary folder.
    scheduler
        Address of a Dask scheduler (``tcp://host:port``; the ``dask`` extra): the evaluation sweep runs
        on its workers (``jobs`` is then not used); results do not depend on it. None: here.

    Returns
    -------
    CS1Result
    """
    started = time.perf_counter()
    config = CS1Config() if config is None else config
    orders = list(config.basis_orders)
    if 2 not in orders or 4 not in orders:
        raise ValueError(f"basis_orders must contain 2 (acceleration) and 4 (snap), got {config.basis_orders}")
    acc, snap = orders.index(2), orders.index(4)
    with threadpool_limits(limits=1, user_api="blas"):
        setup = Setup(config)
        centre = setup.ilc.run(setup.machine(setup.loop(0.0), 0.0), [0.0], setup.profile)
        grid = _grid_training(config, campaign_dir)
        ilc_var = max(
            float(ilc_estimate_covariance(setup, setup.loop(p), config.noise_std, config.n_trials)[snap, snap])
            for p in config.grid
        )

        def learn(name: str, grid_model: ParameterModel, noise: float) -> TrainingResult:
            return _mi_training(config, campaign_dir, name, grid_model, noise)

        kernels = {
            k: design_and_fit(config, k, grid.theta[:, snap], ilc_var, learn, snap) for k in config.compare_kernels
        }
        dd_model = _datadriven_gp(config, campaign_dir, kernels[config.kernel], snap)
        focus = sweep_chunk(config, [config.focus_position], setup)
    trained = time.perf_counter()
    sweep = run_sweep(config, config.evaluation_positions, jobs=jobs, progress=progress, scheduler=scheduler)
    swept = time.perf_counter()
    metrics = _metrics(config, setup, centre, sweep, focus, kernels, dd_model, acc, snap, ilc_var)
    metrics["runtime_s"] = time.perf_counter() - started
    metrics["timings_s"] = {
        "learning_and_design": trained - started,
        "evaluation_sweep": swept - trained,
        "jobs": int(jobs),
        "scheduler": "local" if scheduler is None else scheduler,
        "evaluation_positions": int(sweep.positions.size),
    }
    plain = jsonable(metrics)
    plain["claims"].update(jsonable(judge(plain)))  # the verdicts, from the plain data a report renders
    return CS1Result(config, plain, sweep, kernels)


def _grid_training(config: CS1Config, campaign_dir: Path | None) -> TrainingResult:
    """The equidistant-grid training campaign (design: the listed positions)."""
    snap_kernel = kernel_spec(config.kernel, 1e-10, config.length_scale_init)  # not used by a listed design
    cfg = training_config(config, snap_kernel, 1e-15, positions=config.grid)
    where = None if campaign_dir is None else campaign_dir / "grid"
    return run_training_campaign(cfg, where, "training on the equidistant grid")


def _mi_config(
    config: CS1Config,
    name: str,
    grid_model: ParameterModel,
    noise: float,
    update: Literal["model", "data_driven"] = "model",
) -> CampaignConfig:
    """The a priori MI campaign of kernel ``name``: its snap GP has the grid model's hyperparameters, noise σ²."""
    base = grid_model.kernels_[0].kernel  # ConstantKernel · RBF inside the symmetric wrapper
    spec = kernel_spec(name, float(base.k1.constant_value), float(base.k2.length_scale))
    return training_config(config, spec, noise, update=update)


def _mi_training(
    config: CS1Config, campaign_dir: Path | None, name: str, grid_model: ParameterModel, noise: float
) -> TrainingResult:
    """The a priori MI training campaign of kernel ``name``: its decisions are the study's MI design."""
    where = None if campaign_dir is None else campaign_dir / f"mi-{name}"
    what = f"a priori MI design, {name} kernel, hyperparameters fitted on the grid"
    return run_training_campaign(_mi_config(config, name, grid_model, noise), where, what)


def _datadriven_gp(config: CS1Config, campaign_dir: Path | None, main: KernelStudy, snap: int) -> ParameterModel:
    """Beyond the article: the MI campaign again with the data-driven ILC update, and its snap GP.

    Same a priori design (hence the same picks) and the same grid-fitted hyperparameters; only the
    estimates change, from the biased fixed point of the model-based law towards the optimum.
    """
    cfg = _mi_config(config, main.name, main.grid_model, main.noise_variance, update="data_driven")
    where = None if campaign_dir is None else campaign_dir / f"mi-{main.name}-datadriven"
    result = run_training_campaign(cfg, where, f"a priori MI design, {main.name} kernel, data-driven ILC")
    return fit_snap_gp(
        config, main.name, result.positions, result.theta[:, snap], main.noise_variance, fixed_from=main.grid_model
    )


def _gp_curves(study: KernelStudy, x: Array, datadriven: ParameterModel | None = None) -> dict[str, Array]:
    models = {"gp_grid": study.grid_model, "gp_mi": study.mi_model}
    if datadriven is not None:
        models["gp_mi_datadriven"] = datadriven
    out: dict[str, Array] = {}
    for name, model in models.items():
        mean, std = model.predict(x.reshape(-1, 1), return_std=True)
        out[f"{name}_mean"], out[f"{name}_std"] = mean[:, 0], std[:, 0]
    return out


def _metrics(
    config: CS1Config,
    setup: Setup,
    centre: ILCHistory,
    sweep: SweepData,
    focus: SweepData,
    kernels: dict[str, KernelStudy],
    dd_model: ParameterModel,
    acc: int,
    snap: int,
    ilc_var: float,
) -> dict[str, Any]:
    beam, x = config.beam, sweep.positions
    theta_c = centre.theta[-1]
    main = kernels[config.kernel]
    curves = _gp_curves(main, x, dd_model)
    thetas = ev.method_parameters(
        sweep, theta_c, acc, snap, curves["gp_grid_mean"], curves["gp_mi_mean"], curves["gp_mi_datadriven_mean"]
    )
    errors = {name: sweep.error_2norm(thetas[name]) for name in ev.METHODS}
    fixed_point_error = sweep.error_2norm(sweep.theta_fixed_point)
    compliance = beam.compliance(x)
    return {
        "positions_m": x,
        "error_2norm_m": errors,
        "training_positions_m": {"grid": list(config.grid), "mi": main.mi_positions},
        "snap_parameter": {
            "positions_m": x,
            **curves,
            "local_ilcbf": sweep.theta_local[:, snap],
            "optimum": sweep.theta_optimum[:, snap],
            "ilcbf_fixed_point": sweep.theta_fixed_point[:, snap],
            "minus_m2_compliance": -(beam.mass**2) * compliance,
            "training": {
                "grid": _training(config.grid, kernels[config.kernel].grid_model),
                "mi": _training(main.mi_positions, main.mi_model),
                "mi_datadriven": _training(dd_model.positions_[:, 0], dd_model),
            },
        },
        "acceleration_parameter_kg": float(theta_c[acc]),
        "centre_theta": theta_c,
        "ilc_center": {
            "error_2norm_m": centre.error_2norm,
            "theta": centre.theta[1:],
            "theta_used": centre.theta[:-1],
            "parameter_names": list(setup.basis.names),
        },
        "beam": {
            "mass_kg": beam.mass,
            "natural_frequencies_hz": beam.natural_frequencies(),
            "excited": beam.mode_symmetry(),
            "damping": beam.damping_ratios(),
            "compliance_m_per_n": compliance,
            "compliance_nodes_m": ev.compliance_nodes(beam),
        },
        "bode": ev.bode(beam, config.bode_positions, config.bode_band),
        "local_ilcbf_trial_2norm_m": sweep.local_trial_2norm,
        "ilcbf_fixed_point": {
            "theta": sweep.theta_fixed_point,
            "error_2norm_m": fixed_point_error,
            "contraction": sweep.contraction,
        },
        "time_domain": _time_domain(config, focus, theta_c, acc, snap, main, dd_model),
        "kernels": {k: _kernel_summary(config, s, sweep, theta_c, snap, errors) for k, s in kernels.items()},
        "gp": {
            "kernel": config.kernel,
            "ilc_noise_variance": ilc_var,
            "noise_variance": main.noise_variance,
            "noise_floor": main.noise_floor,
            "refit_mi_hyperparameters": config.refit_mi_hyperparameters,
        },
        "claims": {
            **claim_numbers(config, x, errors, sweep, centre, kernels, compliance, snap),
            "local_vs_fixed_point": ev.ratio_summary(x, errors["local_ilcbf"], fixed_point_error, config.ends),
            "fixed_point_factor_vs_snap_ff": ev.ratio_summary(x, errors["snap_ff"], fixed_point_error, config.ends),
            "local_at_first_position": {
                "position_m": float(x[0]),
                "trial_2norm_m": sweep.local_trial_2norm[0],
                "best_trial": int(np.argmin(sweep.local_trial_2norm[0])) + 1,
                "contraction": float(sweep.contraction[0]),
            },
        },
        "reference": {
            "n_samples": setup.profile.n_samples,
            "duration_s": setup.profile.duration,
            "phase_durations_s": setup.profile.phase_durations,
        },
        "config": config.describe(),
        "seed": config.seed,
        "gpff_version": __version__,
    }


def _training(positions: Any, model: Any) -> dict[str, Any]:
    return {"positions_m": np.asarray(positions, dtype=float), "values": model.estimates_[:, 0]}


def _time_domain(
    config: CS1Config,
    focus: SweepData,
    theta_c: Array,
    acc: int,
    snap: int,
    main: KernelStudy,
    dd_model: ParameterModel,
) -> dict:
    p = np.array([config.focus_position])
    curves = _gp_curves(main, p, dd_model)
    thetas = ev.method_parameters(
        focus, theta_c, acc, snap, curves["gp_grid_mean"], curves["gp_mi_mean"], curves["gp_mi_datadriven_mean"]
    )
    errors = {name: focus.error(thetas[name])[0] for name in ev.METHODS}
    band = {}
    for which in ("grid", "mi"):
        for sign, label in ((1.0, "plus"), (-1.0, "minus")):
            theta = theta_c.copy()
            theta[snap] = curves[f"gp_{which}_mean"][0] + sign * curves[f"gp_{which}_std"][0]
            band[f"gp_{which}_{label}_sigma"] = focus.error(theta)[0]
    n = focus.sr.shape[1]
    return {
        "position_m": config.focus_position,
        "time_s": np.arange(n) * config.ts,
        "error_m": errors,
        "gp_band_error_m": band,
        "gp_snap": {k: float(v[0]) for k, v in curves.items()},
    }


def _kernel_summary(
    config: CS1Config, study: KernelStudy, sweep: SweepData, theta_c: Array, snap: int, errors: dict[str, Array]
) -> dict[str, Any]:
    curves = _gp_curves(study, sweep.positions)
    out: dict[str, Any] = {
        "mi_positions_m": study.mi_positions,
        "gains_nats": study.gains,
        "deltas": study.deltas,
        "candidates_m": config.candidates,
        "noise_variance": study.noise_variance,
        "noise_floor": study.noise_floor,
        "grid_hyperparameters": study.grid_model.hyperparameters_[0],
        "mi_hyperparameters": study.mi_model.hyperparameters_[0],
        "grid_log_marginal_likelihood": float(study.grid_model.log_marginal_likelihood_[0]),
        "prior_variance": study.grid_model.kernels_[0].diag(config.candidates.reshape(-1, 1)),
        "grid_hyperparameter_bounds": _bounds(study.grid_model.kernels_[0]),
        "least_correlated_with_start_m": _least_correlated(
            study.grid_model.kernels_[0], config.candidates, study.mi_positions[0]
        ),
        "design_warnings": list(study.warnings),
        **curves,
    }
    local = errors["local_ilcbf"]
    for which in ("grid", "mi"):
        theta = np.tile(theta_c, (sweep.positions.size, 1))
        theta[:, snap] = curves[f"gp_{which}_mean"]
        err = sweep.error_2norm(theta)
        out[f"error_2norm_gp_{which}_m"] = err
        out[f"gp_{which}_vs_local"] = ev.ratio_summary(sweep.positions, err, local, config.ends)
        out[f"gp_{which}_worst_m"] = float(np.max(err))
    picks = np.asarray(study.mi_positions, dtype=float)
    pair = [abs(a + b) for i, a in enumerate(picks) for b in picks[i + 1 :]]
    out["closest_mirror_pair_m"] = float(min(pair)) if pair else math.inf
    scales = [v for k, v in study.grid_model.hyperparameters_[0].items() if k.endswith("length_scale")]
    out["closest_mirror_pair_length_scales"] = out["closest_mirror_pair_m"] / float(np.min(scales)) if scales else None
    return out


def _bounds(kernel: Any) -> dict[str, list[float]]:
    """Hyperparameter name → [low, high] of a fitted kernel (value units, not log)."""
    return {
        h.name: np.exp(np.asarray(b, dtype=float)).ravel().tolist()
        for h, b in zip([h for h in kernel.hyperparameters if not h.fixed], kernel.bounds)
    }


def _least_correlated(kernel: Any, candidates: Array, start: float) -> float:
    """Candidate whose prior correlation with the start is smallest, m (explains the first MI pick)."""
    x = candidates.reshape(-1, 1)
    cross = kernel(x, np.array([[start]]))[:, 0]
    corr = np.abs(cross) / np.sqrt(kernel.diag(x) * kernel.diag(np.array([[start]]))[0])
    return float(candidates[int(np.argmin(corr))])

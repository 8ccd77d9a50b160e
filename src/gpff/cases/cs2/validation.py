"""CS2's validation of the GPs: the traditional motor-constant calibration, the GP along y = 0, the GP maps.

The article (§V) validates the GP of the x acceleration parameter against a traditional
calibration of the x motor's force constant K_x: the stroke is cut into segments, a small motion
is run in each and the control effort compared with the nominal one
(:func:`gpff.machines.wirebonder.calibrate_motor_constant`). With commands in N at the nominal
constant, the acceleration parameter is ``m · K_nominal / K``: it goes as 1/K, so the normalised
curves are anti-correlated with K (and correlated with 1/K).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from gpff.cases.cs2.config import CS2Config
from gpff.cases.cs2.training import CALIBRATE, position_seed, seeded_twin
from gpff.gp import ParameterModel
from gpff.machines.wirebonder import WirebonderTwin, calibrate_motor_constant, kmfc, kmfc_x

__all__ = ["correlation", "gp_maps", "kmfc_validation", "ripple_peak_to_peak", "y_variation_ratio"]

Array = NDArray[np.float64]

#: Points of the fine curves along y = 0 (figures).
FINE_POINTS = 201


def correlation(a: Array, b: Array) -> float:
    """Pearson correlation of two curves (their normalised shapes: offset and scale removed); NaN if one is flat."""
    u, v = (np.asarray(c, dtype=float) - np.mean(c) for c in (a, b))
    scale = float(np.sqrt((u @ u) * (v @ v)))
    return float(u @ v) / scale if scale > 0.0 else float("nan")  # NaN: a flat curve has no shape


def kmfc_validation(config: CS2Config, models: dict[str, ParameterModel]) -> dict[str, Any]:
    """Calibrate K_x along y = 0 on the twin and set the GPs of the x acceleration parameter beside it.

    Parameters
    ----------
    config
        The study configuration (twin, seed, ``calibration_segments``).
    models
        Design → its GPs fitted on all its data; ``config.default_design`` gives the main curves.

    Returns
    -------
    dict
        ``x`` (segment centres, normalised) and ``x_m``; ``kmfc_true``, ``kmfc_calibrated`` (N/A);
        ``gp_acceleration_x_mean``/``_std`` (kg) of the default design there; ``correlation``
        (GP mean vs calibrated K, calibrated vs true K, GP vs true 1/K, per design too); ``bias``
        (mean of K̂/K − 1) and ``max_abs_error_rel``; ``fine``: the same curves on 201 points.
    """
    par = config.twin
    twin = seeded_twin(WirebonderTwin(par, noise=config.noise), position_seed(config.seed, (0.0, 0.0), CALIBRATE))
    cal = calibrate_motor_constant(twin, par, axis="x", segments=config.calibration_segments, other=0.0)
    at = cal.positions
    k_true = kmfc_x(at, par)
    main = models[config.default_design]
    mean, std = main.predict(at, return_std=True)
    x_fine = np.linspace(-1.0, 1.0, FINE_POINTS)
    fine_m = np.column_stack([x_fine * par.half_range_x, np.zeros_like(x_fine)])
    fine: dict[str, Any] = {"x": x_fine, "kmfc_true": kmfc_x(fine_m, par)}
    corr_by_design = {}
    for name, model in models.items():
        m, s = model.predict(fine_m, return_std=True)
        fine[f"gp_{name}_mean"], fine[f"gp_{name}_std"] = m[:, 0], s[:, 0]
        corr_by_design[name] = correlation(model.predict(at)[:, 0], cal.k_estimate)
    rel = cal.k_estimate / k_true - 1.0
    return {
        "x": at[:, 0] / par.half_range_x,
        "x_m": at[:, 0],
        "kmfc_true": k_true,
        "kmfc_calibrated": cal.k_estimate,
        "k_nominal": cal.k_nominal,
        "gp_acceleration_x_mean": mean[:, 0],
        "gp_acceleration_x_std": std[:, 0],
        "correlation": {
            "gp_vs_calibrated": correlation(mean[:, 0], cal.k_estimate),
            "gp_vs_inverse_true": correlation(mean[:, 0], 1.0 / k_true),
            "calibrated_vs_true": correlation(cal.k_estimate, k_true),
            "gp_vs_calibrated_by_design": corr_by_design,
        },
        "bias": float(np.mean(rel)),
        "max_abs_error_rel": float(np.max(np.abs(rel))),
        "fine": fine,
    }


def gp_maps(config: CS2Config, models: dict[str, ParameterModel], parameters: tuple[int, ...]) -> dict[str, Any]:
    """GP posterior mean and std of ``parameters`` on the candidate grid, per design (normalised axes)."""
    grid = config.candidates_normalised
    at = config.twin.to_physical(grid)
    out: dict[str, Any] = {"x": np.unique(grid[:, 0]), "y": np.unique(grid[:, 1])}
    n = config.grid_points
    for name, model in models.items():
        mean, std = model.predict(at, return_std=True)
        out[name] = {
            str(p): {"mean": mean[:, p].reshape(n, n), "std": std[:, p].reshape(n, n)} for p in parameters
        }  # [ix, iy]
    return out


def y_variation_ratio(mean_map: Array) -> float:
    """How much a map [ix, iy] varies along y relative to along x: mean std over y / mean std over x."""
    m = np.asarray(mean_map, dtype=float)
    return float(np.mean(np.std(m, axis=1)) / np.mean(np.std(m, axis=0)))


def ripple_peak_to_peak(config: CS2Config, theta_centre_optimum: Array) -> Array:
    """Ripple peak-to-peak of every parameter over the range, in θ's units, (nθ,).

    Every basis parameter multiplies a force command given at the nominal motor constant, so it
    scales as ``K(0)/K(p)`` of its axis about its centre value: ``|θ*_l(0)| · ptp_p K_a(0)/K_a(p)``
    over the candidate grid (x parameters: K_x; y parameters: K_y).
    """
    par = config.twin
    k = kmfc(par.to_physical(config.candidates_normalised), par)
    k0 = kmfc(np.zeros(2), par)
    ptp = np.ptp(k0[None, :] / k, axis=0)  # (2,)
    axis_of = np.array([0, 0, 1, 1, 1])
    return np.abs(np.asarray(theta_centre_optimum, dtype=float)) * ptp[axis_of]

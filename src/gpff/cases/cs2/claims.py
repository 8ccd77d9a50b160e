"""CS2's claims: the article's §V statements as numbers of the study, their verdicts, and the default design.

:func:`claim_numbers` reduces the plain metrics (metrics.json content) to the numbers behind every
claim; :func:`judge` compares them with :data:`THRESHOLDS` (defined here once, recorded in
metrics.json next to the verdicts) and returns the verdicts. Both read plain data only, so a
saved metrics.json can be judged again. The report renders them and judges nothing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["THRESHOLDS", "ClaimThresholds", "claim_numbers", "compare_designs", "converged_trial", "judge"]

Array = NDArray[np.float64]
AXES = ("x", "y")
#: Columns of the acceleration parameters of x and y in θ.
ACCELERATION = {"x": 0, "y": 2}


@dataclass(frozen=True)
class ClaimThresholds:
    """Where each CS2 claim is decided (dimensionless).

    Attributes
    ----------
    converged_tolerance
        ILC has converged from the first trial after which the error 2-norm (both axes) stays within
        this fraction above its floor, the median over the data trials (noise makes the floor scatter).
    converged_by_trial
        The article: converged within about 8 trials.
    gp_vs_local_tolerance
        Measured GP error within this fraction of local ILCBF's, at every test position and axis.
    ripple_differs_rel
        The motor constant at a test position differs from the centre's when ``|K/K(0) − 1|`` is at
        least this; below it the ripple phase counts as the centre's.
    clearly_better_factor
        GP feedforward is clearly better than position-independent feedforward when the measured error
        2-norm is lower by at least this factor.
    gp_x_correlation_min
        |correlation| of the normalised GP of the x acceleration parameter and the calibrated K along y = 0.
    y_variation_max
        The x acceleration GP hardly varies along y: its mean varies along y by at most this fraction of
        its variation along x.
    peak_factor_min
        The article: the peak error is more than this factor lower than position-independent at one position.
    calibration_correlation_min
        |correlation| of the calibrated and the true K_x.
    tie_rel
        Two designs whose scores differ by less than this fraction tie.
    """

    converged_tolerance: float = 0.25
    converged_by_trial: int = 8
    gp_vs_local_tolerance: float = 0.15
    ripple_differs_rel: float = 0.01
    clearly_better_factor: float = 1.25
    gp_x_correlation_min: float = 0.95
    y_variation_max: float = 0.2
    peak_factor_min: float = 2.0
    calibration_correlation_min: float = 0.95
    tie_rel: float = 0.01


#: The thresholds of every CS2 claim.
THRESHOLDS = ClaimThresholds()


def converged_trial(error_2norm: Array, floor: float, tolerance: float = THRESHOLDS.converged_tolerance) -> int:
    """First trial (1-based) from which the error 2-norm stays within ``tolerance`` above ``floor``.

    ``len(error_2norm) + 1`` when the last trial lies outside the band (not converged).
    """
    e = np.asarray(error_2norm, dtype=float)
    outside = np.flatnonzero(e > (1.0 + tolerance) * floor)
    return int(outside[-1]) + 2 if outside.size else 1


def _axes(table: Mapping[str, Any]) -> Array:
    """{"x": [n], "y": [n]} → (n, 2)."""
    return np.column_stack([np.asarray(table[a], dtype=float) for a in AXES])


def compare_designs(metrics: Mapping[str, Any], t: ClaimThresholds = THRESHOLDS) -> dict[str, Any]:
    """Which design interpolates better: the worse axis of its acceleration-parameter interpolation error.

    The score of a design is, over x and y, the larger mean over the test positions of
    ``|θ_gp − θ_local| / ripple peak-to-peak`` of that axis' acceleration parameter: how well its GP
    reproduces what ILCBF learns at the test positions (no evaluation noise, no ILC bias). A single-parameter
    driver that under-samples the other axis' ripple shows it as a large score on that axis.
    """
    scores: dict[str, float] = {}
    per_axis: dict[str, dict[str, float]] = {}
    measured: dict[str, dict[str, float]] = {}
    noise_free: dict[str, dict[str, float]] = {}
    for name, d in metrics["by_design"].items():
        err = np.asarray(d["interpolation_error_rel"], dtype=float)
        per_axis[name] = {a: float(np.mean(err[:, c])) for a, c in ACCELERATION.items()}
        scores[name] = max(per_axis[name].values())
        for key, out in (("error_2norm", measured), ("error_2norm_noise_free", noise_free)):
            ratio = _axes(d[key]) / _axes(metrics[key]["local_ilcbf"])
            out[name] = {"worst": float(np.max(ratio)), "mean": float(np.mean(ratio))}
    ranked = sorted(scores, key=lambda n: scores[n])
    best, other = ranked[0], ranked[-1]
    tie = bool(scores[other] - scores[best] <= t.tie_rel * scores[other])
    return {
        "score": scores,
        "interpolation_error_rel_by_axis": per_axis,
        "gp_vs_local_measured": measured,
        "gp_vs_local_noise_free": noise_free,
        "better": best,
        "tie": tie,
        "default": metrics["config"]["default_design"],
    }


def claim_numbers(metrics: Mapping[str, Any], t: ClaimThresholds = THRESHOLDS) -> dict[str, Any]:
    """The numbers behind the claims, from the plain metrics (the ``claims`` entry before :func:`judge`)."""
    ilc = metrics["ilc_center"]
    first, last = metrics["config"]["data_trials"]
    total = np.hypot(np.asarray(ilc["error_2norm"]["x"]), np.asarray(ilc["error_2norm"]["y"]))
    floor = float(np.median(total[first - 1 : last]))
    per_axis = {}
    for a in AXES:
        e = np.asarray(ilc["error_2norm"][a], dtype=float)
        per_axis[a] = converged_trial(e, float(np.median(e[first - 1 : last])), t.converged_tolerance)
    theta = np.asarray(ilc["theta"], dtype=float)[first - 1 : last]
    scatter = np.std(theta, axis=0) / np.abs(np.mean(theta, axis=0))
    e2, peak = metrics["error_2norm"], metrics["error_peak"]
    gp, local, pi = (_axes(e2[m]) for m in ("gp", "local_ilcbf", "position_independent"))
    ratio = gp / local
    factor = pi / gp
    dk = np.abs(np.asarray(metrics["kmfc_change_at_test"], dtype=float))
    differs = dk >= t.ripple_differs_rel
    peak_factor = _axes(peak["position_independent"]) / _axes(peak["gp"])
    kv = metrics["kmfc_validation"]["correlation"]
    return {
        "ilc_center_floor_2norm": floor,
        "ilc_center_converged_trial": converged_trial(total, floor, t.converged_tolerance),
        "ilc_center_converged_trial_by_axis": per_axis,
        "ilc_center_reduction": float(total[0] / floor),
        "ilc_center_scatter_rel": scatter,
        "gp_vs_local_measured": {
            "x": ratio[:, 0],
            "y": ratio[:, 1],
            "min": float(ratio.min()),
            "max": float(ratio.max()),
        },
        "factor_vs_position_independent_measured": {
            m: {"x": (pi / _axes(e2[m]))[:, 0], "y": (pi / _axes(e2[m]))[:, 1]}
            for m in ("gp", "local_ilcbf", "optimum")
        },
        "factor_vs_position_independent_noise_free": {
            m: {
                a: (
                    _axes(metrics["error_2norm_noise_free"]["position_independent"])
                    / _axes(metrics["error_2norm_noise_free"][m])
                )[:, i]
                for i, a in enumerate(AXES)
            }
            for m in ("gp", "local_ilcbf", "optimum")
        },
        "ripple_differs": {"x": differs[:, 0], "y": differs[:, 1]},
        "gp_factor_where_ripple_differs_min": float(np.min(factor[differs])) if np.any(differs) else None,
        "gp_factor_where_ripple_same_max": float(np.max(factor[~differs])) if np.any(~differs) else None,
        "peak_factor_vs_position_independent": {
            "x": peak_factor[:, 0],
            "y": peak_factor[:, 1],
            "max": float(np.max(peak_factor)),
        },
        "gp_x_correlation_with_calibration": kv["gp_vs_calibrated"],  # None: a flat GP (no shape)
        "gp_x_y_variation_ratio": metrics["gp_x_y_variation_ratio"],
        "calibration_correlation_with_true": kv["calibrated_vs_true"],
        "calibration_bias": float(metrics["kmfc_validation"]["bias"]),
        "design_comparison": compare_designs(metrics, t),
    }


def judge(metrics: Mapping[str, Any], thresholds: ClaimThresholds = THRESHOLDS) -> dict[str, Any]:
    """The verdicts on CS2's claims from the metrics alone (with the ``claims`` of :func:`claim_numbers`).

    Returns
    -------
    dict
        ``thresholds`` and ``verdicts`` (claim → bool, or None when the test positions give no case).
    """
    t = thresholds
    c = metrics["claims"]
    tol = t.gp_vs_local_tolerance
    g = c["gp_vs_local_measured"]
    differs_min, same_max = c["gp_factor_where_ripple_differs_min"], c["gp_factor_where_ripple_same_max"]
    dc = c["design_comparison"]
    scatter = np.asarray(c["ilc_center_scatter_rel"], dtype=float)
    verdicts = {
        "ilc_center_converges": bool(c["ilc_center_converged_trial"] <= t.converged_by_trial),
        "ilc_center_parameters_scatter": bool(np.all(scatter[[0, 2]] > 0.0)),
        "gp_x_shows_calibrated_ripple": _at_least(c["gp_x_correlation_with_calibration"], t.gp_x_correlation_min),
        "gp_x_hardly_varies_along_y": c["gp_x_y_variation_ratio"] is not None
        and bool(c["gp_x_y_variation_ratio"] <= t.y_variation_max),
        "gp_within_local_ilcbf": bool(g["max"] <= 1.0 + tol and g["min"] >= 1.0 - tol),
        "gp_clearly_better_where_ripple_differs": None
        if differs_min is None
        else bool(differs_min >= t.clearly_better_factor),
        "same_ripple_phase_gains_little": None if same_max is None else bool(same_max < t.clearly_better_factor),
        "peak_error_factor_2_somewhere": bool(c["peak_factor_vs_position_independent"]["max"] > t.peak_factor_min),
        "calibration_matches_true_constant": _at_least(
            c["calibration_correlation_with_true"], t.calibration_correlation_min
        ),
        "default_design_is_the_better": bool(dc["tie"] or dc["better"] == dc["default"]),
    }
    return {"thresholds": dataclasses.asdict(t), "verdicts": verdicts}


def _at_least(correlation: float | None, threshold: float) -> bool:
    """|correlation| >= threshold; a flat curve (None in JSON: no correlation) fails."""
    return correlation is not None and bool(abs(correlation) >= threshold)

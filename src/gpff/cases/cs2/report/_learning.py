"""The page's sections on the twin, the learning at the centre, the designs and the GPs with the calibration."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gpff.cases.cs2 import figures as figs
from gpff.cases.cs2.report._common import SECTIONS, _list, _num, _pos
from gpff.report.html import HtmlReport


def _setup(r: HtmlReport, m: Mapping[str, Any]) -> None:
    cfg = m["config"]
    tw, mo = cfg["twin"], cfg["motion"]
    r.heading(SECTIONS[1])
    r.paragraph(
        "A digital twin of a wirebonder's stacked xyz stage (the article's §V): x carries y carries the bond head z; "
        "x and y are driven by linear synchronous motors whose force constant ripples with the magnet pitch (the y "
        "motor's also with x), z is regulated by its own loop and coupled to y through the head's rigid-body "
        "dynamics, with viscous and Coulomb friction, decentralised feedback per axis, measurement noise and a "
        f"random disturbance per trial. Positions are normalised: x = ±1 is ±{1e3 * tw['half_range_x']:g} mm, "
        f"y = ±1 is ±{1e3 * tw['half_range_y']:g} mm about the stroke centre."
    )
    r.table(
        [
            [
                "moving masses x, y [kg]",
                f"{tw['mass_x'] + tw['mass_y'] + tw['mass_head']:g}, {tw['mass_y'] + tw['mass_head']:g}",
            ],
            ["magnet pitch x, y [mm]", f"{1e3 * tw['magnet_pitch_x']:g}, {1e3 * tw['magnet_pitch_y']:g}"],
            ["ripple x, y (fundamental, 2nd harmonic)", f"{tw['ripple_x']}, {tw['ripple_y']}"],
            ["bandwidths x, y, z [Hz]", f"{tw['bandwidth_x']:g}, {tw['bandwidth_y']:g}, {tw['bandwidth_z']:g}"],
            ["sampling time [ms]", f"{1e3 * tw['ts']:g}"],
            [
                "move x, y (normalised distance)",
                f"{mo['distance_x']:g}, {mo['distance_y']:g} "
                f"({1e3 * mo['distance_x'] * tw['half_range_x']:.4g} mm, {1e3 * mo['distance_y'] * tw['half_range_y']:.4g} mm)",
            ],
            ["samples per trial", f"{m['reference']['n_samples']}"],
            ["basis (eq. 37)", ", ".join(cfg["parameter_names"])],
            [
                "ILC",
                f"{cfg['n_trials']} trials per position, GP data θ after trials {cfg['data_trials'][0]}–"
                f"{cfg['data_trials'][1]}, model SĜ: pure masses at nominal K (position independent)",
            ],
            [
                "GPs",
                f"one per parameter, squared exponential with ARD over (x, y), {cfg['gp_mean']} mean; stated prior "
                f"(length scales {cfg['prior_length_scale']} normalised) until {cfg['min_positions_to_fit']} positions, "
                "then maximum likelihood after every position",
            ],
            [
                "design",
                f"sequential MI, {cfg['n_positions']} positions from {_pos(cfg['start'])}, "
                f"{cfg['grid_points']}×{cfg['grid_points']} candidates over [−1, 1]²",
            ],
            ["test positions", "; ".join(f"T{i + 1} {_pos(p)}" for i, p in enumerate(m["test_positions"]))],
        ],
        ["setting", "value"],
    )


def _centre(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[2])
    cfg = m["config"]
    r.figure(
        figs.ilc_centre_figure(m["ilc_center"], tuple(cfg["data_trials"])),
        "ilc_centre",
        "ILCBF at the centre on the noisy twin: error 2-norm per axis and every parameter per trial (θ after trial j); "
        "the shaded trials are the GP data.",
    )


def _designs(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[3])
    r.figure(
        figs.positions_figure(m["training_positions_by_design"], m["test_positions"]),
        "positions",
        "Training positions of both designs in the order chosen, and the test positions T1–T6.",
    )
    rows = []
    for name, d in m["designs"].items():
        hx, hy = d["hyperparameters"][0], d["hyperparameters"][2]
        rows.append(
            [
                figs.DESIGN_LABELS.get(name, name),
                str(d["parameters"]),
                _list(d["gains_nats"], ".2f"),
                f"{_list(hx['k2__length_scale'])} m",
                f"{_list(hy['k2__length_scale'])} m",
                "; ".join(d["warnings"]) or "none",
            ]
        )
    r.table(
        rows,
        [
            "design",
            "GPs driving it",
            "gains ½ ln δ [nats]",
            "ℓ of x acc. GP (x, y)",
            "ℓ of y acc. GP (x, y)",
            "warnings",
        ],
    )
    r.figure(
        figs.gp_map_figure(m["gp_maps"], m["training_positions_by_design"], "2", "θ y acceleration [kg]"),
        "gp_acceleration_y_map",
        "GP posterior mean of the y acceleration parameter per design, with its training positions.",
    )


def _calibration(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[4])
    kv = m["kmfc_validation"]
    default = m["config"]["default_design"]
    r.figure(
        figs.gp_map_figure(m["gp_maps"], m["training_positions_by_design"], "0", "θ x acceleration [kg]"),
        "gp_acceleration_x_map",
        "GP posterior mean of the x acceleration parameter per design, with its training positions: the ripple runs "
        "along x and the map hardly changes along y.",
    )
    r.figure(
        figs.gp_along_y0_figure(kv, default),
        "gp_acceleration_x_along_y0",
        "Along y = 0: the x acceleration GP (mean ± 2σ of the default design) beside the traditional calibration of "
        "K_x (segments) and the true K_x, each as 1/K, as relative deviations from their means.",
    )
    c = kv["correlation"]
    r.paragraph(
        f"Calibration with {len(kv['x'])} segments along y = 0: correlation with the true K_x "
        f"{_num(c['calibrated_vs_true'])}, bias {100 * kv['bias']:+.3f} %, largest error {100 * kv['max_abs_error_rel']:.3f} %. "
        f"The GP mean (default design) correlates with the calibrated K_x by {_num(c['gp_vs_calibrated'])} (with the true "
        f"1/K_x by {_num(c['gp_vs_inverse_true'])}); per design: "
        + ", ".join(f"{k} {_num(v)}" for k, v in c["gp_vs_calibrated_by_design"].items())
        + "."
    )

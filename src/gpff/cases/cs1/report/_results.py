"""The page's sections on the results: feedforward over the range, data-driven ILCBF, time domain, numbers, settings."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from gpff.cases._shared import where_run
from gpff.cases.cs1 import figures as figs
from gpff.cases.cs1.report._common import SECTIONS, _at, _mm
from gpff.report.html import HtmlReport


def _range(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[6])
    r.figure(
        figs.error_figure(m["positions_m"], m["error_2norm_m"], m["training_positions_m"]),
        "error_over_position",
        "Noise-free error 2-norm over the sensor position for every method (log scale), and the improvement "
        "factor over position-independent snap feedforward.",
    )
    g = m["claims"]["gp_vs_local"]
    r.paragraph(
        f"GP ff relative to local ILCBF (the interpolation error): grid {g['gp_grid']['min']:.3f} … "
        f"{g['gp_grid']['max']:.3f}, MI {g['gp_mi']['min']:.3f} … {g['gp_mi']['max']:.3f}. GP ff can differ from local "
        "ILCBF even at a training position because it combines the centre's θ_fa with the interpolated θ_fs, "
        "while local ILCBF uses its own (also biased) θ_fa."
    )
    c, sp = m["claims"], m["snap_parameter"]
    fp, lf = c["fixed_point_factor_vs_snap_ff"], c["local_vs_fixed_point"]
    lp = c["local_at_first_position"]
    r.paragraph(
        "The ILC bias. ILCBF with the centre model converges to θ∞ = (J_m⁺J)⁻¹J_m⁺ S r (J_m⁺ the model's pseudo-inverse, "
        "J the true SGΨ), not to the optimum J⁺ S r, because the model's projection is oblique wherever J_m ≠ J. "
        f"At {_mm(lp['position_m'])}: θ_fs after trial {m['config']['n_trials']} is {sp['local_ilcbf'][0]:.4g}, the fixed "
        f"point {sp['ilcbf_fixed_point'][0]:.4g}, the optimum {sp['optimum'][0]:.4g} kg s². There the iteration "
        f"contracts slowly (spectral radius of I − J_m⁺J: {lp['contraction']:.2f}) and the measured error 2-norm is not "
        f"monotonic: smallest at trial {lp['best_trial']} ("
        + ", ".join(f"{v:.3g}" for v in lp["trial_2norm_m"])
        + f" m per trial), then rising towards the fixed point's. The fixed point improves on snap ff only by "
        f"{fp['at_minus_end']:.2f} at this end, the estimate after trial {m['config']['n_trials']} by "
        f"{m['claims']['factor_vs_snap_ff']['local_ilcbf']['at_minus_end']:.2f} (its error is "
        f"{lf['at_minus_end']:.3f}× the fixed point's), the optimum by "
        f"{m['claims']['factor_vs_snap_ff']['optimum']['at_minus_end']:.2f}. So the training data of the GP are a transient "
        "on the way to a worse, biased fixed point, and the gap to the optimum is the bias of the position-independent "
        "model, not noise. The data-driven update of the next section closes it."
    )
    r.figure(
        figs.kernel_comparison_figure(m["positions_m"], m["kernels"], m["error_2norm_m"]["local_ilcbf"]),
        "gp_vs_local_kernels",
        "GP ff error / local ILCBF error for every kernel, trained on the grid and on the MI design.",
    )


def _datadriven(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[7])
    c = m["claims"]
    gap, f = c["datadriven_gap_closed"], c["factor_vs_snap_ff"]
    e = m["error_2norm_m"]
    r.paragraph(
        "Beyond the article: ILCBF without the model's bias. Consecutive trials give e_j − e_{j+1} = J(p)(θ_{j+1} − θ_j), "
        "so the true filtered basis J(p) = SG(p)Ψ is observable from the position's own trials. The data-driven "
        'update (gpff.ilc.datadriven, campaign setting ilc.update = "data_driven") keeps the centre model as a prior, '
        "corrects it with a least-squares secant estimate over all trial pairs, adds one small probe step when the "
        "parameter steps are not yet independent, and takes the ordinary ILCBF step with the corrected basis; its "
        "fixed point is the optimum. The MI campaign was run again with it (campaigns/mi-"
        f"{m['gp']['kernel']}-datadriven: same a priori design, same grid hyperparameters, same number of trials, "
        "measurement noise as before), and its snap GP gives the method gp_mi_datadriven."
    )
    r.table(
        [
            [
                "−250 mm",
                f"{e['local_ilcbf'][0]:.4g}",
                f"{e['gp_mi'][0]:.4g}",
                f"{e['gp_mi_datadriven'][0]:.4g}",
                f"{e['optimum'][0]:.4g}",
                f"{gap['at_minus_end']:.3f}",
                f"{f['gp_mi_datadriven']['at_minus_end']:.2f}",
            ],
            [
                "+250 mm",
                f"{e['local_ilcbf'][-1]:.4g}",
                f"{e['gp_mi'][-1]:.4g}",
                f"{e['gp_mi_datadriven'][-1]:.4g}",
                f"{e['optimum'][-1]:.4g}",
                f"{gap['at_plus_end']:.3f}",
                f"{f['gp_mi_datadriven']['at_plus_end']:.2f}",
            ],
            [
                "mean over |p| ≥ 200 mm",
                "",
                "",
                "",
                "",
                f"{gap['ends_mean']:.3f}",
                f"{f['gp_mi_datadriven']['ends_mean']:.2f}",
            ],
        ],
        header=[
            "position",
            "local ILCBF [m]",
            "GP ff, MI [m]",
            "GP ff, MI, data-driven [m]",
            "optimum [m]",
            "gap local→optimum closed",
            "factor vs snap ff",
        ],
    )
    r.paragraph(
        f"At the beam ends the data-driven GP feedforward closes {100 * gap['at_minus_end']:.1f} % of the gap between "
        f"local ILCBF and the optimum and improves on position-independent snap feedforward by "
        f"{f['gp_mi_datadriven']['at_minus_end']:.2f}× (model-based GP: {f['gp_mi']['at_minus_end']:.2f}×; the optimum "
        f"of the basis: {f['optimum']['at_minus_end']:.2f}×). The remaining gap is the GP's use of the centre's θ_fa "
        "and the interpolation between the training positions."
    )


def _time(r: HtmlReport, m: Mapping[str, Any]) -> None:
    td = m["time_domain"]
    r.heading(SECTIONS[8])
    s = td["gp_snap"]
    r.paragraph(
        f"Error over time at {_mm(td['position_m'])}, noise free. The GP variants use θ_fs = mean ± σ of each GP "
        f"(grid: {s['gp_grid_mean']:.4g} ± {s['gp_grid_std']:.3g}; MI: {s['gp_mi_mean']:.4g} ± {s['gp_mi_std']:.3g} kg s²)."
    )
    settle = float(m["config"].get("settle_time", 0.0))
    last = {k: float(np.asarray(v)[-1]) for k, v in td["error_m"].items()}
    window = (
        f"The trial window is the motion plus {settle:g} s at rest"
        if settle > 0
        else "The trial window is the motion itself (as in the article, docs/cs1.md), so the settling after the move is neither learned "
        "nor scored; `gpff cs1 --settle-time S` adds S seconds at rest to every trial"
    )
    r.paragraph(
        f"{window}. Error at the last sample ({len(td['time_s'])} samples, "
        f"{td['time_s'][-1]:.3f} s): "
        + ", ".join(f"{figs.LABELS.get(k, k)} {v * 1e6:.3g} µm" for k, v in last.items())
        + "."
    )
    r.figure(figs.time_domain_figure(td), "time_domain", "Time-domain error at the focus position.")


def _numbers(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[9])
    x = np.asarray(m["positions_m"], dtype=float)
    focus = m["time_domain"]["position_m"]
    rows = []
    for name in figs.LABELS:
        e = np.asarray(m["error_2norm_m"][name], dtype=float)
        rows.append(
            [
                figs.LABELS[name],
                _at(m, name, x[0]),
                _at(m, name, focus),
                _at(m, name, 0.0),
                _at(m, name, x[-1]),
                float(np.max(e)),
                float(np.mean(e)),
            ]
        )
    r.table(
        rows,
        [
            "method",
            f"‖e‖ at {_mm(x[0])} [m]",
            f"at {_mm(focus)} [m]",
            "at 0 mm [m]",
            f"at {_mm(x[-1])} [m]",
            "max over range [m]",
            "mean over range [m]",
        ],
    )
    t = m["timings_s"]
    r.paragraph(
        f"Runtime {m['runtime_s']:.2f} s: learning and design {t['learning_and_design']:.2f} s, evaluation "
        f"sweep {t['evaluation_sweep']:.2f} s ({t['evaluation_positions']} positions, {where_run(t)}); "
        f"gpff {m['gpff_version']}."
    )


def _configuration(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[10])
    rows = [[f"beam.{k}", json.dumps(v)] for k, v in m["config"]["beam"].items()]
    rows += [[k, json.dumps(v)] for k, v in m["config"].items() if k != "beam"]
    r.table(rows, ["setting (SI units)", "value"])

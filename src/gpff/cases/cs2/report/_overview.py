"""The page's first section: the article's claims, what this twin gives, and whether each holds."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gpff.cases._shared import where_run
from gpff.cases.cs2.report._common import SECTIONS, _list, _num, _yes
from gpff.report.html import HtmlReport


def _summary(r: HtmlReport, m: Mapping[str, Any]) -> None:
    c = m["claims"]
    t, v = c["thresholds"], c["verdicts"]
    dc = c["design_comparison"]
    g = c["gp_vs_local_measured"]
    r.heading(SECTIONS[0])
    rows: list[list[Any]] = [
        [
            f"ILC at the centre converges within about {t['converged_by_trial']} trials (error 2-norm within "
            f"{100 * t['converged_tolerance']:g} % of its floor from then on)",
            f"from trial {c['ilc_center_converged_trial']} (x {c['ilc_center_converged_trial_by_axis']['x']}, "
            f"y {c['ilc_center_converged_trial_by_axis']['y']}); reduction {c['ilc_center_reduction']:.1f}× to the floor "
            f"{c['ilc_center_floor_2norm']:.3g} m",
            _yes(v["ilc_center_converges"]),
        ],
        [
            "the parameters scatter from trial to trial (noise, disturbances; the article's Fig. 14)",
            "relative std over the data trials: " + _list(c["ilc_center_scatter_rel"]),
            _yes(v["ilc_center_parameters_scatter"]),
        ],
        [
            "the GP of the x acceleration parameter has the calibrated K_x's shape along y = 0 "
            f"(|correlation| ≥ {t['gp_x_correlation_min']:g}; it goes as 1/K, so negative)",
            f"correlation {_num(c['gp_x_correlation_with_calibration'])}",
            _yes(v["gp_x_shows_calibrated_ripple"]),
        ],
        [
            f"... and hardly varies along y (variation along y ≤ {t['y_variation_max']:g} of that along x)",
            f"ratio {_num(c['gp_x_y_variation_ratio'], '.3g')}",
            _yes(v["gp_x_hardly_varies_along_y"]),
        ],
        [
            f"measured: GP feedforward within {100 * t['gp_vs_local_tolerance']:g} % of local ILCBF at every test "
            "position and axis",
            f"GP / local in [{g['min']:.3f}, {g['max']:.3f}]; x: {_list(g['x'], '.3f')}; y: {_list(g['y'], '.3f')}",
            _yes(v["gp_within_local_ilcbf"]),
        ],
        [
            f"measured: GP clearly better (≥ {t['clearly_better_factor']:g}×) than position-independent feedforward "
            f"where K differs from the centre's by ≥ {100 * t['ripple_differs_rel']:g} %",
            "smallest factor there: " + _fmt(c["gp_factor_where_ripple_differs_min"]),
            _yes(v["gp_clearly_better_where_ripple_differs"]),
        ],
        [
            "positions whose ripple phase equals the centre's gain little (factor below the one above)",
            "largest factor there: " + _fmt(c["gp_factor_where_ripple_same_max"]),
            _yes(v["same_ripple_phase_gains_little"]),
        ],
        [
            f"peak error more than {t['peak_factor_min']:g}× lower than position-independent at one test position",
            f"largest peak factor {c['peak_factor_vs_position_independent']['max']:.2f}",
            _yes(v["peak_error_factor_2_somewhere"]),
        ],
        [
            f"the traditional calibration follows the true K_x (|correlation| ≥ {t['calibration_correlation_min']:g})",
            f"correlation {_num(c['calibration_correlation_with_true'])}, bias {100 * c['calibration_bias']:+.3f} %",
            _yes(v["calibration_matches_true_constant"]),
        ],
        [
            "the default design driver is the better one (interpolation score, lower is better)",
            ", ".join(f"{k} {s:.3f}" for k, s in dc["score"].items()) + f"; default {dc['default']}",
            _yes(v["default_design_is_the_better"]),
        ],
        [
            "runtime of the study (learning, evaluation, validation; report not included)",
            f"{m['runtime_s']:.1f} s ({where_run(m['timings_s'])})",
            "—",
        ],
    ]
    r.table(rows, ["claim", "this twin", "holds"])
    r.paragraph(
        "Measured errors are the mean over repeated trials on the twin with its measurement noise and trial-varying "
        "disturbances, as in an experiment; the noise-free errors (below) are for diagnosis. Where a claim does not "
        "hold, docs/cs2.md explains the numbers; no setting was tuned to make a claim pass.",
        note=True,
    )


def _fmt(value: Any) -> str:
    return "—" if value is None else f"{value:.3f}"

"""Render the design study (the metrics.json content) into report.html and figures/.

:func:`write_design_study_report` needs nothing but the metrics dictionary, so a report can be
rebuilt from a saved metrics.json (:func:`load_metrics`). Every number on the page comes from it,
and the verdicts (which variant wins, ties, fits at a bound) are the study's (``winner``,
``findings``): the page only frames them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gpff.report.html import HtmlReport

__all__ = ["FIGURES", "SECTIONS", "load_metrics", "write_design_study_report"]

#: Figure names written to figures/ (PNG and SVG each).
FIGURES = ("worst_case_error", "end_error", "worst_case_ratio", "error_over_position")
#: Section headings of the page, in order.
SECTIONS = ("Verdict", "Set-up", "Distributions", "Paired comparison", "Designs", "Hyperparameters", "Runtime")
_WHAT = {
    "worst_case_error_m": "worst-case error over position",
    "end_error_m": "error at the beam ends",
    "mean_error_m": "mean error over position",
}


def _um(value: float) -> str:
    return f"{float(value) * 1e6:.6g}"


def _mm_list(ps: Any) -> str:
    return "[" + ", ".join(f"{0.0 if abs(float(p)) < 5e-10 else float(p) * 1e3:g}" for p in ps) + "] mm"


def write_design_study_report(metrics: Mapping[str, Any], out_dir: str | Path) -> Path:
    """Write ``out_dir/report.html`` (self-contained) and ``out_dir/figures/*.png|svg``.

    Parameters
    ----------
    metrics
        The study's metrics (``DesignStudyResult.metrics`` or a loaded metrics.json).
    out_dir
        Output folder (created).

    Returns
    -------
    Path
        Path of report.html.
    """
    if "winner" not in metrics or "variant" not in metrics:
        raise ValueError("these metrics are not a design study's (no 'winner' or 'variant'); run gpff study design")
    from gpff.cases.study.design import figures

    out = Path(out_dir)
    r = HtmlReport(
        "gpff — design study: grid, maximum variance and MI designs of CS1 over noise realisations", out / "figures"
    )
    names, labels = list(metrics["variants"]), metrics["labels"]
    cfg = metrics["config"]
    cs1 = cfg["cs1"]

    r.heading(SECTIONS[0])
    for m in ("worst_case_error_m", "end_error_m", "mean_error_m"):
        r.paragraph(f"{_WHAT[m].capitalize()}: {metrics['winner'][m]['statement']}", note=m == "worst_case_error_m")
    for kind, verdict in metrics["winner_by_kernel"].items():
        r.paragraph(f"Among the designs with the {kind} kernel: {verdict['worst_case_error_m']['statement']}")
    f = metrics["findings"]
    if f["identical_designs"]:
        r.paragraph(
            "Identical designs (the same positions in every run, so the same data and GP): "
            + "; ".join(" and ".join(labels[v] for v in pair) for pair in f["identical_designs"])
            + "."
        )
    ends = ", ".join(f"{labels[v]} {100 * f['worst_case_at_an_end'][v]:.0f} %" for v in names)
    r.paragraph(
        f"Runs whose worst case lies at an end of the range (±{abs(cs1['evaluation_range'][0]) * 1e3:g} mm): {ends}."
    )
    bounds = ", ".join(f"{k} kernel {100 * v:.0f} %" for k, v in f["length_scale_at_bound"].items())
    r.paragraph(f"Runs whose grid-fitted length scale sits on a bound of its range: {bounds}.")

    r.heading(SECTIONS[1])
    r.paragraph(
        f"{metrics['runs']} runs with root seed {metrics['seed']}; run r draws its measurement noise (white, "
        f"σ = {cs1['noise_std']:g} m, during learning only) and the seed of the GP optimiser's restarts from "
        "numpy's SeedSequence(seed).spawn(R)[r], the noise at position p from that run's child keyed by p, so "
        "every variant that learns at p in a run uses the same draws there. In each run: ILCBF "
        f"({cs1['n_trials']} trials, model at {cs1['model_position'] * 1e3:g} mm) at every design's positions; per "
        "kernel, σ_f and ℓ fitted by marginal likelihood on the grid's data with the noise variance stated "
        "(the ILC estimate's variance raised to the conditioning floor), the maximum-variance and MI designs made a "
        "priori with those hyperparameters (start given, the other picks greedy on the candidates), their GPs "
        "keeping them (CS1's policy); then the GP feedforward (the centre's k_fa, the GP mean of k_fs) scored noise "
        f"free at {len(metrics['positions_m'])} positions from one evaluation sweep."
    )
    grids = cfg["grids_m"]
    r.table(
        [
            ["grid, symmetric kernel", _mm_list(grids["symmetric"]), "CS1's P^G: one half, the other is its mirror"],
            ["grid, plain kernel", _mm_list(grids["plain"]), "the same count over both halves"],
            ["max. variance", f"start {cs1['design_start'] * 1e3:g} mm", "greedy argmax of the posterior variance"],
            ["MI", f"start {cs1['design_start'] * 1e3:g} mm", "greedy mutual information, eq. (23)–(27)"],
        ],
        header=["design", "positions", "what"],
    )

    r.heading(SECTIONS[2])
    rows = []
    for v in names:
        row: list[Any] = [labels[v]]
        for m in ("worst_case_error_m", "end_error_m", "mean_error_m"):
            s = metrics["variant"][v][m]["summary"]
            row += [_um(s["median"]), f"{_um(s['q1'])}–{_um(s['q3'])}"]
        s = metrics["variant"][v]["worst_case_error_m"]["summary"]
        row += [_um(s["mean"]), _um(s["max"])]
        rows.append(row)
    for key, ref in metrics["reference"].items():
        word = "optimum of the basis" if key == "optimum" else "local ILCBF (one realisation)"
        rows.append(
            [
                word,
                _um(ref["worst_case_error_m"]),
                "",
                _um(ref["end_error_m"]),
                "",
                _um(ref["mean_error_m"]),
                "",
                "",
                "",
            ]
        )
    r.table(
        rows,
        header=[
            "variant",
            "worst case: median [µm]",
            "quartiles",
            "ends: median",
            "quartiles",
            "mean over p: median",
            "quartiles",
            "worst case: mean",
            "worst case: max",
        ],
    )
    r.figure(
        figures.box_figure(metrics, "worst_case_error_m", "worst-case error 2-norm over position [µm]"),
        FIGURES[0],
        "Worst-case (over position) noise-free error 2-norm of each variant's GP feedforward, one dot per run; "
        "boxes: quartiles and median, whiskers 1.5 IQR; right: each run relative to its variant's median.",
    )
    r.figure(
        figures.box_figure(metrics, "end_error_m", "error 2-norm at the beam ends [µm]"),
        FIGURES[1],
        "The larger of the errors at the two ends of the beam, per run (right: relative to the variant's median).",
    )
    r.figure(
        figures.error_over_position_figure(metrics),
        FIGURES[3],
        "Median over the runs of the error 2-norm at every position (band: quartiles); solid: symmetric kernel, "
        "dashed: plain kernel.",
    )

    r.heading(SECTIONS[3])
    for m in ("worst_case_error_m", "end_error_m"):
        w = metrics["winner"][m]
        rows = [
            [
                labels[v],
                f"{100 * c['median_excess']:.3g} %",
                f"{100 * c['wins']:.0f} / {100 * c['ties']:.0f} / {100 * c['losses']:.0f}",
                f"{c['ratio_median']:.5g}",
                f"{c['ratio_q1']:.5g}–{c['ratio_q3']:.5g}",
                f"{c['sign_test_p']:.2g}",
            ]
            for v, c in w["versus"].items()
        ]
        r.paragraph(f"{_WHAT[m].capitalize()}: {labels[w['variant']]} against every other variant, run by run.")
        r.table(
            rows,
            header=[
                "variant",
                "median higher by",
                "winner lower / equal / higher [% runs]",
                "median ratio",
                "quartiles",
                "sign test p",
            ],
        )
    r.figure(
        figures.ratio_figure(metrics, "worst_case_error_m"),
        FIGURES[2],
        "Per run: each variant's worst-case error divided by the winner's (1: a tie).",
    )

    r.heading(SECTIONS[4])
    rows = []
    for v in names:
        for d in metrics["variant"][v]["designs"]:
            rows.append([labels[v], _mm_list(d["positions_m"]), d["runs"]])
    r.table(rows, header=["variant", "positions (order learned)", "runs"])

    r.heading(SECTIONS[5])
    rows = []
    for k, h in metrics["hyperparameters"].items():
        sf, ls, nv = (
            np.asarray(h[key], dtype=float) for key in ("signal_variance", "length_scale_m", "noise_variance")
        )
        rows.append(
            [
                f"{k} kernel",
                f"{np.median(sf):.4g}",
                f"{np.median(ls) * 1e3:.4g}",
                f"{np.min(ls) * 1e3:.4g}–{np.max(ls) * 1e3:.4g}",
                f"{np.median(nv):.3g}",
                f"{100 * h['length_scale_at_bound']:.0f} %",
            ]
        )
    r.table(
        rows,
        header=[
            "kernel",
            "σ_f median [(kg s²)²]",
            "ℓ median [mm]",
            "ℓ range [mm]",
            "σ² median [(kg s²)²]",
            "ℓ at a bound",
        ],
    )

    r.heading(SECTIONS[6])
    t = metrics["timings_s"]
    rows = [
        ["evaluation sweep", f"{t['evaluation_sweep']:.3g} s"],
        ["runs", f"{t['runs']:.3g} s ({t['per_run']:.3g} s per run)"],
        ["jobs / scheduler", f"{t['jobs']} / {t['scheduler'] or 'none'}"],
        ["study total", f"{metrics['runtime_s']:.3g} s"],
    ]
    r.table(rows, header=["part", "time"])
    r.paragraph(f"gpff {metrics['gpff_version']}.")
    return r.write(out / "report.html")


def load_metrics(path: str | Path) -> dict[str, Any]:
    """Read a metrics.json written by ``gpff study design``."""
    return json.loads(Path(path).read_text(encoding="utf-8"))

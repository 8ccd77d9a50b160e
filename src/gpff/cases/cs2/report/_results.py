"""The page's sections on the results: the test positions, the time domain, the design comparison, numbers, settings."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from gpff.cases._shared import where_run
from gpff.cases.cs2 import figures as figs
from gpff.cases.cs2.report._common import SECTIONS, _pos
from gpff.report.html import HtmlReport


def _evaluation(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[5])
    n = len(m["test_positions"])
    r.figure(
        figs.errors_figure(m["error_2norm"], m["error_2norm_noise_free"], n),
        "errors_by_position",
        f"Error 2-norm per test position and method: measured (mean over {m['config']['eval_trials']} repeated "
        "trials on the noisy twin) and noise free.",
    )
    rows = []
    dk = np.asarray(m["kmfc_change_at_test"], dtype=float)
    for i, p in enumerate(m["test_positions"]):
        for a, col in (("x", 0), ("y", 1)):
            rows.append(
                [f"T{i + 1} {_pos(p)} {a}", f"{100 * dk[i, col]:+.2f} %"]
                + [m["error_2norm"][k][a][i] for k in figs.LABELS]
                + [m["error_2norm"]["position_independent"][a][i] / m["error_2norm"]["gp"][a][i]]
                + [m["error_peak"]["position_independent"][a][i] / m["error_peak"]["gp"][a][i]]
            )
    r.table(
        rows,
        ["position, axis", "K/K(0) − 1"]
        + [f"‖e‖ {figs.LABELS[k].split(' (')[0]} [m]" for k in figs.LABELS]
        + ["factor PI/GP", "peak factor PI/GP"],
    )
    pe = m["parameter_error_rel"]
    r.paragraph(
        "Parameter error against the optimum, relative to the ripple's peak-to-peak of that parameter over the range "
        "(mean over the test positions; x acceleration, y acceleration): "
        + "; ".join(
            f"{figs.LABELS[k].split(' (')[0]} {np.mean(np.asarray(pe[k])[:, 0]):.3f}, {np.mean(np.asarray(pe[k])[:, 2]):.3f}"
            for k in figs.LABELS
        )
        + ". The optimum is the closed-form least-squares θ on the frozen loop refined by Gauss–Newton steps on the "
        "noise-free twin (error 2-norm through the steps at T1: "
        + ", ".join(f"{v:.3g}" for v in m["optimum_refinement"][0])
        + " m)."
    )


def _time(r: HtmlReport, m: Mapping[str, Any]) -> None:
    td = m["time_domain"]
    r.heading(SECTIONS[6])
    r.paragraph(
        f"Noise-free errors over time at T{td['index'] + 1} {_pos(td['position'])}, where the measured gain of GP over "
        f"position-independent feedforward (mean over the axes) is largest ({td['gain'][td['index']]:.2f}×). The lower "
        "panels run the GP mean ± σ of every parameter, as the article's Fig. 12 does for CS1."
    )
    r.figure(figs.time_domain_figure(td), "time_domain", "Time-domain errors; lower row: GP mean ± σ variants.")


def _comparison(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[7])
    dc = m["claims"]["design_comparison"]
    rows = []
    for name in dc["score"]:
        ia, me, nf = (
            dc["interpolation_error_rel_by_axis"][name],
            dc["gp_vs_local_measured"][name],
            dc["gp_vs_local_noise_free"][name],
        )
        rows.append(
            [
                figs.DESIGN_LABELS.get(name, name),
                ia["x"],
                ia["y"],
                dc["score"][name],
                me["worst"],
                me["mean"],
                nf["worst"],
                nf["mean"],
            ]
        )
    r.table(
        rows,
        [
            "design",
            "interp. error x acc. / ptp",
            "interp. error y acc. / ptp",
            "score (worse axis)",
            "GP/local measured, worst",
            "mean",
            "GP/local noise free, worst",
            "mean",
        ],
    )
    rows = []
    for name, d in m["by_design"].items():
        err, std = np.asarray(d["interpolation_error_rel"], dtype=float), np.asarray(d["gp_std_rel"], dtype=float)
        sig = np.asarray(d["interpolation_error_in_std"], dtype=float)
        rows.append(
            [figs.DESIGN_LABELS.get(name, name)]
            + [f"{e:.3f} / {s:.3f} ({z:.1f}σ)" for e, s, z in zip(err[:, 2], std[:, 2], sig[:, 2])]
        )
    r.table(
        rows,
        ["y acceleration: |θ_GP − θ_local| / GP std, per ptp"] + [f"T{i + 1}" for i in range(len(m["test_positions"]))],
    )
    r.paragraph(
        "Each interpolation error beside the GP's own posterior std at the position (and their ratio): an error of "
        "one or two σ is what a GP with too few positions for the ripple gives (docs/cs2.md, 'Results against the "
        "article')."
    )
    verdict = "tie" if dc["tie"] else f"{dc['better']} is better"
    r.paragraph(
        f"Score: the worse axis of the mean interpolation error |θ_GP − θ_local| of the acceleration parameters, "
        f"relative to the ripple's peak-to-peak: how well each design's GPs reproduce what ILCBF learns at the test "
        f"positions. Result: {verdict}; the default design is {dc['default']}."
    )


def _numbers(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[8])
    t = m["timings_s"]
    parts = ", ".join(f"{k} {v:.2f} s" for k, v in t.items() if isinstance(v, float))
    r.paragraph(
        f"Runtime {m['runtime_s']:.2f} s: {parts} ({where_run(t)}); seed {m['seed']}; gpff {m['gpff_version']}."
    )


def _configuration(r: HtmlReport, m: Mapping[str, Any]) -> None:
    r.heading(SECTIONS[9])
    cfg = m["config"]
    rows = [[f"twin.{k}", json.dumps(v)] for k, v in cfg["twin"].items()]
    rows += [[f"motion.{k}", json.dumps(v)] for k, v in cfg["motion"].items()]
    rows += [[k, json.dumps(v)] for k, v in cfg.items() if k not in ("twin", "motion")]
    r.table(rows, ["setting (SI units; positions normalised)", "value"])

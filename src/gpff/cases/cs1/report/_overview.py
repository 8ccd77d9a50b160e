"""The page's first section: the article's claims, what this simulation gives and whether each holds."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gpff.cases._shared import where_run
from gpff.cases.cs1.report._common import SECTIONS, _mm, _mm_list, _yes
from gpff.report.html import HtmlReport


def _summary(r: HtmlReport, m: Mapping[str, Any]) -> None:
    c, k = m["claims"], m["kernels"]
    t, v, found, x = c["thresholds"], c["verdicts"], c["findings"], c["expected_factors"]
    default = m["gp"]["kernel"]
    r.heading(SECTIONS[0])
    f = c["factor_vs_snap_ff"]
    g = c["gp_vs_local"]
    rows: list[list[Any]] = [
        [
            f"ILC at 0 mm converges within 5–{t['converged_by_trial']} trials and reduces the error 2-norm "
            f"> {t['ilc_center_reduction_min']:g}× vs feedback only",
            f"within {100 * t['converged_tolerance']:g} % of its minimum from trial {c['ilc_center_converged_trial']} on (of "
            f"{len(m['ilc_center']['error_2norm_m'])}); reduction {c['ilc_center_reduction']:.1f}×",
            _yes(v["ilc_center"]),
        ],
    ]
    expected = {
        "gp_mi": f"article ≈ {x['article_gp']:g}; at most ≈ the local-ILCBF factor",
        "gp_grid": "as GP ff (MI)",
        "local_ilcbf": f"first-principles estimate ≈ {x['first_principles_biased']:g} (docs/cs1.md; biased ILC, 7 trials)",
        "optimum": f"first-principles estimate ≈ {x['first_principles_unbiased']:g} (docs/cs1.md; unbiased)",
        "gp_mi_datadriven": "beyond the article: towards the optimum's factor",
    }
    for name, label in (
        ("gp_mi", "GP ff (MI)"),
        ("gp_grid", "GP ff (grid)"),
        ("local_ilcbf", "local ILCBF"),
        ("optimum", "optimum"),
        ("gp_mi_datadriven", "GP ff (MI, data-driven ILC)"),
    ):
        s = f[name]
        rows.append(
            [
                f"factor ≈ {x['article_gp']:g} lower error 2-norm than snap ff at the ends: {label}",
                f"at −250 / +250 mm: {s['at_minus_end']:.2f} / {s['at_plus_end']:.2f}; over |p| ≥ "
                f"{m['config']['ends'] * 1e3:g} mm: min {s.get('ends_min', float('nan')):.2f}, "
                f"mean {s.get('ends_mean', float('nan')):.2f}",
                expected[name],
            ]
        )
    for name, label in (("gp_grid", "grid"), ("gp_mi", "MI")):
        s = g[name]
        rows.append(
            [
                f"GP ff ({label}) within {100 * t['gp_vs_local_tolerance']:g} % of local ILCBF over the whole range",
                f"error ratio GP / local in [{s['min']:.3f}, {s['max']:.3f}]",
                _yes(v["gp_vs_local_within_tolerance"][name]),
            ]
        )
    for name, s in k.items():
        rows.append(
            [
                f"MI design ({name}) vs the article's P⁴ = {_mm_list(c['article_mi_positions_m'])}",
                _mm_list(s["mi_positions_m"]),
                "compare",
            ]
        )
        ls = s.get("closest_mirror_pair_length_scales")
        closest = s["closest_mirror_pair_m"]
        rows.append(
            [
                f"MI design ({name}) never spends points on a mirrored pair "
                f"(|p_i + p_j| ≥ {t['mirror_pair_min_length_scales']:g} ℓ)",
                (f"closest |p_i + p_j| = {closest * 1e3:g} mm" if closest is not None else "fewer than two picks")
                + (f" = {ls:.2f} ℓ" if ls is not None else ""),
                _yes(v["mi_no_mirrored_pair"][name]),
            ]
        )
        wm, wg = s["gp_mi_worst_m"], s["gp_grid_worst_m"]
        rows.append(
            [
                f"MI worst-case error over the range no worse than the grid's ({name})",
                f"{wm:.4g} m vs {wg:.4g} m ({100 * found['mi_vs_grid_worst_rel'][name]:+.2f} %)",
                _yes(v["mi_worst_no_worse_than_grid"][name]),
            ]
        )
    nodes = m["beam"]["compliance_nodes_m"]
    beats = [w for w in c["acceleration_beats_snap"] if w["method"] == "acceleration_ff"]
    rows.append(
        [
            "compliance changes sign near the first mode's nodes; acceleration ff beats snap ff towards the ends",
            f"C(p) = 0 at {_mm_list(nodes)}; acceleration ff better for "
            + ", ".join(f"{_mm(w['from_m'])} … {_mm(w['to_m'])}" for w in beats)
            + f" (at every |p| ≥ {m['config']['ends'] * 1e3:g} mm?)",
            _yes(v["acceleration_beats_snap_at_all_ends"]),
        ]
    )
    rows.append(
        [
            "runtime of the study (learning, design, evaluation; the report's rendering not included)",
            f"{m['runtime_s']:.1f} s ({m['timings_s']['evaluation_positions']} positions, {where_run(m['timings_s'])})",
            "—",
        ]
    )
    r.table(rows, ["claim", "this simulation", "holds"])
    r.paragraph(
        f"Default GP kernel: {default}. The factor-{x['article_gp']:g} claim of the article is bounded by the learning "
        "itself: with a position-independent model ILCBF is biased away from p = 0 (the model's projection "
        "(J_mᵀJ_m)⁻¹J_mᵀ is oblique), and a GP that interpolates ILCBF estimates inherits that bias, so its factor "
        "stays close to the local-ILCBF factor, while the optimum of the basis (an unbiased estimate) shows what the "
        f"basis could give. A first-principles estimate (docs/cs1.md) predicts ≈ {x['first_principles_biased']:g} "
        f"(biased ILC after 7 trials; ≈ {x['first_principles_biased_fixed_point']:g} at its fixed point) and ≈ {x['first_principles_unbiased']:g} (unbiased) at the ends; compare the rows above.",
        note=True,
    )

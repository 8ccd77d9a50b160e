"""Tests of the design study's statistics and winner logic (gpff.cases.study.design.summary) on hand-made data."""

from __future__ import annotations

import numpy as np
import pytest

from gpff.cases.study.design.summary import paired_comparison, summary_statistics, winner


def test_summary_statistics_against_numpy_and_by_hand():
    values = [4.0, 1.0, 10.0, 2.0, 3.0]
    s = summary_statistics(values)
    # by hand: sorted 1 2 3 4 10, linear percentiles at ranks 1, 2, 3 → 2, 3, 4
    assert (s["q1"], s["median"], s["q3"]) == (2.0, 3.0, 4.0)
    assert (s["mean"], s["min"], s["max"], s["runs"]) == (4.0, 1.0, 10.0, 5)
    rng = np.random.default_rng(7)
    x = rng.lognormal(size=37)
    s = summary_statistics(x)
    assert s["median"] == np.median(x)
    assert s["q1"] == np.quantile(x, 0.25) and s["q3"] == np.quantile(x, 0.75)
    assert s["mean"] == pytest.approx(np.mean(x), rel=1e-15) and s["std"] == pytest.approx(np.std(x), rel=1e-15)


@pytest.mark.parametrize("bad", [[], [[1.0, 2.0]], [1.0, np.nan]])
def test_summary_statistics_rejects_bad_input(bad):
    with pytest.raises(ValueError, match="non-empty 1-D"):
        summary_statistics(bad)


def test_paired_comparison_counts_wins_ties_losses_and_ratios():
    best = np.array([1.0, 2.0, 3.0, 4.0])
    other = np.array([2.0, 2.0, 1.5, 8.0])  # win, tie, loss, win
    c = paired_comparison(best, other)
    assert (c["wins"], c["ties"], c["losses"]) == (0.5, 0.25, 0.25)
    ratios = other / best  # 2, 1, 0.5, 2
    assert c["ratio_median"] == np.median(ratios) == 1.5
    assert (c["ratio_min"], c["ratio_max"]) == (0.5, 2.0)
    # two-sided sign test of 2 wins against 1 loss: P = 1 (by hand: 2 · (1/8 + 3/8) capped at 1)
    assert c["sign_test_p"] == pytest.approx(1.0)
    many = paired_comparison(np.ones(10), np.full(10, 2.0))
    assert many["wins"] == 1.0 and many["sign_test_p"] == pytest.approx(2 * 0.5**10)


def test_paired_comparison_needs_the_same_runs():
    with pytest.raises(ValueError, match="same runs"):
        paired_comparison([1.0, 2.0], [1.0])


def test_winner_has_the_lowest_median_and_compares_with_everyone():
    values = {"a": [3.0, 3.0, 3.0], "b": [1.0, 2.0, 9.0], "c": [2.5, 2.5, 2.5]}
    w = winner(values)
    assert w["variant"] == "b" and w["median"] == 2.0  # the mean of b (4) is the worst: the median decides
    assert w["runner_up"] == "c" and w["tied"] == []
    assert w["versus"]["c"]["median_excess"] == pytest.approx(0.25)
    assert w["versus"]["a"]["median_excess"] == pytest.approx(0.5)
    assert w["versus"]["c"]["wins"] == pytest.approx(2 / 3)  # b beats c in runs 1 and 2, loses run 3
    assert "b has the lowest median" in w["statement"] and "25 % higher" in w["statement"]
    assert "the worst, a, is 50 % higher" in w["statement"]


def test_winner_ties_go_to_the_first_variant_in_order_and_are_named():
    values = {"mi": [1.0, 2.0], "grid": [1.0, 2.0], "other": [5.0, 5.0]}
    w = winner(values, order=["grid", "mi", "other"], labels={"grid": "the grid", "mi": "MI"})
    assert w["variant"] == "grid" and w["tied"] == ["mi"] and w["runner_up"] == "other"
    assert w["versus"]["mi"]["ties"] == 1.0 and w["versus"]["mi"]["ratio_median"] == 1.0
    assert "the grid has the lowest median" in w["statement"] and "(tied with MI)" in w["statement"]
    all_tied = winner({"x": [1.0], "y": [1.0]})
    assert all_tied["runner_up"] is None and "every variant ties" in all_tied["statement"]


def test_winner_order_must_name_every_variant():
    with pytest.raises(ValueError, match="every variant"):
        winner({"a": [1.0], "b": [2.0]}, order=["a"])


def test_statement_names_variants_that_tie_with_the_runner_up_once():
    values = {"grid": [1.0, 1.0], "maxvar": [2.0, 2.0], "mi": [2.0, 2.0]}
    w = winner(values)
    assert w["runner_up"] == "maxvar"
    assert "the next best, maxvar (tied with mi), is 100 % higher" in w["statement"]
    assert "; the worst," not in w["statement"]
    assert "median ratio 2," in w["statement"]

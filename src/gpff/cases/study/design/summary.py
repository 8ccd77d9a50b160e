"""Summary statistics of per-run metrics and the winner: which variant has the lowest median, and by how much.

Everything here works on plain arrays (one value per run and variant), so it is checked against
NumPy on hand-made data; the study (:mod:`gpff.cases.study.design.study`) feeds it the runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["TIE_RTOL", "paired_comparison", "summary_statistics", "winner"]

#: Two values within this relative tolerance are equal (identical designs give bit-identical errors;
#: rounding noise of one evaluation is ≈ 1e-15 relative).
TIE_RTOL = 1e-9


def _values(values: ArrayLike, name: str = "values") -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a non-empty 1-D array of finite numbers, got shape {v.shape}")
    return v


def summary_statistics(values: ArrayLike) -> dict[str, float]:
    """Median, quartiles (NumPy's linear percentiles), mean, min, max and standard deviation (ddof = 0).

    Parameters
    ----------
    values : array_like, shape (R,)
        One value per run (any unit; the result has the same unit).

    Returns
    -------
    dict
        ``median``, ``q1``, ``q3``, ``mean``, ``min``, ``max``, ``std`` and ``runs`` (R).
    """
    v = _values(values)
    q1, median, q3 = np.percentile(v, [25.0, 50.0, 75.0])
    return {
        "median": float(median),
        "q1": float(q1),
        "q3": float(q3),
        "mean": float(np.mean(v)),
        "min": float(np.min(v)),
        "max": float(np.max(v)),
        "std": float(np.std(v)),
        "runs": int(v.size),
    }


def _sign_test(wins: int, losses: int) -> float:
    """Two-sided exact sign-test p-value of ``wins`` against ``losses`` (ties dropped); 1 without a decided pair."""
    if wins + losses == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(wins, wins + losses, 0.5).pvalue)


def paired_comparison(best: ArrayLike, other: ArrayLike, rtol: float = TIE_RTOL) -> dict[str, float]:
    """Run-by-run comparison of ``best`` against ``other`` (the same runs, the same order).

    Parameters
    ----------
    best, other : array_like, shape (R,)
        The two variants' values per run (lower is better), positive.
    rtol
        Values within this relative tolerance tie.

    Returns
    -------
    dict
        ``wins``, ``ties``, ``losses``: fractions of the runs where ``best`` is lower, equal, higher;
        ``ratio_median``, ``ratio_q1``, ``ratio_q3``, ``ratio_min``, ``ratio_max``: of ``other / best``
        per run; ``sign_test_p``: two-sided sign-test p-value of wins against losses.
    """
    a, b = _values(best, "best"), _values(other, "other")
    if a.shape != b.shape:
        raise ValueError(f"best and other must hold the same runs, got {a.size} and {b.size} values")
    if np.any(a <= 0.0):
        raise ValueError("best must be positive (its values divide the ratio other / best)")
    tol = rtol * np.maximum(np.abs(a), np.abs(b))
    win = a < b - tol
    loss = a > b + tol
    ratio = b / a
    q1, median, q3 = np.percentile(ratio, [25.0, 50.0, 75.0])
    n = a.size
    return {
        "wins": float(np.count_nonzero(win) / n),
        "ties": float(np.count_nonzero(~win & ~loss) / n),
        "losses": float(np.count_nonzero(loss) / n),
        "ratio_median": float(median),
        "ratio_q1": float(q1),
        "ratio_q3": float(q3),
        "ratio_min": float(np.min(ratio)),
        "ratio_max": float(np.max(ratio)),
        "sign_test_p": _sign_test(int(np.count_nonzero(win)), int(np.count_nonzero(loss))),
    }


def winner(
    values: Mapping[str, ArrayLike],
    order: Sequence[str] | None = None,
    labels: Mapping[str, str] | None = None,
    what: str = "worst-case error",
    rtol: float = TIE_RTOL,
) -> dict[str, Any]:
    """The variant with the lowest median of ``values``, and how it compares with every other one.

    Parameters
    ----------
    values
        Variant → its value per run, shape (R,) each (the same runs), lower is better, positive.
    order
        The variants in order of preference for exact ties (the simpler design first); default the
        mapping's order.
    labels
        Variant → words for the statement (default: the names).
    what
        What the values are, for the statement.
    rtol
        Medians (and paired values) within this relative tolerance tie.

    Returns
    -------
    dict
        ``variant`` (the winner), ``median``, ``tied`` (variants whose median ties the winner's,
        in ``order``), ``runner_up`` (the best variant that does not tie; None if all do),
        ``versus``: per other variant its ``median``, ``median_excess`` (its median / the winner's
        − 1), ``median_difference`` and the :func:`paired_comparison` with the winner; and
        ``statement``, one sentence saying which variant wins and by how much.
    """
    names = list(values) if order is None else list(order)
    if not names or set(names) != set(values):
        raise ValueError(f"order must list every variant once, got {names} for {sorted(values)}")
    words = {n: n for n in names} if labels is None else {n: labels.get(n, n) for n in names}
    medians = {n: float(np.median(_values(values[n], n))) for n in names}
    best = min(medians.values())
    best_name = next(n for n in names if medians[n] <= best * (1.0 + rtol))
    m_best = medians[best_name]
    tied = [n for n in names if n != best_name and abs(medians[n] - m_best) <= rtol * max(m_best, medians[n])]
    versus: dict[str, Any] = {}
    for n in names:
        if n == best_name:
            continue
        versus[n] = {
            "median": medians[n],
            "median_excess": medians[n] / m_best - 1.0,
            "median_difference": medians[n] - m_best,
            **paired_comparison(values[best_name], values[n], rtol),
        }
    others = [n for n in names if n != best_name and n not in tied]
    runner_up = min(others, key=lambda n: (medians[n], names.index(n))) if others else None
    return {
        "variant": best_name,
        "median": m_best,
        "tied": tied,
        "runner_up": runner_up,
        "versus": versus,
        "statement": _statement(best_name, tied, runner_up, versus, words, what, len(_values(values[best_name])), rtol),
    }


def _statement(
    best: str,
    tied: list[str],
    runner_up: str | None,
    versus: Mapping[str, Any],
    words: Mapping[str, str],
    what: str,
    runs: int,
    rtol: float = TIE_RTOL,
) -> str:
    head = f"{words[best]} has the lowest median {what} over {runs} run{'s' if runs != 1 else ''}"
    if tied:
        head += " (tied with " + ", ".join(words[t] for t in tied) + ")"
    if runner_up is None:
        return head + "; every variant ties."
    v = versus[runner_up]

    def ties_runner_up(name: str) -> bool:
        a, b = versus[name]["median"], v["median"]
        return abs(a - b) <= rtol * max(a, b)

    rest = [n for n in versus if n not in tied and n != runner_up]
    with_runner_up = [n for n in rest if ties_runner_up(n)]
    others = [n for n in rest if not ties_runner_up(n)]
    second = words[runner_up] + (
        " (tied with " + ", ".join(words[n] for n in with_runner_up) + ")" if with_runner_up else ""
    )
    text = (
        f"{head}: the next best, {second}, is {100 * v['median_excess']:.3g} % higher at the median, and the "
        f"winner is lower in {100 * v['wins']:.0f} % of the paired runs (median ratio {v['ratio_median']:.6g}, "
        f"sign test p = {v['sign_test_p']:.2g})"
    )
    if not others:
        return text + "."
    worst = max(others, key=lambda n: versus[n]["median_excess"])
    return text + f"; the worst, {words[worst]}, is {100 * versus[worst]['median_excess']:.3g} % higher."

"""Figures of the design-study report, drawn from the plain-data metrics (metrics.json content).

Each function returns a new :class:`matplotlib.figure.Figure` built without pyplot (no global
state, no interactive backend). Errors are shown in µm, positions in mm.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

__all__ = ["box_figure", "error_over_position_figure", "ratio_figure"]

UM, MM = 1e6, 1e3
_COLOURS = {"grid": "tab:blue", "max_variance": "tab:orange", "mi": "tab:green"}


def _colour(variant: str) -> str:
    return _COLOURS.get(variant.rpartition("_")[0], "0.4")


def _tick(label: str) -> str:
    """A variant's words on two short lines (e.g. "MI\nsymmetric")."""
    return label.replace(" kernel", "").replace(", ", "\n")


def _boxes(ax: Any, data: list[np.ndarray], names: list[str], labels: Mapping[str, str]) -> None:
    box = ax.boxplot(data, widths=0.55, patch_artist=True, showfliers=False)
    for patch, v in zip(box["boxes"], names):
        patch.set_facecolor(_colour(v))
        patch.set_alpha(0.35)
    rng = np.random.default_rng(0)  # a fixed jitter, so the figure is the same each time
    for i, d in enumerate(data, start=1):
        ax.plot(i + rng.uniform(-0.12, 0.12, d.size), d, ".", color="k", ms=3, alpha=0.6)
    ax.set_xticks(range(1, len(names) + 1), [_tick(labels[v]) for v in names], fontsize=8)
    ax.grid(axis="y", alpha=0.3)


def box_figure(metrics: Mapping[str, Any], metric: str, ylabel: str) -> Figure:
    """Box plots of one per-run metric (m) for every variant: median, quartiles, whiskers at 1.5 IQR, every run a dot.

    Left: the values (µm). Right: each run relative to its variant's median (parts per million), which
    shows the spread the noise causes when it is far smaller than the differences between variants.
    """
    names = list(metrics["variants"])
    data = [np.asarray(metrics["variant"][v][metric]["runs"], dtype=float) for v in names]
    fig = Figure(figsize=(11.0, 4.2))
    left, right = fig.subplots(1, 2)
    _boxes(left, [d * UM for d in data], names, metrics["labels"])
    left.set_ylabel(ylabel)
    relative = [(d / np.median(d) - 1.0) * 1e6 for d in data]
    _boxes(right, relative, names, metrics["labels"])
    right.axhline(0.0, color="k", lw=0.8)
    if max(float(np.max(np.abs(r))) for r in relative) > 100.0:  # a linear axis keeps its ticks within ±100 ppm
        right.set_yscale("symlog", linthresh=100.0)  # linear within ±100 ppm, logarithmic beyond
    right.set_ylabel("run / median of its variant − 1 [ppm]")
    fig.tight_layout()
    return fig


def ratio_figure(metrics: Mapping[str, Any], metric: str = "worst_case_error_m") -> Figure:
    """Per-run ratio of every other variant's ``metric`` to the winner's (1: a tie; > 1: the winner is better)."""
    verdict = metrics["winner"][metric]
    best = verdict["variant"]
    names = [v for v in metrics["variants"] if v != best]
    base = np.asarray(metrics["variant"][best][metric]["runs"], dtype=float)
    data = [np.asarray(metrics["variant"][v][metric]["runs"], dtype=float) / base for v in names]
    fig = Figure(figsize=(8.0, 3.8))
    ax = fig.subplots()
    box = ax.boxplot(data, widths=0.55, patch_artist=True, showfliers=False)
    for patch, v in zip(box["boxes"], names):
        patch.set_facecolor(_colour(v))
        patch.set_alpha(0.35)
    for i, d in enumerate(data, start=1):
        ax.plot(np.full(d.size, float(i)), d, "_", color="k", ms=8, alpha=0.6)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(range(1, len(names) + 1), [_tick(metrics["labels"][v]) for v in names], fontsize=8)
    ax.set_ylabel(f"ratio to {metrics['labels'][best]}")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def error_over_position_figure(metrics: Mapping[str, Any]) -> Figure:
    """Median over the runs of ‖e‖₂ at every position per variant, with the band between the quartiles."""
    x = np.asarray(metrics["positions_m"], dtype=float) * MM
    fig = Figure(figsize=(8.0, 4.2))
    ax = fig.subplots()
    for v in metrics["variants"]:
        curves = metrics["variant"][v]["error_2norm_m"]
        median = np.asarray(curves["median"], dtype=float) * UM
        ls = "-" if v.endswith("_symmetric") else "--"
        ax.plot(x, median, ls=ls, color=_colour(v), lw=1.3, label=metrics["labels"][v])
        lo, hi = (np.asarray(curves[k], dtype=float) * UM for k in ("q1", "q3"))
        ax.fill_between(x, lo, hi, color=_colour(v), alpha=0.15, lw=0)
    ax.set_xlabel("sensor position p [mm]")
    ax.set_ylabel("noise-free error 2-norm [µm]")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig

"""Figures of the CS2 report, drawn from the plain-data metrics (metrics.json content).

Each function takes parts of the metrics dictionary and returns a new
:class:`matplotlib.figure.Figure` built without pyplot. Positions are shown normalised, errors in µm.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

__all__ = [
    "LABELS",
    "DESIGN_LABELS",
    "errors_figure",
    "gp_along_y0_figure",
    "gp_map_figure",
    "ilc_centre_figure",
    "positions_figure",
    "time_domain_figure",
]

UM = 1e6
#: Display names of the methods.
LABELS: dict[str, str] = {
    "position_independent": "position independent (centre θ)",
    "gp": "GP feedforward",
    "local_ilcbf": "local ILCBF (same model, same trials)",
    "optimum": "optimum of the basis (true plant)",
}
DESIGN_LABELS: dict[str, str] = {
    "y_acceleration": "MI on the y acceleration GP (article)",
    "joint": "MI summed over both acceleration GPs",
}
_COLOR = {"position_independent": "tab:red", "gp": "tab:green", "local_ilcbf": "k", "optimum": "tab:purple"}
_DESIGN_COLOR = {"y_acceleration": "tab:orange", "joint": "tab:blue"}
_AXES = ("x", "y")


def _arr(value: Any) -> np.ndarray:
    return np.asarray(value, dtype=float)


def ilc_centre_figure(ilc: Mapping[str, Any], data_trials: tuple[int, int]) -> Figure:
    """Error 2-norm per axis and the five parameters per trial of the ILC at the centre."""
    fig = Figure(figsize=(8.0, 7.5))
    grid = fig.add_gridspec(4, 2)
    ax = fig.add_subplot(grid[0, :])
    trials = np.arange(1, len(ilc["error_2norm"]["x"]) + 1)
    for a, c in zip(_AXES, ("tab:blue", "tab:orange")):
        ax.semilogy(trials, _arr(ilc["error_2norm"][a]) * UM, "o-", ms=3, color=c, label=f"{a} axis")
    ax.axvspan(data_trials[0] - 0.5, data_trials[1] + 0.5, color="0.85", label="GP data (θ after these trials)")
    ax.set_ylabel("‖e‖₂ [µm]")
    ax.set_xlabel("trial j")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    theta = _arr(ilc["theta"])
    for k, name in enumerate(ilc["theta_names"]):
        sub = fig.add_subplot(grid[1 + k // 2, k % 2])
        sub.plot(trials, theta[:, k], "s-", ms=3, color="tab:green")
        sub.axvspan(data_trials[0] - 0.5, data_trials[1] + 0.5, color="0.9")
        sub.set_title(f"θ: {name}", fontsize=8)
        sub.ticklabel_format(axis="y", useOffset=False, style="sci", scilimits=(-3, 4))
        sub.tick_params(labelsize=7)
        sub.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def positions_figure(by_design: Mapping[str, Any], tests: Any) -> Figure:
    """The training positions of both designs (numbered in design order) and the test positions, xy plane."""
    fig = Figure(figsize=(9.0, 4.6))
    axes = fig.subplots(1, len(by_design), squeeze=False)[0]
    t = _arr(tests)
    for ax, (name, pos) in zip(axes, by_design.items()):
        p = _arr(pos)
        ax.plot(p[:, 0], p[:, 1], "-", color=_DESIGN_COLOR.get(name, "k"), lw=0.6, alpha=0.5)
        ax.scatter(p[:, 0], p[:, 1], color=_DESIGN_COLOR.get(name, "k"), s=28, zorder=3, label="training (order)")
        for i, (x, y) in enumerate(p):
            ax.annotate(str(i + 1), (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7)
        ax.scatter(t[:, 0], t[:, 1], marker="x", color="tab:red", s=40, zorder=4, label="test positions")
        for i, (x, y) in enumerate(t):
            ax.annotate(f"T{i + 1}", (x, y), textcoords="offset points", xytext=(4, -9), fontsize=7, color="tab:red")
        ax.set_xlim(-1.08, 1.08)
        ax.set_ylim(-1.08, 1.08)
        ax.set_aspect("equal")
        ax.set_title(DESIGN_LABELS.get(name, name), fontsize=9)
        ax.set_xlabel("x (normalised)")
        ax.set_ylabel("y (normalised)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def gp_map_figure(maps: Mapping[str, Any], positions: Mapping[str, Any], parameter: str, label: str) -> Figure:
    """Heat maps of a parameter's GP posterior mean per design, with that design's training positions."""
    names = [n for n in positions if n in maps]
    fig = Figure(figsize=(9.5, 4.2))
    axes = fig.subplots(1, len(names), squeeze=False)[0]
    x, y = _arr(maps["x"]), _arr(maps["y"])
    means = [_arr(maps[n][parameter]["mean"]) for n in names]
    lo, hi = min(float(m.min()) for m in means), max(float(m.max()) for m in means)
    for ax, name, mean in zip(axes, names, means):
        mesh = ax.pcolormesh(x, y, mean.T, shading="nearest", cmap="viridis", vmin=lo, vmax=hi, rasterized=True)
        p = _arr(positions[name])
        ax.scatter(p[:, 0], p[:, 1], color="w", edgecolor="k", s=22, zorder=3)
        ax.set_aspect("equal")
        ax.set_title(DESIGN_LABELS.get(name, name), fontsize=9)
        ax.set_xlabel("x (normalised)")
        ax.set_ylabel("y (normalised)")
        fig.colorbar(mesh, ax=ax, label=label, shrink=0.85)
    fig.tight_layout()
    return fig


def gp_along_y0_figure(kv: Mapping[str, Any], default: str) -> Figure:
    """The x acceleration GP along y = 0 beside the calibrated and the true K_x, as relative deviations."""
    fig = Figure(figsize=(8.0, 4.2))
    ax = fig.subplots()
    fine = kv["fine"]
    xf = _arr(fine["x"])

    def rel(v: np.ndarray) -> np.ndarray:
        return 100.0 * (v / np.mean(v) - 1.0)

    for name in (n[3:-5] for n in fine if n.startswith("gp_") and n.endswith("_mean")):
        mean, std = _arr(fine[f"gp_{name}_mean"]), _arr(fine[f"gp_{name}_std"])
        c = _DESIGN_COLOR.get(name, "tab:green")
        scale = 100.0 / np.mean(mean)
        style = "-" if name == default else "--"
        ax.plot(xf, rel(mean), style, color=c, label=f"GP mean of θ_x,acc: {DESIGN_LABELS.get(name, name)}")
        if name == default:
            ax.fill_between(xf, rel(mean) - 2 * std * scale, rel(mean) + 2 * std * scale, color=c, alpha=0.15)
    inv_true = 1.0 / _arr(fine["kmfc_true"])
    ax.plot(xf, rel(inv_true), ":", color="k", lw=1.4, label="1/K_x true")
    x = _arr(kv["x"])
    ax.plot(x, rel(1.0 / _arr(kv["kmfc_calibrated"])), "o", color="tab:red", label="1/K_x calibrated (segments)")
    ax.set_xlabel("x (normalised), y = 0")
    ax.set_ylabel("deviation from the mean [%]")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def errors_figure(measured: Mapping[str, Any], noise_free: Mapping[str, Any], n_tests: int) -> Figure:
    """Error 2-norm per test position and method: measured (mean of the repeats) and noise free, per axis."""
    fig = Figure(figsize=(9.0, 6.4))
    axes = fig.subplots(2, 2, sharex=True)
    idx = np.arange(n_tests)
    width = 0.8 / len(LABELS)
    for row, (table, what) in enumerate(((measured, "measured"), (noise_free, "noise free"))):
        for col, a in enumerate(_AXES):
            ax = axes[row, col]
            for k, m in enumerate(LABELS):
                ax.bar(idx + (k - 1.5) * width, _arr(table[m][a]) * UM, width, color=_COLOR[m], label=LABELS[m])
            ax.set_yscale("log")
            ax.set_title(f"{a} axis, {what}", fontsize=9)
            ax.set_ylabel("‖e‖₂ [µm]")
            ax.grid(True, axis="y", which="both", alpha=0.3)
            ax.set_xticks(idx, [f"T{i + 1}" for i in idx])
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def time_domain_figure(td: Mapping[str, Any]) -> Figure:
    """Noise-free error over time at the focus position: every method, then the GP mean ± σ variants."""
    fig = Figure(figsize=(9.0, 6.2))
    axes = fig.subplots(2, 2, sharex=True)
    t = _arr(td["time_s"]) * 1e3
    for col, a in enumerate(_AXES):
        for m in LABELS:
            axes[0, col].plot(t, _arr(td["error"][m][a]) * UM, color=_COLOR[m], lw=1, label=LABELS[m])
        axes[0, col].set_title(f"{a} axis", fontsize=9)
        axes[1, col].plot(t, _arr(td["error"]["gp"][a]) * UM, color="tab:green", label="GP mean")
        axes[1, col].plot(
            t, _arr(td["gp_band"]["plus_sigma"][a]) * UM, "--", color="tab:green", lw=0.9, label="GP mean + σ"
        )
        axes[1, col].plot(
            t, _arr(td["gp_band"]["minus_sigma"][a]) * UM, ":", color="tab:green", lw=0.9, label="GP mean − σ"
        )
        axes[1, col].set_xlabel("time [ms]")
        for ax in axes[:, col]:
            ax.set_ylabel("e [µm]")
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig

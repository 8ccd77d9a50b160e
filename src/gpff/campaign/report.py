"""An HTML report of a campaign so far: configuration, ILC, GPs, design, hyperparameters.

Two steps, so the rendering never touches the engine:
:func:`~gpff.campaign.snapshot.campaign_snapshot` reads everything the report
shows from a :class:`~gpff.campaign.engine.Campaign` (its store and
configuration, read only) into plain data, and :func:`render_campaign_report`
draws that data with the case-agnostic helpers of :mod:`gpff.report.figures`
into a self-contained page (:class:`~gpff.report.html.HtmlReport`).
:func:`write_campaign_report` does both.

A campaign may be unfinished or empty: every section then says what is
missing instead of failing. Where a GP's posterior std is large against the
spread of its data (:func:`gpff.campaign.status.extrapolated_regions`), the
page says so and shades those positions: the feedforward there is extrapolated.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from gpff.campaign.snapshot import POSITION_UNIT, CampaignSnapshot, StepView, campaign_snapshot
from gpff.report import figures
from gpff.report.figures import format_position
from gpff.report.html import HtmlReport

if TYPE_CHECKING:  # pragma: no cover
    from gpff.campaign.engine import Campaign

__all__ = ["CampaignSnapshot", "StepView", "campaign_snapshot", "render_campaign_report", "write_campaign_report"]

Array = NDArray[np.float64]

#: Names of the figures the report may write (also the files it replaces in ``figures/``).
FIGURE_NAMES = ("ilc-convergence", "gp-posterior", "mi-deltas", "positions")


# -- rendering ---------------------------------------------------------------------------------
def write_campaign_report(campaign: Campaign, out_dir: str | Path | None = None) -> Path:
    """Write the HTML report of a campaign so far.

    Parameters
    ----------
    campaign
        An open campaign (finished, unfinished or empty); only read.
    out_dir
        Output folder; default ``campaign.directory / "report"``.

    Returns
    -------
    pathlib.Path
        ``out_dir / "report.html"`` (self-contained); the figures are also
        saved as ``out_dir / "figures" / NAME.png`` and ``NAME.svg``.
    """
    out = Path(campaign.directory) / "report" if out_dir is None else Path(out_dir)
    return render_campaign_report(campaign_snapshot(campaign), out)


def render_campaign_report(snapshot: CampaignSnapshot, out_dir: str | Path) -> Path:
    """Render a snapshot into ``out_dir / "report.html"`` and ``out_dir / "figures"``; returns the page path."""
    out = Path(out_dir)
    figure_dir = out / "figures"
    for name in FIGURE_NAMES:  # a figure this report no longer draws must not linger
        for ext in (".png", ".svg"):
            (figure_dir / f"{name}{ext}").unlink(missing_ok=True)
    page = HtmlReport(snapshot.title, figure_dir=figure_dir)
    page.heading("Summary")
    page.table(snapshot.summary, header=["item", "value"])
    if not snapshot.steps:
        page.paragraph(
            "Nothing has run yet: no position has been decided and no trial is recorded. Run "
            "'gpff campaign run DIR' (simulated machine) or 'gpff campaign next DIR' (real machine); "
            "the sections below fill in as trials arrive.",
            note=True,
        )
    for section in (_ilc_section, _gp_section, _design_section, _positions_section, _hyper_section):
        section(page, snapshot)
    return page.write(out / "report.html")


def _ilc_section(page: HtmlReport, snap: CampaignSnapshot) -> None:
    page.heading("ILC convergence per position")
    steps = [s for s in snap.steps if s.error_2norms.size]
    if not steps:
        page.paragraph("No trials yet.", note=True)
        return
    fig = figures.ilc_convergence(
        [s.error_2norms for s in steps],
        [s.thetas for s in steps],
        snap.names,
        labels=[f"{s.step + 1}: {format_position(s.position, POSITION_UNIT)}" for s in steps],
        data_trials=snap.data_trials,
    )
    page.figure(
        fig,
        "ilc-convergence",
        "Left: error 2-norm per trial (log scale), one line per position in the order measured. Others: θ per "
        "trial (0: before the first trial) per parameter; shaded: trials whose θ becomes GP data.",
    )
    rows = [
        (
            s.step + 1,
            format_position(s.position, POSITION_UNIT),
            f"{s.error_2norms.size}/{snap.trials_per_position}",
            float(s.error_2norms[0]),
            float(s.error_2norms[-1]),
            *(float(v) for v in s.thetas[-1]),
        )
        for s in steps
    ]
    page.table(
        rows,
        header=["step", "position", "trials", "‖e‖₂ first [m]", "‖e‖₂ last [m]", *(f"θ last: {n}" for n in snap.names)],
    )


def _gp_section(page: HtmlReport, snap: CampaignSnapshot) -> None:
    page.heading("GP posterior per parameter")
    if snap.mean is None or snap.std is None:
        page.paragraph("No GP data yet: estimates are added after the last trial of the first position.", note=True)
        return
    n = len({tuple(p) for p in snap.train_x})
    if snap.dim == 1:
        fig = figures.gp_band(snap.query, snap.mean, snap.std, snap.train_x, snap.train_y, snap.names, POSITION_UNIT)
        caption = (
            f"Posterior mean ± 2σ of every parameter over the domain, with the {snap.train_x.shape[0]} "
            f"estimates at {n} positions used as training data."
            if not snap.train_means
            else f"Posterior mean ± 2σ of every parameter over the domain, with the mean of the estimates at "
            f"each of the {n} training positions."
        )
        if _shade_extrapolated(fig, snap):
            caption += " Grey: extrapolated (see below)."
    elif snap.dim == 2:
        fig = figures.gp_maps(snap.query, snap.mean, snap.std, snap.train_x, snap.names, POSITION_UNIT)
        caption = (
            f"Posterior mean (left) and standard deviation (right) per parameter over the candidates, with the "
            f"{n} training positions."
        )
    else:
        page.paragraph(
            f"Posterior maps are drawn for 1-D and 2-D positions only (this domain has d = {snap.dim}).", note=True
        )
        _extrapolation_note(page, snap)
        return
    page.figure(fig, "gp-posterior", caption)
    _extrapolation_note(page, snap)


def _shade_extrapolated(fig: Any, snap: CampaignSnapshot) -> bool:
    """Shade the extrapolated intervals of each parameter on its panel of a 1-D band figure; True if any."""
    if snap.extrapolation is None:
        return False
    x = np.unique(snap.candidates[:, 0])
    half = 0.5 * float(np.min(np.diff(x))) if x.size > 1 else 0.0
    shaded = False
    for ax, entry in zip(fig.axes, snap.extrapolation["parameters"]):
        for lo, hi in entry["intervals"] or []:
            lo, hi = max(lo - half, snap.domain[0, 0]), min(hi + half, snap.domain[0, 1])
            ax.axvspan(lo * 1e3, hi * 1e3, color="0.5", alpha=0.2, lw=0, zorder=0)  # axes in POSITION_UNIT = mm
            shaded = True
    return shaded


def _region(entry: dict[str, Any]) -> str:
    """The flagged positions of one parameter, for people (intervals in 1-D, else their bounding box)."""
    if entry["intervals"] is not None:
        return ", ".join(
            format_position([lo], POSITION_UNIT) if lo == hi else f"{lo * 1e3:.4g} … {hi * 1e3:.4g} mm"
            for lo, hi in entry["intervals"]
        )
    lower, upper = entry["box"]
    return f"within {format_position(lower, POSITION_UNIT)} … {format_position(upper, POSITION_UNIT)}"


def _extrapolation_note(page: HtmlReport, snap: CampaignSnapshot) -> None:
    """Say where any parameter's posterior std is large against the spread of its data."""
    if snap.extrapolation is None:
        return
    ratio = snap.extrapolation["ratio"]
    entries = snap.extrapolation["parameters"]
    rule = (
        f"a candidate counts as extrapolated for a parameter where its posterior std exceeds {ratio:g} × the "
        "spread of that parameter's data (max − min of its estimates; the ±2σ band is then wider than the "
        "range of the data): the feedforward computed there is extrapolated, not learned"
    )
    flagged = [e for e in entries if e["flagged"]]
    if not flagged:
        page.paragraph(f"No extrapolated region on the candidates: {rule}.")
        return
    where = "; ".join(f"{e['name']} at {_region(e)}" for e in flagged)
    page.paragraph(
        f"Extrapolated: {where}. Here {rule}; measure "
        "positions there, or give the GP a prior that matches the physics, before relying on it.",
        note=True,
    )
    rows = [
        (
            e["name"],
            float(e["spread"]),
            f"{e['flagged']}/{e['candidates']}",
            _region(e) if e["flagged"] else "—",
            "—" if e["worst"]["ratio"] is None else float(e["worst"]["ratio"]),
            format_position(e["worst"]["position"], POSITION_UNIT),
        )
        for e in entries
    ]
    page.table(
        rows,
        header=["parameter", "spread of its data", "extrapolated candidates", "where", "largest std / spread", "at"],
    )


def _design_section(page: HtmlReport, snap: CampaignSnapshot) -> None:
    page.heading("Experiment design: δ(p) per mutual-information step")
    mi = [s for s in snap.steps if s.deltas is not None]
    if not mi:
        if not snap.steps:
            why = "nothing has run yet"
        elif all(s.strategy == "positions" for s in snap.steps):
            why = "the design strategy lists the positions (no mutual information)"
        else:
            why = "no position was chosen by mutual information yet"
        page.paragraph(f"No δ(p) to show: {why}.", note=True)
        return
    if snap.dim > 2:
        page.paragraph(f"δ(p) maps are drawn for 1-D and 2-D positions only (d = {snap.dim}).", note=True)
        return
    picks = np.array([_pick(s, snap.candidates) for s in mi], dtype=np.intp)
    fig = figures.deltas_evolution(
        snap.candidates,
        np.array([s.deltas for s in mi]),
        picks,
        steps=[s.step + 1 for s in mi],
        position_unit=POSITION_UNIT,
    )
    used = ", ".join(snap.names[i] for i in snap.design_parameters)
    caption = (
        "δ(p) = σ²(p | A) / σ²(p | rest) over the candidates before each MI pick (the product over the design "
        f"GPs: {used}); the maximiser is the pick (star). Gaps / white dots: positions already chosen."
    )
    if snap.dim == 2:
        caption = caption.replace("δ(p) = ", "½ ln δ(p) (nats), δ = ")
    page.figure(fig, "mi-deltas", caption)


def _pick(step: StepView, candidates: Array) -> int:
    if step.candidate_index is not None:
        return int(step.candidate_index)
    return int(np.argmin(np.max(np.abs(candidates - step.position.reshape(1, -1)), axis=1)))


def _positions_section(page: HtmlReport, snap: CampaignSnapshot) -> None:
    page.heading("Chosen positions")
    if not snap.steps:
        page.paragraph("No position decided yet.", note=True)
        return
    if snap.dim <= 2:
        fig = figures.positions_map(
            np.array([s.position for s in snap.steps]),
            snap.domain,
            given=[s.given for s in snap.steps],
            position_unit=POSITION_UNIT,
        )
        caption = "Positions in the order they were measured over the domain (squares: given, circles: chosen by MI)."
        if len(snap.steps) > snap.completed_steps:
            caption += f" Position {len(snap.steps)} is still in progress."
        page.figure(fig, "positions", caption)
    else:
        page.paragraph(
            f"The positions map is drawn for 1-D and 2-D positions only (d = {snap.dim}); see the table.", note=True
        )
    rows = [
        (
            s.step + 1,
            format_position(s.position, POSITION_UNIT),
            s.strategy,
            f"{s.error_2norms.size}/{snap.trials_per_position}",
            "—" if s.gain is None else float(s.gain),
        )
        for s in snap.steps
    ]
    page.table(rows, header=["step", "position", "strategy", "trials", "½ ln δ of the pick [nats]"])


def _format_hyper(entry: dict[str, Any]) -> str:
    def value(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return str(v)

    return ", ".join(f"{k} = {value(v)}" for k, v in entry.items())


def _hyper_rows(label: Any, position: str, hyper: dict[str, Any], names: tuple[str, ...]) -> list[tuple[Any, ...]]:
    params = hyper.get("parameters", [])
    fitted = "fitted" if hyper.get("optimized") else "configured"
    return [
        (label, position, names[i] if i < len(names) else str(i), fitted, _format_hyper(p))
        for i, p in enumerate(params)
    ]


def _hyper_section(page: HtmlReport, snap: CampaignSnapshot) -> None:
    page.heading("GP hyperparameters per decision")
    rows: list[tuple[Any, ...]] = []
    for s in snap.steps:
        if s.hyperparameters:
            rows += _hyper_rows(s.step + 1, format_position(s.position, POSITION_UNIT), s.hyperparameters, snap.names)
    rows += _hyper_rows("current", "—", snap.hyperparameters, snap.names)
    page.paragraph(
        "The hyperparameters each MI decision used (given positions use none), then those of the current "
        "model. SI units: length scales in m, variances in the parameter's unit²; 'configured' means the "
        "configuration's values (not yet enough positions to fit them)."
    )
    page.table(rows, header=["step", "position", "parameter", "source", "hyperparameters"])

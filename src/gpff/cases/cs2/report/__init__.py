"""Render the CS2 result (the metrics.json content) into report.html and figures/.

:func:`write_cs2_report` needs nothing but the metrics dictionary, so a report can be rebuilt from
a saved metrics.json. Every number on the page comes from it and every verdict is the study's
(``claims.verdicts``, :mod:`gpff.cases.cs2.claims`): the page judges nothing itself.

One module per part of the page: ``_overview`` (the claims), ``_learning`` (twin and set-up, ILC
at the centre, the designs, the GPs and the calibration), ``_results`` (the test positions, the
time domain, the design comparison, numbers and settings); ``_common`` holds the headings and
formats. The figures are :mod:`gpff.cases.cs2.figures`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gpff.cases.cs2.report._common import SECTIONS
from gpff.cases.cs2.report._learning import _calibration, _centre, _designs, _setup
from gpff.cases.cs2.report._overview import _summary
from gpff.cases.cs2.report._results import _comparison, _configuration, _evaluation, _numbers, _time
from gpff.report.html import HtmlReport

__all__ = ["FIGURES", "SECTIONS", "load_metrics", "write_cs2_report"]

#: Figure names written to figures/ (PNG and SVG each).
FIGURES = (
    "ilc_centre",
    "positions",
    "gp_acceleration_x_map",
    "gp_acceleration_y_map",
    "gp_acceleration_x_along_y0",
    "errors_by_position",
    "time_domain",
)


def write_cs2_report(metrics: Mapping[str, Any], out_dir: str | Path) -> Path:
    """Write ``out_dir/report.html`` (self-contained) and ``out_dir/figures/*.png|svg``; returns the page's path."""
    if "verdicts" not in metrics.get("claims", {}):
        raise ValueError("these metrics have no claims.verdicts; run gpff cs2 again to write them")
    out = Path(out_dir)
    report = HtmlReport("gpff — case study 2: wirebonder with motor force ripple", out / "figures")
    for section in (
        _summary,
        _setup,
        _centre,
        _designs,
        _calibration,
        _evaluation,
        _time,
        _comparison,
        _numbers,
        _configuration,
    ):
        section(report, metrics)
    return report.write(out / "report.html")


def load_metrics(path: str | Path) -> dict[str, Any]:
    """Read a metrics.json written by ``gpff cs2``."""
    return json.loads(Path(path).read_text(encoding="utf-8"))

"""What the page's sections share: headings and the formatting of positions, flags and ratios."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Section headings of the page, in order.
SECTIONS = (
    "Summary: the article's claims on this twin",
    "The twin and the set-up",
    "ILC at the centre",
    "Sequential MI designs",
    "The x acceleration GP and the motor-constant calibration",
    "Feedforward at the test positions",
    "Time domain at the test position with the largest gain",
    "Which design driver: the comparison",
    "Numbers and runtime",
    "Configuration",
)


def _yes(value: Any) -> str:
    """A verdict as text (None: the test positions give no case)."""
    if value is None:
        return "no case"
    return "yes" if value else "NO"


def _pos(p: Sequence[float]) -> str:
    return f"({p[0]:+.3g}, {p[1]:+.3g})"


def _list(values: Sequence[float], fmt: str = ".3g") -> str:
    return ", ".join(f"{v:{fmt}}" for v in values)


def _num(value: float | None, fmt: str = ".4f") -> str:
    """A number, or "—" for None (NaN in metrics.json)."""
    return "—" if value is None else f"{value:{fmt}}"

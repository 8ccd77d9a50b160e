"""``gpff study``: the command group of the Monte-Carlo studies (:data:`gpff.cases.study.STUDIES`).

Registering imports only the studies' command modules, which import nothing of the numerical
stack, so ``gpff --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

from gpff.cases.study import STUDIES

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    """Register ``study`` and its subcommands on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "study",
        help="Monte-Carlo studies over noise realisations (gpff study design: grid vs max-variance vs MI on CS1)",
        description="Studies that repeat a case study over many noise realisations and seeds and report the "
        "distribution of its results.",
        epilog="docs/design-study.md describes gpff study design.",
    )
    sub = p.add_subparsers(dest="study", metavar="STUDY")
    for module in STUDIES.values():
        importlib.import_module(module).add_parser(sub)
    p.set_defaults(func=run, study_parser=p)


def run(args: argparse.Namespace) -> int:
    """``gpff study`` without a study: list the studies (exit 0)."""
    args.study_parser.print_help()
    return 0

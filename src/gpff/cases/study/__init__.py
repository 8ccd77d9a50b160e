"""Studies over many noise realisations: ``gpff study <name>``.

Each study is a package ``gpff.cases.study.<name>`` whose ``command`` module registers the
subcommand (``add_parser``) without importing the numerical stack and runs it (``run``).
:data:`STUDIES` is the registry ``gpff study`` reads. The one study so far is
:mod:`gpff.cases.study.design`: grid, maximum-variance and MI designs of case study 1 compared
over Monte-Carlo runs (docs/design-study.md).
"""

from __future__ import annotations

__all__ = ["STUDIES"]

#: ``gpff study`` subcommand → module with ``add_parser(subparsers)`` and ``run(args)``.
STUDIES: dict[str, str] = {
    "design": "gpff.cases.study.design.command",
}

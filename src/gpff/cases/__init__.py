"""Case studies: each one package ``gpff.cases.<case>`` with its configuration, study, report and command.

A case package holds

- its configuration and study (plain-data results; every verdict is computed
  there and written to its metrics.json),
- its report (page and figures, rendered from those plain data only),
- its command, ``gpff.cases.<case>.command``: ``add_parser(subparsers)`` registers
  the ``gpff <case>`` subcommand without importing the numerical stack, and
  ``run(args)`` runs it (the heavy imports happen there).

:data:`COMMANDS` is the registry the ``gpff`` command line reads: adding a case
is one line here and its package.
"""

from __future__ import annotations

__all__ = ["COMMANDS"]

#: ``gpff`` subcommand → module with ``add_parser(subparsers)`` and ``run(args)``, in the order of ``gpff --help``.
COMMANDS: dict[str, str] = {
    "cs1": "gpff.cases.cs1.command",
    "cs2": "gpff.cases.cs2.command",
    "demo": "gpff.cases.demo.command",
    "study": "gpff.cases.study.command",
}

"""The design study (docs/design-study.md): CS1's designs compared over Monte-Carlo runs.

The equidistant grid, greedy maximum posterior variance (entropy) and greedy mutual information,
each with the symmetric kernel (eq. 35) and the plain one, are learned with R noise realisations;
each run's GP feedforward is scored noise free at every evaluation position from one sweep of
the beam's loop data. The report shows the distributions of the worst-case error over position
and of the error at the beam ends, and says which design wins and by how much.

>>> from gpff.cases.study.design import DesignStudyConfig, run_design_study
>>> result = run_design_study(DesignStudyConfig().quick())   # doctest: +SKIP
>>> result.metrics["winner"]["worst_case_error_m"]["statement"]  # doctest: +SKIP

One module per idea: :mod:`~gpff.cases.study.design.choices` (names, limits; light),
:mod:`~gpff.cases.study.design.config`, :mod:`~gpff.cases.study.design.designs` (kernels, fits,
designs), :mod:`~gpff.cases.study.design.runs` (one run and its seeds),
:mod:`~gpff.cases.study.design.study` (sweep, runs, metrics), :mod:`~gpff.cases.study.design.summary`
(statistics, the winner), :mod:`~gpff.cases.study.design.figures`,
:mod:`~gpff.cases.study.design.report` and :mod:`~gpff.cases.study.design.command`
(``gpff study design``). The names below are loaded on first use.
"""

from __future__ import annotations

from gpff.lazy import lazy_exports

#: Public name → module that defines it (imported on first access).
_EXPORTS = {
    "DEFAULT_RUNS": "gpff.cases.study.design.choices",
    "VARIANTS": "gpff.cases.study.design.choices",
    "DesignStudyConfig": "gpff.cases.study.design.config",
    "DesignStudyResult": "gpff.cases.study.design.study",
    "run_design_study": "gpff.cases.study.design.study",
    "summary_statistics": "gpff.cases.study.design.summary",
    "winner": "gpff.cases.study.design.summary",
    "write_design_study_report": "gpff.cases.study.design.report",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

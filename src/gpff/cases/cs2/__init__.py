"""Case study 2 (docs/cs2.md): the wirebonder with motor force ripple of the article's §V, on its digital twin.

ILCBF learns the eq. (37) block basis at 15 positions chosen by sequential mutual information (two
design drivers: the y acceleration GP, the article's, and both acceleration GPs jointly); one GP
per parameter interpolates over (x, y); GP feedforward is compared with position-independent
feedforward, local ILCBF and the basis's optimum at six test positions, measured and noise free;
and the x acceleration GP is validated against a traditional motor-constant calibration.

>>> from gpff.cases.cs2 import CS2Config, run_cs2
>>> result = run_cs2(CS2Config().quick())                  # doctest: +SKIP
>>> result.metrics["claims"]["verdicts"]["ilc_center_converges"]  # doctest: +SKIP

The package: :mod:`~gpff.cases.cs2.config` (with :mod:`~gpff.cases.cs2.choices`), the learning
:mod:`~gpff.cases.cs2.training` (:func:`learn`), :mod:`~gpff.cases.cs2.evaluation`,
:mod:`~gpff.cases.cs2.validation`, :mod:`~gpff.cases.cs2.claims`, :mod:`~gpff.cases.cs2.study`
(:func:`run_cs2`), the page :mod:`~gpff.cases.cs2.report` with :mod:`~gpff.cases.cs2.figures`, and
:mod:`~gpff.cases.cs2.command` (``gpff cs2``). Names load on first use.
"""

from __future__ import annotations

from gpff.lazy import lazy_exports

#: Public name → module that defines it (imported on first access).
_EXPORTS = {
    "DESIGNS": "gpff.cases.cs2.choices",
    "DESIGN_PARAMETERS": "gpff.cases.cs2.choices",
    "PARAMETER_NAMES": "gpff.cases.cs2.choices",
    "CS2Config": "gpff.cases.cs2.config",
    "DEFAULT_TEST_POSITIONS": "gpff.cases.cs2.config",
    "Training": "gpff.cases.cs2.training",
    "learn": "gpff.cases.cs2.training",
    "position_seed": "gpff.cases.cs2.training",
    "METHODS": "gpff.cases.cs2.evaluation",
    "THRESHOLDS": "gpff.cases.cs2.claims",
    "CS2Result": "gpff.cases.cs2.study",
    "run_cs2": "gpff.cases.cs2.study",
    "write_cs2_report": "gpff.cases.cs2.report",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

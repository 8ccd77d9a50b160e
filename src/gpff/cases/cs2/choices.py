"""The names CS2's configuration and its command share, importable without the numerical stack.

``gpff cs2 --help`` lists these choices, so they live apart from
:mod:`gpff.cases.cs2.config` (which needs NumPy and the twin).
"""

from __future__ import annotations

__all__ = ["DESIGNS", "DESIGN_PARAMETERS", "PARAMETER_NAMES", "QUICK"]

#: θ of the eq. (37) block basis, in order (:func:`gpff.machines.wirebonder.cs2_basis`).
PARAMETER_NAMES = ("x acceleration", "x velocity", "y acceleration", "y velocity", "y snap")

#: The design drivers: the parameter GPs whose mutual information picks the next position.
#: "y_acceleration" is the article's (§V: the GP of the y-axis acceleration parameter alone);
#: "joint" sums the information of both axes' acceleration GPs (an extension).
DESIGN_PARAMETERS: dict[str, tuple[int, ...]] = {"y_acceleration": (2,), "joint": (0, 2)}
DESIGNS = tuple(DESIGN_PARAMETERS)

#: Settings of ``gpff cs2 --quick`` (tests, previews): fewer positions and trials, a coarser grid.
QUICK: dict[str, object] = {
    "n_positions": 5,
    "n_trials": 8,
    "data_trials": (5, 8),
    "grid_points": 11,
    "eval_trials": 2,
    "calibration_segments": 8,
}

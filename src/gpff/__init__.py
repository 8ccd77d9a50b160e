"""gpff: position-dependent motion feedforward via Gaussian processes.

Estimate feedforward parameters at fixed positions with iterative learning
control with basis functions (ILCBF), interpolate them over position with
Gaussian processes carrying physical prior knowledge, and choose where to learn
with mutual-information experiment design (Poot et al., IEEE TCST 2024).
"""

from gpff.lazy import lazy_exports

#: The package version; the one definition (pyproject.toml reads it from here). Written out rather than
#: looked up with importlib.metadata, which costs ~0.1 s of every command's start-up.
__version__ = "0.1.0"

#: The main building blocks, importable from the top level (loaded on first use, so that
#: ``import gpff`` stays cheap): name → module.
_EXPORTS = {
    "Basis": "gpff.basis",
    "Term": "gpff.basis",
    "ClosedLoop": "gpff.loop",
    "Trial": "gpff.loop",
    "ILCBF": "gpff.ilc",
    "DataDrivenILCBF": "gpff.ilc.datadriven",
    "SimulatedMachine": "gpff.machines",
    "FlexibleBeam": "gpff.machines.beam",
    "ParameterModel": "gpff.gp",
    "PositionDependentFeedforward": "gpff.feedforward",
    "ReflectiveSymmetric": "gpff.kernels",
    "FoldedKernel": "gpff.kernels",
    "OnAxes": "gpff.kernels",
    "a_priori_design": "gpff.design",
    "sequential_step": "gpff.design",
    "greedy_mutual_information": "gpff.design",
    "Campaign": "gpff.campaign.engine",
    "fourth_order": "gpff.trajectory",
    "fifth_order": "gpff.trajectory",
    "lead_controller": "gpff.controllers",
}

__all__ = ["__version__", *_EXPORTS]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

"""CS2 digital twin: a wirebonder's stacked xyz stage with motor force ripple (the article's §V).

- :mod:`~gpff.machines.wirebonder.params`: :class:`WirebonderParams` (validated SI parameters, documented
  defaults) and the position scale (:func:`to_physical`, :func:`to_normalised`);
- :mod:`~gpff.machines.wirebonder.motor`: the true motor force constants :func:`kmfc_x`, :func:`kmfc_y`;
- :mod:`~gpff.machines.wirebonder.plant`: rigid-body mechanics, feedback, :func:`nominal_loop`, :func:`frozen_loop`;
- :mod:`~gpff.machines.wirebonder.simulate`: the nonlinear trial (fixed-point iteration of exact LTI simulations);
- :mod:`~gpff.machines.wirebonder.machine`: :class:`WirebonderTwin`, the Machine;
- :mod:`~gpff.machines.wirebonder.reference`: the CS2 move (:func:`cs2_reference`) and basis (:func:`cs2_basis`);
- :mod:`~gpff.machines.wirebonder.calibration`: the traditional motor-constant calibration.
"""

from gpff.machines.wirebonder.calibration import MotorCalibration, calibrate_motor_constant
from gpff.machines.wirebonder.machine import WirebonderTrial, WirebonderTwin
from gpff.machines.wirebonder.motor import kmfc, kmfc_ratio, kmfc_x, kmfc_y
from gpff.machines.wirebonder.params import WirebonderParams, to_normalised, to_physical
from gpff.machines.wirebonder.plant import frozen_loop, nominal_loop
from gpff.machines.wirebonder.reference import CS2Motion, cs2_basis, cs2_reference
from gpff.machines.wirebonder.simulate import NotConvergedError

__all__ = [
    "CS2Motion",
    "MotorCalibration",
    "NotConvergedError",
    "WirebonderParams",
    "WirebonderTrial",
    "WirebonderTwin",
    "calibrate_motor_constant",
    "cs2_basis",
    "cs2_reference",
    "frozen_loop",
    "kmfc",
    "kmfc_ratio",
    "kmfc_x",
    "kmfc_y",
    "nominal_loop",
    "to_normalised",
    "to_physical",
]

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

from typing import TYPE_CHECKING

from gpff.lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from gpff.machines.wirebonder.calibration import MotorCalibration, calibrate_motor_constant
    from gpff.machines.wirebonder.machine import WirebonderTrial, WirebonderTwin
    from gpff.machines.wirebonder.motor import kmfc, kmfc_ratio, kmfc_x, kmfc_y
    from gpff.machines.wirebonder.params import WirebonderParams, to_normalised, to_physical
    from gpff.machines.wirebonder.plant import frozen_loop, nominal_loop
    from gpff.machines.wirebonder.reference import CS2Motion, cs2_basis, cs2_reference
    from gpff.machines.wirebonder.simulate import NotConvergedError

#: Public name → its module, imported when the name is first used (the parameters and the motor
#: constants need no python-control; the campaign configuration reads them).
_EXPORTS = {
    "CS2Motion": "gpff.machines.wirebonder.reference",
    "MotorCalibration": "gpff.machines.wirebonder.calibration",
    "NotConvergedError": "gpff.machines.wirebonder.simulate",
    "WirebonderParams": "gpff.machines.wirebonder.params",
    "WirebonderTrial": "gpff.machines.wirebonder.machine",
    "WirebonderTwin": "gpff.machines.wirebonder.machine",
    "calibrate_motor_constant": "gpff.machines.wirebonder.calibration",
    "cs2_basis": "gpff.machines.wirebonder.reference",
    "cs2_reference": "gpff.machines.wirebonder.reference",
    "frozen_loop": "gpff.machines.wirebonder.plant",
    "kmfc": "gpff.machines.wirebonder.motor",
    "kmfc_ratio": "gpff.machines.wirebonder.motor",
    "kmfc_x": "gpff.machines.wirebonder.motor",
    "kmfc_y": "gpff.machines.wirebonder.motor",
    "nominal_loop": "gpff.machines.wirebonder.plant",
    "to_normalised": "gpff.machines.wirebonder.params",
    "to_physical": "gpff.machines.wirebonder.params",
}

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

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

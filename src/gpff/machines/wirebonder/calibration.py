"""The traditional motor-force-constant calibration: small motions per segment, control effort against the nominal.

The axis' stroke is cut into equal segments; in each, the machine runs a short
back-and-forth move centred on the segment (a fifth-order profile there and
back) with a nominal mass feedforward ``m₀ r̈``. Where the motor delivers
``K/K_nominal`` times its command u, holding the motion takes
``u ≈ (K_nominal/K)·(m r̈ + b ṙ + F_c sign ṙ)``; a least-squares fit of the
measured command on ``[m₀ r̈, ṙ, sign ṙ]`` over the move gives the coefficient
``α = (K_nominal/K)·(m/m₀)`` of the first column, so ``K̂ = K_nominal/α`` with
``m₀ = m``. A force held over a sample acts, on average, half a sample late: the
feedforward and the regressors are evaluated at ``t_k + ts/2``. Without that shift
the feedback makes up a jerk-like deficit ``m₀ (ts/2) r⃛`` with its own phase lag,
which puts part of it in phase with r̈ and biased K̂ by −1.5 % (measured on the
twin with the default move). The estimate is the constant averaged over the
segment's small motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gpff.machines.base import Machine
from gpff.machines.wirebonder.params import WirebonderParams
from gpff.trajectory import fifth_order
from gpff.validation import positive_scalar

__all__ = ["MotorCalibration", "calibrate_motor_constant"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MotorCalibration:
    """Result of :func:`calibrate_motor_constant`.

    Attributes
    ----------
    axis
        ``"x"`` or ``"y"``.
    centres
        Segment centres along the axis, (n,), m (physical, about the stroke centre).
    other
        The fixed coordinate of the other axis, m.
    k_estimate
        Estimated motor force constant per segment, (n,), N/A.
    k_nominal
        The nominal constant the commands are expressed in, N/A.
    """

    axis: str
    centres: Array
    other: float
    k_estimate: Array
    k_nominal: float

    @property
    def positions(self) -> Array:
        """Segment centres as (x, y) positions, (n, 2), m."""
        other = np.full_like(self.centres, self.other)
        pair = (self.centres, other) if self.axis == "x" else (other, self.centres)
        return np.stack(pair, axis=1)


def calibrate_motor_constant(
    machine: Machine,
    params: WirebonderParams | None = None,
    *,
    axis: str = "x",
    segments: int = 16,
    other: float = 0.0,
    distance: float = 1e-3,
    bounds: tuple[float, float, float, float, float] = (0.03, 10.0, 3e3, 3e6, 3e9),
    mass: float | None = None,
    settle_time: float = 0.01,
) -> MotorCalibration:
    """Calibrate one axis' motor force constant along its stroke (module docstring).

    Parameters
    ----------
    machine
        The machine, e.g. a :class:`~gpff.machines.wirebonder.WirebonderTwin` (its ``params`` are used when
        ``params`` is not given); one trial per segment via ``run_trial``, whose result must carry the
        command as ``control`` (N at the nominal motor constant), as :class:`gpff.loop.Trial` does.
    params
        Stroke, nominal constants and masses; default the machine's ``params``.
    axis
        ``"x"`` or ``"y"``.
    segments
        Number of equal segments of the stroke (>= 2).
    other
        Position of the other axis during the calibration, m.
    distance
        Length of each segment's move there (and back), m; at most half a segment.
    bounds
        (vmax, amax, jmax, smax, cmax) of the fifth-order moves, SI units.
    mass
        Mass m₀ of the feedforward and of the fit, kg; default the axis' moving mass.
    settle_time
        Rest after the move, s.

    Returns
    -------
    MotorCalibration
    """
    par = params if params is not None else getattr(machine, "params", None)
    if not isinstance(par, WirebonderParams):
        raise ValueError("calibrate_motor_constant needs params (a WirebonderParams) for a machine without them")
    if axis not in ("x", "y"):
        raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
    if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or segments < 2:
        raise ValueError(f"segments must be an integer >= 2, got {segments!r}")
    a = 0 if axis == "x" else 1
    half = float(par.half_range[a])
    width = 2.0 * half / segments
    d = positive_scalar(distance, "distance")
    if d > 0.5 * width:
        raise ValueError(
            f"distance = {d:g} m is more than half a segment ({0.5 * width:g} m for {segments} segments): "
            "lower distance or segments"
        )
    m0 = par.moving_mass_x if a == 0 else par.moving_mass_y
    m0 = m0 if mass is None else positive_scalar(mass, "mass")
    ts = par.ts
    prof = fifth_order(d, *bounds, ts)
    rest = int(round(positive_scalar(settle_time, "settle_time", allow_zero=True) / ts))
    leg = prof.n_samples
    n = 2 * leg + rest
    k = np.arange(n)

    def there_and_back(order: int, shift: float) -> Array:
        t = (k + shift) * ts
        out = prof.evaluate(np.where(k < leg, t, t - leg * ts), order)
        return np.where(k < leg, out, (d if order == 0 else 0.0) - out)

    reference = np.zeros((n, 2))
    reference[:, a] = there_and_back(0, 0.0)
    # forces held over a sample act, on average, at its midpoint: feedforward and regressors at t_k + ts/2
    acc, vel = there_and_back(2, 0.5), there_and_back(1, 0.5)
    feedforward = np.zeros((n, 2))
    feedforward[:, a] = m0 * acc
    regressors = np.stack([m0 * acc, vel, np.sign(vel)], axis=1)
    centres = np.asarray(-half + width * (np.arange(segments) + 0.5), dtype=np.float64)
    estimates = np.empty(segments)
    for i, c in enumerate(centres):
        start = np.zeros(2)
        start[a], start[1 - a] = c - 0.5 * d, other
        trial = machine.run_trial(start, reference, feedforward)
        u = np.asarray(trial.control, dtype=float)[:, a]
        coef = np.linalg.lstsq(regressors, u, rcond=None)[0]
        estimates[i] = float(par.k_nominal[a]) / coef[0]
    return MotorCalibration(axis, centres, float(other), estimates, float(par.k_nominal[a]))

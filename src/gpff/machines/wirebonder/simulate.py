"""One trial of the nonlinear twin: fixed-point iteration of exact, block-lifted LTI simulations.

The true force on axis i (x, y) is ``F_i = (K_i(p(t))/K_i,nominal)·u_i − F_c,i tanh(v_i(t)/v_s) + d_i(t)``
— the motor constant at the *actual* position ``p(t) = p₀ + y(t)`` during the
move, Coulomb friction (smoothed: ``sign`` is discontinuous at v = 0, ``tanh`` with
a small v_s is not, and keeps the iteration a contraction), and a trial's force
disturbance — while u (the command: feedback plus feedforward, N at the nominal
motor constant) is held over each sample by the digital controller.

Method. The loop with the motor constants frozen at p₀ is linear
(:func:`gpff.machines.wirebonder.plant.loop_matrices`); the rest of the force,

    w_i(t) = (K_i(p₀ + y(t))/K_i,nominal − K_i(p₀)/K_i,nominal)·u_i − F_c,i tanh(v_i(t)/v_s) + d_i(t),

enters it as an input disturbance. Over each sample w is represented by its mean
(Simpson's rule on w at ``t_k``, ``t_k + ts/2`` and ``t_(k+1)``, the command held)
plus a ramp of slope ``(w(t_(k+1)) − w(t_k))/ts`` about the sample's midpoint: a
first-order hold whose response the LTI loop gives exactly
(:class:`~gpff.machines.wirebonder.plant.LoopMatrices`, ``b_slope``); a parabola
left over would not move the state at the sample's end to leading order. The
positions and velocities at the three instants are exact outputs of the LTI
simulation.

Starting from ``w = 0``, the LTI loop is simulated exactly (the block-lifted
recursion of :mod:`gpff.loop.lifted`) and w re-evaluated on the result, until the
largest change of w (mean and slope·ts) falls below ``tol`` times the force scale
max(max |u|, 1 N). The iteration contracts by about 0.08 per step, almost all of
it from the Coulomb friction (without it, 5 iterations suffice; the ripple's
share, the relative change of K over the move, is far smaller): about 10
iterations to 1e-12 at the defaults. Tried and dropped: Anderson acceleration
(one iteration fewer, each dearer) and a linear share F_c/v_s of the friction
moved into the LTI loop (no fewer iterations).

Accuracy, measured against a per-sample RK4 integration of the continuous
equations with substeps ts/20 (tests/machines/wirebonder): 3e-8 of the error's
peak at the defaults (1e-12 without Coulomb friction). Holding w's midpoint value
alone left 4e-5, Simpson's mean alone 3e-5: the friction's steep tanh near rest
changes within a sample, and the ramp term removes most of that.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import ThreadpoolController

from gpff.loop.lifted import LiftedSystem, choose_block_length, lift, simulate_lifted
from gpff.machines.wirebonder.motor import _ratio
from gpff.machines.wirebonder.params import WirebonderParams
from gpff.machines.wirebonder.plant import LoopMatrices

__all__ = ["SimulationResult", "simulate_trial", "NotConvergedError"]

Array = NDArray[np.float64]

#: Default tolerance of the fixed-point iteration, relative to the largest command |u|.
TOLERANCE = 1e-12
#: Output rows of x, y at the start, midpoint and end of each sample, and of ẋ, ẏ there (LoopMatrices.c).
_POSITIONS = [11, 12, 6, 7, 15, 16]
_VELOCITIES = [13, 14, 8, 9, 17, 18]
#: Default cap on the iterations.
MAX_ITERATIONS = 60


class NotConvergedError(RuntimeError):
    """The fixed-point iteration of a trial did not converge (the message says how far it got and what to change)."""


@dataclass(frozen=True)
class SimulationResult:
    """Signals of one simulated trial, time along axis 0.

    Attributes
    ----------
    error
        e = r − (y + v), (N, 2), m.
    output
        Plant output y (x, y) relative to the operating position, noise-free, (N, 2), m.
    control
        Command u = C e + f, (N, 2), N at the nominal motor constant.
    force
        Actual force on x and y averaged over each sample (motor, friction and disturbance), (N, 2), N.
    head
        Bond-head z, (N,), m.
    iterations
        Fixed-point iterations used.
    change
        Largest change of the input disturbance in the last iteration, N.
    """

    error: Array
    output: Array
    control: Array
    force: Array
    head: Array
    iterations: int
    change: float


class _Lifts:
    """Lifted matrices of one LoopMatrices per block length (built on first use).

    ``"all"``: inputs ``[r − v; f]`` (4); ``"force"``: the force inputs f (2, command units) and the force
    slopes (2, N/s), for the iterations.
    """

    def __init__(self, matrices: LoopMatrices) -> None:
        self.matrices = matrices
        self._cache: dict[tuple[str, int], LiftedSystem] = {}

    def get(self, which: str, n_samples: int) -> LiftedSystem:
        m = self.matrices
        if which == "all":
            b, d = m.b, m.d
        else:
            b, d = np.hstack([m.b[:, 2:4], m.b_slope]), np.hstack([m.d[:, 2:4], m.d_slope])
        length = choose_block_length(n_samples, m.a.shape[0], b.shape[1], m.c.shape[0])
        key = (which, length)
        if key not in self._cache:
            self._cache[key] = lift(m.a, b, m.c, d, length)
        return self._cache[key]


@functools.lru_cache(maxsize=1)
def _blas_controller() -> ThreadpoolController:
    """The process's BLAS thread pools, inspected once (a fresh inspection costs 0.2 ms)."""
    return ThreadpoolController()


def simulate_trial(
    lifts: _Lifts,
    params: WirebonderParams,
    position: Array,
    reference: Array,
    feedforward: Array,
    noise: Array,
    disturbance: Array,
    *,
    friction: bool = True,
    ripple: bool = True,
    tol: float = TOLERANCE,
    max_iterations: int = MAX_ITERATIONS,
) -> SimulationResult:
    """Simulate one trial by fixed-point iteration (module docstring).

    Parameters
    ----------
    lifts
        The lifted loop at ``position`` (motor constants frozen there).
    params
        The twin's parameters.
    position
        Operating position p₀ (x, y), m, shape (2,).
    reference
        r relative to p₀, (N, 2), m.
    feedforward
        f, (N, 2), N at the nominal motor constant.
    noise
        Measurement noise v, (N, 2), m.
    disturbance
        Force disturbance at the half-sample instants ``j·ts/2``, j = 0 … 2N, (2N + 1, 2), N.
    friction, ripple
        Include Coulomb friction / the motor constant's change during the move (diagnosis switches).
    tol, max_iterations
        Stop when the largest change of w is below ``tol·max(max|u|, 1 N)``; give up (NotConvergedError)
        after ``max_iterations``.

    Returns
    -------
    SimulationResult
    """
    # one BLAS thread: the products are small, and on a shared machine a second thread costs more than it gains
    with _blas_controller().limit(limits=1, user_api="blas"):
        return _iterate(
            lifts, params, position, reference, feedforward, noise, disturbance, friction, ripple, tol, max_iterations
        )


def _iterate(
    lifts: _Lifts,
    params: WirebonderParams,
    position: Array,
    reference: Array,
    feedforward: Array,
    noise: Array,
    disturbance: Array,
    friction: bool,
    ripple: bool,
    tol: float,
    max_iterations: int,
) -> SimulationResult:
    """The fixed-point iteration of :func:`simulate_trial`."""
    m = lifts.matrices
    n_samples = reference.shape[0]
    gains = m.gains
    # the loop is linear in its inputs: its response to [r − v; f] once, to the extra force w per iteration
    base = simulate_lifted(
        lifts.get("all", n_samples), np.concatenate([reference - noise, feedforward], axis=1)[:, :, None]
    )[:, :, 0]
    force_lift = lifts.get("force", n_samples)
    fc = np.array([params.coulomb_x, params.coulomb_y])
    dist3 = np.stack([disturbance[0:-1:2], disturbance[1::2], disturbance[2::2]])
    w = np.zeros_like(reference)  # extra force's mean over each sample in command units (divided by the gains)
    slope = np.zeros_like(reference)  # its slope over each sample, N/s
    change, scale = math.inf, 1.0
    for iteration in range(1, max_iterations + 1):
        if iteration > 1:
            out = base + simulate_lifted(force_lift, np.concatenate([w, slope], axis=1)[:, :, None])[:, :, 0]
        else:
            out = base
        command = out[:, 4:6] - w
        # the extra force at the start, midpoint and end of each sample (the command held over it): (3, N, 2)
        forces = dist3.copy()
        if ripple:
            where = position + out[:, _POSITIONS].reshape(n_samples, 3, 2).transpose(1, 0, 2)
            forces += (_ratio(where, params) - gains) * command[None]
        if friction:
            speed = out[:, _VELOCITIES].reshape(n_samples, 3, 2).transpose(1, 0, 2)
            forces -= fc * np.tanh(speed / params.coulomb_velocity)
        w_new = (forces[0] + 4.0 * forces[1] + forces[2]) / (6.0 * gains[None, :])  # Simpson's mean
        slope_new = (forces[2] - forces[0]) / params.ts
        change = max(
            float(np.max(np.abs(w_new - w))) * float(np.max(gains)),
            float(np.max(np.abs(slope_new - slope))) * params.ts,
        )
        scale = max(float(np.max(np.abs(command))), 1.0)
        if change <= tol * scale:
            mean_force = gains[None, :] * (command + w)  # the force's mean over each sample
            return SimulationResult(out[:, 0:2], out[:, 2:4], command, mean_force, out[:, 10], iteration, change)
        w, slope = w_new, slope_new
    raise NotConvergedError(
        f"the twin's trial simulation did not converge in {max_iterations} iterations (last change of the "
        f"nonlinear force {change:.3g} N, tolerance {tol:g} × {scale:.3g} N): the ripple or friction is too strong "
        "for the loop (lower ripple_x/ripple_y or coulomb_x/coulomb_y, raise coulomb_velocity) or raise max_iterations"
    )

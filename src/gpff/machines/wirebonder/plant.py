"""The twin's linear pieces: rigid-body mechanics, decentralised feedback, and the loops built from them.

Mechanics (continuous time, states ``s = [x, y, z, ẋ, ẏ, ż]``, forces ``F = [F_x, F_y, F_z]`` in N)::

    M q̈ + B_v q̇ = F,   M = [[m_X, 0, 0], [0, m_Y, c], [0, c, m_Z]],   B_v = diag(b_x, b_y, b_z)

with ``m_X = mass_x + mass_y + mass_head``, ``m_Y = mass_y + mass_head``, ``m_Z =
head_inertia`` and ``c = head_coupling`` (:mod:`gpff.machines.wirebonder.params`).
The bond head's z is regulated to zero by its own digital loop; with it closed,
the *plant* seen by the x and y loops is 2 × 2 (commands in N at the nominal
motor constant → x, y in m), its state ``[s; x_Cz]``.

Feedback per axis (continuous design, zero-order-hold discretised at ts as
:class:`gpff.loop.ClosedLoop` does): a lead filter on the axis' mass
(:func:`gpff.controllers.lead_controller`) times integral action
``(s + ω_c/integrator_ratio)/s``.

At an operating position p₀ the motor constants frozen there scale the x and y
plant inputs by ``K_mfc(p₀)/K_nominal``: that is :func:`frozen_loop`. The ILC
model (:func:`nominal_loop`) is the practitioner's one: pure rigid-body masses
``m_X``, ``m_Y``, nominal K, no friction, no head coupling.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from gpff.controllers import lead_controller
from gpff.loop import ClosedLoop
from gpff.loop.statespace import discretise
from gpff.machines.wirebonder.motor import kmfc_ratio
from gpff.machines.wirebonder.params import WirebonderParams

__all__ = [
    "LoopMatrices",
    "axis_controller",
    "frozen_loop",
    "loop_matrices",
    "mechanics",
    "nominal_loop",
]

Array = NDArray[np.float64]


def axis_controller(mass: float, bandwidth_hz: float, params: WirebonderParams) -> control.StateSpace:
    """Continuous feedback controller of one axis: lead filter on ``mass`` at ``bandwidth_hz`` times integral action.

    Parameters
    ----------
    mass
        Rigid-body mass the loop is tuned on, kg.
    bandwidth_hz
        Crossover frequency, Hz.
    params
        Lead ratio and integrator ratio.

    Returns
    -------
    control.StateSpace
        SISO, input error in m, output force command in N.
    """
    lead = lead_controller(mass, bandwidth_hz, params.lead_ratio)
    wi = 2.0 * math.pi * bandwidth_hz / params.integrator_ratio
    return control.ss(control.series(control.tf([1.0, wi], [1.0, 0.0]), control.tf(lead)))


def mechanics(params: WirebonderParams) -> tuple[Array, Array]:
    """Continuous (A, B) of the rigid-body mechanics: states ``[x, y, z, ẋ, ẏ, ż]``, inputs ``[F_x, F_y, F_z]`` N.

    Returns
    -------
    a : ndarray, shape (6, 6)
    b : ndarray, shape (6, 3)
    """
    m = np.array(
        [
            [params.moving_mass_x, 0.0, 0.0],
            [0.0, params.moving_mass_y, params.head_coupling],
            [0.0, params.head_coupling, params.head_inertia],
        ]
    )
    minv = np.linalg.inv(m)
    damping = np.diag([params.viscous_x, params.viscous_y, params.viscous_z])
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    a[3:, 3:] = -minv @ damping
    b = np.vstack([np.zeros((3, 3)), minv])
    return a, b


def _zoh(a: Array, b: Array, step: float, centre: float) -> tuple[Array, Array, Array]:
    """Exact hold matrices over ``h = step`` s: (e^{Ah}, Γ₀, Γ₁) for inputs held constant or ramping.

    ``Γ₀ = ∫₀ʰ e^{Aσ} dσ B`` is the zero-order hold; ``Γ₁ = ∫₀ʰ e^{A(h−τ)} B (τ − centre) dτ`` maps a force
    slope (N/s) about the instant ``centre`` (s after the step's start) to the state. Both come from one
    matrix exponential of [[A, B, 0], [0, 0, I], [0, 0, 0]], whose top-right block is
    ``Γ₂ = ∫₀ʰ e^{Aσ} B (h − σ) dσ = ∫₀ʰ e^{A(h−τ)} B τ dτ``, so ``Γ₁ = Γ₂ − centre·Γ₀``.
    """
    n, m = b.shape
    block = np.zeros((n + 2 * m, n + 2 * m))
    block[:n, :n], block[:n, n : n + m], block[n : n + m, n + m :] = a, b, np.eye(m)
    e = expm(block * step)
    return e[:n, :n], e[:n, n : n + m], e[:n, n + m :] - centre * e[:n, n : n + m]


@dataclass(frozen=True)
class LoopMatrices:
    """The twin's closed loop at one operating position, with the extra outputs its simulation needs.

    Attributes
    ----------
    loop
        The frozen-K closed loop (:class:`gpff.loop.ClosedLoop`, inputs r, f, v; outputs e, y, u).
    gains
        ``K_mfc(p₀)/K_nominal`` (x, y) frozen into the loop, shape (2,).
    a, b
        Closed-loop (A, B) restricted to the inputs ``[r − v; f]`` (4 columns), shapes (n, n), (n, 4).
    c, d
        Outputs ``[e (2); y (2); u (2); x, y, ẋ, ẏ at t_k + ts/2 (4); z (1); x, y, ẋ, ẏ at t_k (4);
        x, y, ẋ, ẏ at t_(k+1) (4)]`` (19 rows): the mid- and end-of-sample values are exact (the plant's
        state under the force held over sample k).
    b_slope, d_slope
        Input and feedthrough columns, shapes (n, 2) and (19, 2), of a force *slope* on x and y (N/s, about
        the sample's midpoint) over each sample: the exact first-order-hold correction the simulation uses.
    """

    loop: ClosedLoop
    gains: Array
    a: Array
    b: Array
    c: Array
    d: Array
    b_slope: Array
    d_slope: Array


@functools.lru_cache(maxsize=16)
def _position_independent(params: WirebonderParams) -> dict[str, Array]:
    """The plant's matrices for unit motor gains (the z loop closed inside) and the mid-sample pieces.

    Cached per parameter set (a frozen dataclass, hashable): the matrix exponentials and the controller
    discretisation are the costly part; a position only scales the x and y input columns.
    """
    ts = params.ts
    a, b = mechanics(params)
    # the force's slope is taken about the sample's midpoint, for the full and the half step alike
    ad, bd, bd1 = _zoh(a, b, ts, 0.5 * ts)
    ah, bh, bh1 = _zoh(a, b, 0.5 * ts, 0.5 * ts)
    cz = discretise(axis_controller(params.head_inertia, params.bandwidth_z, params), ts)
    az, bz, czc, czd = (np.asarray(x, dtype=float) for x in (cz.A, cz.B, cz.C, cz.D))
    nz = az.shape[0]
    z_row = np.zeros((1, 6))
    z_row[0, 2] = 1.0
    # u_z = C_z x_cz + D_z (0 − z): a function of the state [s; x_cz] alone
    uz = np.hstack([-czd @ z_row, czc])  # (1, 6 + nz)
    a_p = np.block([[ad, np.zeros((6, nz))], [-bz @ z_row, az]])
    a_p[:6] += bd[:, 2:3] @ uz
    b_unit = np.vstack([bd[:, :2], np.zeros((nz, 2))])
    c_p = np.zeros((2, 6 + nz))
    c_p[0, 0] = c_p[1, 1] = 1.0
    ctrl = _xy_controller(params)
    out = {
        "a_p": a_p,
        "b_unit": b_unit,
        "c_p": c_p,
        "ad": ad,
        "bd": bd,
        "bd1": bd1,
        "ah": ah,
        "bh": bh,
        "bh1": bh1,
        "uz": uz,
        "z_row": z_row,
    }
    out.update({k: np.asarray(getattr(ctrl, k.upper()[-1]), dtype=float) for k in ("ca", "cb", "cc", "cd")})
    for arr in out.values():
        arr.setflags(write=False)
    return out


def _discrete_plant(params: WirebonderParams, gains: Array) -> tuple[control.StateSpace, dict[str, Array]]:
    """The 2 × 2 discrete plant with the z loop closed inside, and the pieces for the mid-sample outputs."""
    pieces = _position_independent(params)
    b_p = pieces["b_unit"] * gains[None, :]
    plant = control.ss(pieces["a_p"], b_p, pieces["c_p"], np.zeros((2, 2)), params.ts)
    return plant, pieces


def _xy_controller(params: WirebonderParams) -> control.StateSpace:
    """Discrete block-diagonal 2 × 2 controller of x and y."""
    cx = axis_controller(params.moving_mass_x, params.bandwidth_x, params)
    cy = axis_controller(params.moving_mass_y, params.bandwidth_y, params)
    return discretise(control.append(cx, cy), params.ts)


def loop_matrices(params: WirebonderParams, gains: ArrayLike) -> LoopMatrices:
    """The closed loop with the motor constants frozen at ``gains`` = K/K_nominal (x, y), and its extra outputs.

    Raises
    ------
    ValueError
        If the loop is unstable; the message names the settings to change.
    """
    g = np.asarray(gains, dtype=float).reshape(2)
    plant, pieces = _discrete_plant(params, g)
    controller = control.ss(pieces["ca"], pieces["cb"], pieces["cc"], pieces["cd"], params.ts)
    try:
        loop = ClosedLoop(plant, controller, params.ts)
    except ValueError as exc:
        raise ValueError(_unstable_message(params, g, str(exc))) from None
    n_plant = plant.nstates
    a, b_all, c_all, d_all = loop.A, loop.B, loop.C, loop.D
    b, c, d = b_all[:, :4], c_all, d_all[:, :4]
    n = a.shape[0]
    state_s = np.hstack([np.eye(6), np.zeros((6, n - 6))])
    uz = np.hstack([pieces["uz"], np.zeros((1, n - n_plant))])
    # force F = [g ∘ u; u_z]: u (the command incl. feedforward) is output rows 4:6 of the loop
    f_c = np.vstack([g[:, None] * c[4:6], uz])
    f_d = np.vstack([g[:, None] * d[4:6], np.zeros((1, 4))])
    sel = [0, 1, 3, 4]  # x, y, ẋ, ẏ
    mid_c = pieces["ah"][sel] @ state_s + pieces["bh"][sel] @ f_c
    mid_d = pieces["bh"][sel] @ f_d
    end_c = pieces["ad"][sel] @ state_s + pieces["bd"][sel] @ f_c
    end_d = pieces["bd"][sel] @ f_d
    z_c = np.hstack([pieces["z_row"], np.zeros((1, n - 6))])
    c_ext = np.vstack([c[:6], mid_c, z_c, state_s[sel], end_c])
    d_ext = np.vstack([d[:6], mid_d, np.zeros((5, 4)), end_d])
    # a force slope (N/s, x and y) over the sample: it moves the plant's state, not the outputs at t_k
    b_slope = np.vstack([pieces["bd1"][:, :2], np.zeros((n - 6, 2))])
    d_slope = np.vstack([np.zeros((6, 2)), pieces["bh1"][sel, :2], np.zeros((5, 2)), pieces["bd1"][sel, :2]])
    for arr in (g, b, c_ext, d_ext, b_slope, d_slope):
        arr.setflags(write=False)
    return LoopMatrices(loop, g, a, b, c_ext, d_ext, b_slope, d_slope)


def frozen_loop(position: ArrayLike, params: WirebonderParams | None = None) -> ClosedLoop:
    """The twin linearised at a fixed position: motor constants frozen there, no ripple during a move, no Coulomb.

    Parameters
    ----------
    position
        Operating position (x, y), m, shape (2,).
    params
        The twin's parameters; default :class:`WirebonderParams`().

    Returns
    -------
    ClosedLoop
        Inputs r, f, v (2 each); outputs e, y, u (x and y). The rigid-body mechanics with viscous friction,
        the z loop and the head coupling included.
    """
    par = WirebonderParams() if params is None else params
    return loop_matrices(par, kmfc_ratio(np.asarray(position, dtype=float), par)).loop


def nominal_loop(params: WirebonderParams | None = None) -> ClosedLoop:
    """The ILC model SĜ: rigid-body masses ``m_X``, ``m_Y``, nominal motor constants, the twin's controllers.

    Position independent; no friction, no head coupling, no ripple. 2 inputs (x, y feedforward, N),
    2 outputs (x, y), sampled at ``params.ts``.
    """
    par = WirebonderParams() if params is None else params
    masses = control.append(
        control.ss(control.tf([1.0], [par.moving_mass_x, 0.0, 0.0])),
        control.ss(control.tf([1.0], [par.moving_mass_y, 0.0, 0.0])),
    )
    try:
        return ClosedLoop(masses, _xy_controller(par), par.ts)
    except ValueError as exc:
        raise ValueError(_unstable_message(par, np.ones(2), str(exc))) from None


def loop_is_stable(params: WirebonderParams, gains: Array) -> bool:
    """Whether the twin's loop with motor constants ``gains`` = K/K_nominal (x, y) is stable (no ValueError)."""
    p = _position_independent(params)
    b_p = p["b_unit"] * np.asarray(gains, dtype=float).reshape(1, 2)
    # e = r − C_p x_p (no plant feedthrough), u = C_c x_c + D_c e
    a = np.block([[p["a_p"] - b_p @ p["cd"] @ p["c_p"], b_p @ p["cc"]], [-p["cb"] @ p["c_p"], p["ca"]]])
    return bool(np.all(np.abs(np.linalg.eigvals(a)) < 1.0))


def _unstable_message(params: WirebonderParams, gains: Array, detail: str) -> str:
    culprits = []
    ts = params.ts
    for axis, mass, bw in (
        ("x", params.moving_mass_x, params.bandwidth_x),
        ("y", params.moving_mass_y, params.bandwidth_y),
        ("z", params.head_inertia, params.bandwidth_z),
    ):
        gain = {"x": gains[0], "y": gains[1], "z": 1.0}[axis]
        g = control.ss(control.tf([gain], [mass, 0.0, 0.0]))
        try:
            ClosedLoop(g, axis_controller(mass, bw, params), ts)
        except ValueError:
            culprits.append(f"bandwidth_{axis}")
    which = (
        f"the {', '.join(c[-1] for c in culprits)} loop(s) alone are unstable: change {', '.join(culprits)}, "
        "lead_ratio or integrator_ratio"
        if culprits
        else "each axis alone is stable, so the head coupling destabilises it: lower head_coupling or change "
        "bandwidth_y, bandwidth_z"
    )
    return (
        f"the twin's feedback loop is unstable with K_mfc/K_nominal = ({gains[0]:.4g}, {gains[1]:.4g}): {which} "
        f"(lead_ratio = {params.lead_ratio:g}, integrator_ratio = {params.integrator_ratio:g}). {detail}"
    )

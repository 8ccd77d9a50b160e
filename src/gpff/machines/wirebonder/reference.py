"""The CS2 motion and feedforward basis: fifth-order xy moves near a fixed position and the block basis of eq. (37).

The basis (eq. 37): x gets ``[r̈_x, ṙ_x]``, y gets ``[r̈_y, ṙ_y, ψ(r_y)]``. In this twin
the y–z coupling is the bond head's rigid-body coupling through its own servo
loop: a y acceleration drives the head's rotation (mass-matrix term c), the z
loop holds it with its dynamic stiffness k_z(s) = C_z(s) + m_Z s², and its
reaction on y is ``F_y = −c² s⁴/k_z(s) · y``: eliminate z from
``c ÿ + m_Z z̈ = −C_z z`` and ``m_Y ÿ + c z̈ = F_y``. Below the z bandwidth k_z
is roughly a stiffness, so the coupling force is a snap term ``−(c²/k_z)·d⁴r_y/dt⁴``.
Hence ``ψ(r_y) = d⁴r_y/dt⁴``, the snap of the y reference — a plain derivative
term (order 4, usable from a configuration file), its parameter in kg s². It is
small at the defaults: ILCBF at the centre estimates about −1.4e-8 kg s² with
the coupling and +3e-9 kg s² without it. The twin's physics gives no nonlinear
function of the y reference (the ripple enters through the position-dependent
parameters, not through ψ).
"""

from __future__ import annotations

from dataclasses import dataclass

from gpff.basis import Basis, Term
from gpff.machines.wirebonder.params import WirebonderParams
from gpff.trajectory import Profile, fifth_order
from gpff.validation import positive_scalar

__all__ = ["CS2Motion", "cs2_basis", "cs2_reference"]


@dataclass(frozen=True)
class CS2Motion:
    """The CS2 move: normalised distances and the bounds of its fifth-order profiles.

    Parameters
    ----------
    distance_x, distance_y
        Normalised distances (the article's 0.0075 and 0.0213); physically times the half-ranges:
        0.1875 mm and 0.426 mm at the default 25 mm and 20 mm.
    vmax, amax, jmax, smax, cmax
        Bounds on |velocity| (m/s), |acceleration| (m/s²), |jerk| (m/s³), |snap| (m/s⁴), |crackle| (m/s⁵),
        the same for both axes (0.03, 10, 3e3, 3e6, 3e9: a 16 ms x and a 23 ms y move).
    settle_time
        Time at rest after the longer move, s (15 ms), so the trial scores the settling too.
    """

    distance_x: float = 0.0075
    distance_y: float = 0.0213
    vmax: float = 0.03
    amax: float = 10.0
    jmax: float = 3e3
    smax: float = 3e6
    cmax: float = 3e9
    settle_time: float = 0.015

    def __post_init__(self) -> None:
        for name in ("distance_x", "distance_y", "vmax", "amax", "jmax", "smax", "cmax"):
            object.__setattr__(self, name, positive_scalar(getattr(self, name), f"CS2Motion.{name}"))
        object.__setattr__(
            self, "settle_time", positive_scalar(self.settle_time, "CS2Motion.settle_time", allow_zero=True)
        )
        for name in ("distance_x", "distance_y"):
            if getattr(self, name) > 1.0:
                raise ValueError(f"CS2Motion.{name} = {getattr(self, name)} is a normalised distance: it must be <= 1")


def cs2_reference(
    ts: float = 1e-4, params: WirebonderParams | None = None, motion: CS2Motion | None = None
) -> tuple[Profile, Profile]:
    """The CS2 reference: simultaneous fifth-order moves of x and y, in m, of equal length.

    Parameters
    ----------
    ts
        Sampling period, s.
    params
        The twin's parameters (half-ranges scale the normalised distances); default :class:`WirebonderParams`().
    motion
        Distances and bounds; default :class:`CS2Motion`().

    Returns
    -------
    tuple of Profile
        (x profile, y profile), each followed by rest up to the same number of samples (the longer move plus
        ``settle_time``); pass the tuple as the reference of :class:`gpff.ilc.ILCBF` or
        :meth:`gpff.basis.Basis.matrix`, or :func:`gpff.basis.sample_reference` it to (N, 2) m.
    """
    par = WirebonderParams() if params is None else params
    mo = CS2Motion() if motion is None else motion
    step = positive_scalar(ts, "ts")
    bounds = (mo.vmax, mo.amax, mo.jmax, mo.smax, mo.cmax)
    px = fifth_order(mo.distance_x * par.half_range_x, *bounds, step)
    py = fifth_order(mo.distance_y * par.half_range_y, *bounds, step)
    n = max(px.n_samples, py.n_samples) + int(round(mo.settle_time / step))
    return px.with_settle((n - px.n_samples) * step), py.with_settle((n - py.n_samples) * step)


def cs2_basis(*, time_shift: float = 0.0) -> Basis:
    """The block basis of eq. (37): x ``[r̈_x, ṙ_x]``, y ``[r̈_y, ṙ_y, d⁴r_y/dt⁴]`` (module docstring for ψ).

    θ = [x acceleration (kg), x velocity (kg/s), y acceleration (kg), y velocity (kg/s), y snap (kg s²)].
    """
    return Basis.block(
        [[Term(2), Term(1)], [Term(2), Term(1), Term(4)]],
        time_shift=time_shift,
    )

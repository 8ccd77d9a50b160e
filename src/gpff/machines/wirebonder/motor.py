"""The true motor force constants K_mfc(p) of the twin's linear synchronous motors, N/A.

Force ripple of a linear synchronous motor repeats with the magnet pitch τ (one
north–south pole pair): the back-EMF and hence the force per ampere hold a
fundamental at τ and harmonics, the second being the strongest one left by a
three-phase winding. Here, with ``k = 2π/τ``:

- x motor (magnet track on the base along x, forcer on the x carriage)::

      K_x(x, y) = K_x0 · (1 + a₁ cos(k_x x + φ₁) + a₂ cos(2 k_x x + φ₂))

  — a function of x alone;
- y motor (magnet plate on the base under the whole xy range, forcer on the y
  carriage, which the x carriage carries across the plate): its magnet rows are
  skewed, so the ripple phase moves with ``y + s·x``, and the plate's air gap
  varies along x, ``Δg(x) = tilt·x + bow·(x/X)²``; a magnet array's fundamental
  field decays as ``exp(−k g)`` with the gap g, so::

      K_y(x, y) = K_y0 · exp(−k_y Δg(x)) · (1 + b₁ cos(k_y (y + s x) + ψ₁) + b₂ cos(2 k_y (y + s x) + ψ₂))

  — a function of y and, noticeably, of x.

Positions are physical, m, about the stroke centre, shape (..., 2) as (x, y); the
functions are smooth and defined everywhere (a move near the stroke's edge may
pass it by its own distance), vectorised over the leading axes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.machines.wirebonder.params import WirebonderParams
from gpff.validation import finite_array

__all__ = ["kmfc", "kmfc_x", "kmfc_y", "kmfc_ratio"]

Array = NDArray[np.float64]


def kmfc_x(p: ArrayLike, params: WirebonderParams | None = None) -> Array:
    """Force constant of the x motor at physical positions ``p`` (..., 2) m (x, y): shape (...), N/A."""
    par = WirebonderParams() if params is None else params
    x, _ = _xy(p)
    return par.k_nominal_x * _ripple(x, par.magnet_pitch_x, par.ripple_x, par.ripple_phase_x)


def kmfc_y(p: ArrayLike, params: WirebonderParams | None = None) -> Array:
    """Force constant of the y motor at physical positions ``p`` (..., 2) m (x, y): shape (...), N/A."""
    par = WirebonderParams() if params is None else params
    x, y = _xy(p)
    k = 2.0 * np.pi / par.magnet_pitch_y
    gap = par.gap_tilt_y * x + par.gap_bow_y * (x / par.half_range_x) ** 2
    ripple = _ripple(y + par.skew_y * x, par.magnet_pitch_y, par.ripple_y, par.ripple_phase_y)
    return par.k_nominal_y * np.exp(-k * gap) * ripple


def kmfc(p: ArrayLike, params: WirebonderParams | None = None) -> Array:
    """Both force constants at physical positions ``p`` (..., 2) m: shape (..., 2) as (K_x, K_y), N/A."""
    return np.stack([kmfc_x(p, params), kmfc_y(p, params)], axis=-1)


def kmfc_ratio(p: ArrayLike, params: WirebonderParams | None = None) -> Array:
    """``K_mfc(p) / K_nominal`` per axis at physical positions ``p`` (..., 2) m: shape (..., 2), dimensionless.

    The force the motors deliver for a command u (N at the nominal constant) is this ratio times u.
    """
    par = WirebonderParams() if params is None else params
    x, y = _xy(p)
    return _ratio(np.stack([x, y], axis=-1), par)


def _ratio(p: Array, par: WirebonderParams) -> Array:
    """``K_mfc/K_nominal`` (..., 2) at positions (..., 2) m, without the argument checks (the simulation's hot path)."""
    x, y = p[..., 0], p[..., 1]
    k = 2.0 * np.pi / par.magnet_pitch_y
    gap = par.gap_tilt_y * x + par.gap_bow_y * (x / par.half_range_x) ** 2
    out = np.empty(p.shape)
    out[..., 0] = _ripple(x, par.magnet_pitch_x, par.ripple_x, par.ripple_phase_x)
    out[..., 1] = np.exp(-k * gap) * _ripple(y + par.skew_y * x, par.magnet_pitch_y, par.ripple_y, par.ripple_phase_y)
    return out


def _ripple(s: Array, pitch: float, amplitudes: tuple[float, float], phases: tuple[float, float]) -> Array:
    k = 2.0 * np.pi / pitch
    return 1.0 + amplitudes[0] * np.cos(k * s + phases[0]) + amplitudes[1] * np.cos(2.0 * k * s + phases[1])


def _xy(p: ArrayLike) -> tuple[Array, Array]:
    arr = finite_array(p, "p (position, m)")
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"p must have shape (2,) or (..., 2) as (x, y) in m, got {arr.shape}")
    return arr[..., 0], arr[..., 1]

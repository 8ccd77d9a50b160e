"""The physical parameters of the wirebonder twin (CS2, the article's §V), validated, and its position scale.

Every value is in SI units (m, s, kg, N, A). The defaults describe a plausible
xy table of a wirebonder with a rocker-arm bond head:

- a stacked stage: the x carriage carries the y carriage, which carries the bond
  head (z). The x motor moves all three (``mass_x + mass_y + mass_head`` =
  4.1 kg), the y motor the y carriage and the head (1.6 kg);
- the bond head is a rocker arm on the y carriage, pivoting about an axis
  parallel to x; its tip moves in z. Its centre of mass lies a distance below
  the pivot, so the mass matrix of (y, z) has the off-diagonal term
  ``head_coupling`` (kg): a y acceleration drives the head's rotation and the
  z servo's reaction acts back on y;
- x and y are driven by linear synchronous motors whose force constant
  K_mfc varies with position (force ripple: a fundamental at the magnet pitch
  plus its second harmonic, a few percent); the y motor's magnet plate lies on
  the base under the whole xy range, with a skew of its magnet rows and an air
  gap that varies along x, so K_y depends on y and noticeably on x
  (:mod:`gpff.machines.wirebonder.motor`);
- viscous and (smoothed) Coulomb friction in the bearings;
- decentralised digital feedback per axis (lead filter with integral action,
  ≈ 100 Hz on x and y, 150 Hz on z) at ts = 0.1 ms;
- white measurement noise of a few nm and a small random low-frequency force
  disturbance per trial, so repeated ILC estimates scatter (the article's Fig. 14).

Positions: the user sees normalised coordinates (x, y) ∈ [−1, 1]²; physically
``p = p_norm · half_range`` about the centre of the stroke, with half-ranges
25 mm (x) and 20 mm (y) by default (:func:`to_physical`, :func:`to_normalised`).

Force commands: a feedforward or feedback command is a force in N *at the
nominal motor constant* (current × K_nominal); the motor delivers
``K_mfc(p) / K_nominal`` times it. Basis parameters keep their physical units
(kg for acceleration, N s/m for velocity, …), scaled by K_nominal/K_mfc(p).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.validation import finite_array, positive_scalar

__all__ = ["WirebonderParams", "to_normalised", "to_physical"]

Array = NDArray[np.float64]

#: Largest bandwidth, as a fraction of the sampling frequency 1/ts, that a digital loop can hold with margin.
MAX_BANDWIDTH_FRACTION = 0.1


@dataclass(frozen=True)
class WirebonderParams:
    """Physical parameters of the wirebonder twin, SI units; every value validated (ValueError naming the field).

    Parameters
    ----------
    half_range_x, half_range_y
        Half-strokes, m: the normalised position ±1 lies this far from the stroke centre (25 mm, 20 mm).
    mass_x
        The x carriage alone, kg (2.5).
    mass_y
        The y carriage alone, kg (1.2).
    mass_head
        The bond head (rocker arm with transducer and capillary), translating with y, kg (0.4).
    head_inertia
        The head's rotational inertia about its pivot, as an effective mass at the z measurement point
        (J/ℓ²), kg (0.3).
    head_coupling
        Off-diagonal term of the (y, z) mass matrix, kg: ``m_head · d/ℓ`` for a head centre of mass
        a distance d below the pivot and z measured at the lever arm ℓ (0.1: d = 10 mm, ℓ = 40 mm).
        The mass matrix must be positive definite: ``head_coupling² < (mass_y + mass_head) · head_inertia``.
    k_nominal_x, k_nominal_y
        Nominal motor force constants K_nominal, N/A (20, 12): the ripple-free constants at the nominal
        air gap, by which force commands are expressed (command = current × K_nominal).
    magnet_pitch_x, magnet_pitch_y
        Magnet pitch (one north–south pole pair) of each motor, m: the period of the force ripple's
        fundamental (32 mm, 24 mm: 1.6–1.7 periods over each stroke).
    ripple_x, ripple_y
        Relative amplitudes (fundamental, second harmonic) of the force ripple, each in [0, 1) and their
        sum below 1 (K must stay positive): (0.04, 0.012) and (0.03, 0.01).
    ripple_phase_x, ripple_phase_y
        Phases (fundamental, second harmonic) of the ripple at the stroke centre, rad.
    skew_y
        Skew of the y magnet rows: the ripple phase of the y motor moves with ``y + skew_y · x``
        (dimensionless; 0.15, about 8.5°, a common measure against cogging).
    gap_tilt_y
        Slope of the y motor's air gap along x (m per m, 2e-3: 50 µm over the x half-range).
    gap_bow_y
        Bow of the y motor's air gap: extra gap ``gap_bow_y · (x / half_range_x)²`` at x, m (30 µm).
        The y force constant scales as ``exp(−2π Δgap / magnet_pitch_y)`` (the decay of the magnet
        array's fundamental field with the gap).
    viscous_x, viscous_y, viscous_z
        Viscous friction, N s/m (5, 3, 0.5).
    coulomb_x, coulomb_y
        Coulomb friction levels of the bearings, N (0.2, 0.1).
    coulomb_velocity
        Smoothing velocity v_s of the Coulomb friction ``F_c tanh(v / v_s)``, m/s (1 mm/s; the velocities
        of a CS2 move reach 25–30 mm/s).
    bandwidth_x, bandwidth_y, bandwidth_z
        Crossover frequencies of the decentralised feedback, Hz (100, 100, 150); each below
        ``0.1 / ts``.
    lead_ratio
        Lead ratio of the feedback filters (3: ≈ 53° phase lead at crossover).
    integrator_ratio
        Integral action's corner at ``bandwidth / integrator_ratio`` (5).
    ts
        Sampling period of the digital controllers, s (1e-4).
    noise_std
        Standard deviation of the white measurement noise of x and y, m (2e-9).
    disturbance_std
        RMS of the random low-frequency force disturbance of a trial, per axis, N (0.02).
    disturbance_band
        Frequency band (low, high) of that disturbance, Hz (2, 20).
    """

    half_range_x: float = 0.025
    half_range_y: float = 0.020
    mass_x: float = 2.5
    mass_y: float = 1.2
    mass_head: float = 0.4
    head_inertia: float = 0.3
    head_coupling: float = 0.1
    k_nominal_x: float = 20.0
    k_nominal_y: float = 12.0
    magnet_pitch_x: float = 0.032
    magnet_pitch_y: float = 0.024
    ripple_x: tuple[float, float] = (0.04, 0.012)
    ripple_y: tuple[float, float] = (0.03, 0.01)
    ripple_phase_x: tuple[float, float] = (0.3, 1.1)
    ripple_phase_y: tuple[float, float] = (2.0, 0.4)
    skew_y: float = 0.15
    gap_tilt_y: float = 2e-3
    gap_bow_y: float = 3e-5
    viscous_x: float = 5.0
    viscous_y: float = 3.0
    viscous_z: float = 0.5
    coulomb_x: float = 0.2
    coulomb_y: float = 0.1
    coulomb_velocity: float = 1e-3
    bandwidth_x: float = 100.0
    bandwidth_y: float = 100.0
    bandwidth_z: float = 150.0
    lead_ratio: float = 3.0
    integrator_ratio: float = 5.0
    ts: float = 1e-4
    noise_std: float = 2e-9
    disturbance_std: float = 0.02
    disturbance_band: tuple[float, float] = (2.0, 20.0)

    def __post_init__(self) -> None:
        positive = (
            "half_range_x half_range_y mass_x mass_y mass_head head_inertia k_nominal_x k_nominal_y "
            "magnet_pitch_x magnet_pitch_y coulomb_velocity bandwidth_x bandwidth_y bandwidth_z lead_ratio "
            "integrator_ratio ts"
        ).split()
        non_negative = "viscous_x viscous_y viscous_z coulomb_x coulomb_y noise_std disturbance_std".split()
        real = "head_coupling skew_y gap_tilt_y gap_bow_y".split()
        hints = {
            "magnet_pitch_x": " (the period of the force ripple along x, e.g. 0.032 m)",
            "magnet_pitch_y": " (the period of the force ripple along y, e.g. 0.024 m)",
            "ts": " (the controllers' sampling period, e.g. 1e-4 s)",
        }
        for name in positive:
            object.__setattr__(self, name, _field(positive_scalar, getattr(self, name), name, hints.get(name, "")))
        for name in non_negative:
            value = _field(positive_scalar, getattr(self, name), name, "", allow_zero=True)
            object.__setattr__(self, name, value)
        for name in real:
            object.__setattr__(self, name, _real(getattr(self, name), name))
        for name in ("ripple_x", "ripple_y"):
            amps = _pair(getattr(self, name), name)
            if any(a < 0.0 or a >= 1.0 for a in amps) or sum(amps) >= 1.0:
                raise ValueError(
                    f"WirebonderParams.{name} = {amps}: each ripple amplitude must lie in [0, 1) (below 100 %) and "
                    "their sum below 1, or the motor force constant would reach zero; give relative amplitudes "
                    "such as (0.04, 0.012) for 4 % and 1.2 %"
                )
            object.__setattr__(self, name, amps)
        for name in ("ripple_phase_x", "ripple_phase_y"):
            object.__setattr__(self, name, _pair(getattr(self, name), name))
        if self.lead_ratio <= 1.0:
            raise ValueError(
                f"WirebonderParams.lead_ratio = {self.lead_ratio}: a lead filter needs a ratio > 1, e.g. 3"
            )
        if self.integrator_ratio <= 1.0:
            raise ValueError(
                f"WirebonderParams.integrator_ratio = {self.integrator_ratio}: the integrator's corner must lie "
                "below the bandwidth (ratio > 1, e.g. 5)"
            )
        limit = MAX_BANDWIDTH_FRACTION / self.ts
        for name in ("bandwidth_x", "bandwidth_y", "bandwidth_z"):
            if getattr(self, name) > limit:
                raise ValueError(
                    f"WirebonderParams.{name} = {getattr(self, name):g} Hz is above {MAX_BANDWIDTH_FRACTION:g}/ts = "
                    f"{limit:g} Hz: a digital loop sampled at ts = {self.ts:g} s cannot hold it with margin; lower "
                    f"{name} or ts"
                )
        band = _pair(self.disturbance_band, "disturbance_band")
        if not 0.0 < band[0] < band[1] < 0.5 / self.ts:
            raise ValueError(
                f"WirebonderParams.disturbance_band = {band} Hz: give 0 < low < high < the Nyquist frequency "
                f"{0.5 / self.ts:g} Hz, e.g. (2, 20)"
            )
        object.__setattr__(self, "disturbance_band", band)
        m_yy, m_zz = self.mass_y + self.mass_head, self.head_inertia
        if self.head_coupling**2 >= m_yy * m_zz:
            raise ValueError(
                f"WirebonderParams.head_coupling = {self.head_coupling:g} kg makes the (y, z) mass matrix singular or "
                f"indefinite: it needs head_coupling² < (mass_y + mass_head)·head_inertia = {m_yy * m_zz:g} kg²; "
                "lower head_coupling"
            )

    # ------------------------------------------------------------------ derived masses
    @property
    def moving_mass_x(self) -> float:
        """Mass moved by the x motor: x carriage, y carriage and head, kg."""
        return self.mass_x + self.mass_y + self.mass_head

    @property
    def moving_mass_y(self) -> float:
        """Mass moved by the y motor: y carriage and head, kg."""
        return self.mass_y + self.mass_head

    @property
    def half_range(self) -> Array:
        """Half-strokes (x, y), m, shape (2,)."""
        return np.array([self.half_range_x, self.half_range_y])

    @property
    def k_nominal(self) -> Array:
        """Nominal motor force constants (x, y), N/A, shape (2,)."""
        return np.array([self.k_nominal_x, self.k_nominal_y])

    def to_physical(self, p_norm: ArrayLike) -> Array:
        """Normalised positions (..., 2) in [−1, 1]² → physical positions (..., 2), m; see :func:`to_physical`."""
        return to_physical(p_norm, self)

    def to_normalised(self, p_m: ArrayLike) -> Array:
        """Physical positions (..., 2), m → normalised (..., 2) in [−1, 1]²; see :func:`to_normalised`."""
        return to_normalised(p_m, self)

    def replace(self, **changes: object) -> WirebonderParams:
        """A copy with some fields changed (validated again)."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown WirebonderParams field(s) {unknown}; the fields are {sorted(known)}")
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return WirebonderParams(**values)


def to_physical(p_norm: ArrayLike, params: WirebonderParams | None = None) -> Array:
    """Normalised positions (x, y) ∈ [−1, 1]² → physical positions about the stroke centre, m.

    Parameters
    ----------
    p_norm
        Normalised positions, shape (2,) or (..., 2), each coordinate in [−1, 1].
    params
        The twin's parameters (their half-ranges); default :class:`WirebonderParams`().

    Returns
    -------
    ndarray
        ``p_norm · (half_range_x, half_range_y)``, same shape, m.

    Raises
    ------
    ValueError
        If a coordinate lies outside [−1, 1] or the last axis is not of length 2.
    """
    par = WirebonderParams() if params is None else params
    p = _positions(p_norm, "p_norm (normalised position)")
    if np.any(np.abs(p) > 1.0):
        worst = p.reshape(-1, 2)[np.argmax(np.max(np.abs(p.reshape(-1, 2)), axis=1))]
        raise ValueError(
            f"normalised position {worst.tolist()} lies outside [−1, 1]²; give positions within the operating range"
        )
    return p * par.half_range


def to_normalised(p_m: ArrayLike, params: WirebonderParams | None = None) -> Array:
    """Physical positions about the stroke centre, m → normalised (x, y) ∈ [−1, 1]².

    Parameters
    ----------
    p_m
        Physical positions, shape (2,) or (..., 2), m, within ±(half_range_x, half_range_y).
    params
        The twin's parameters; default :class:`WirebonderParams`().

    Returns
    -------
    ndarray
        ``p_m / (half_range_x, half_range_y)``, same shape.

    Raises
    ------
    ValueError
        If a position lies outside the stroke (beyond a rounding margin of 1e-12 relative).
    """
    par = WirebonderParams() if params is None else params
    p = _positions(p_m, "position (m)") / par.half_range
    check_normalised(p, par)
    return np.clip(p, -1.0, 1.0)


def check_normalised(p_norm: Array, params: WirebonderParams) -> None:
    """Raise ValueError if a normalised position (..., 2) lies outside [−1, 1]² (beyond 1e-12 rounding)."""
    flat = np.asarray(p_norm, dtype=float).reshape(-1, 2)
    bad = np.max(np.abs(flat), axis=1) > 1.0 + 1e-12
    if np.any(bad):
        worst = flat[np.argmax(np.max(np.abs(flat), axis=1))] * params.half_range
        raise ValueError(
            f"position {worst.tolist()} m lies outside the stroke ±({params.half_range_x:g}, {params.half_range_y:g}) m "
            "(normalised [−1, 1]²); give positions within the operating range (to_physical maps normalised ones)"
        )


def _positions(value: ArrayLike, name: str) -> Array:
    arr = finite_array(value, name, ndim=None)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (2,) or (..., 2) (x, y), got {arr.shape}")
    return arr


def _field(check: Callable[..., float], value: object, name: str, hint: str, **kw: bool) -> float:
    try:
        return check(value, name, **kw)
    except ValueError as exc:
        raise ValueError(f"WirebonderParams.{exc}{hint}") from None


def _real(value: object, name: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ValueError(f"WirebonderParams.{name} must be a finite real number, got {value!r}")
    return float(value)


def _pair(value: object, name: str) -> tuple[float, float]:
    what = "(low, high) in Hz" if name == "disturbance_band" else "(fundamental, second harmonic)"
    try:
        arr = finite_array(value, name, ndim=(1,))  # type: ignore[arg-type]
    except ValueError as exc:
        raise ValueError(f"WirebonderParams.{exc}; give two numbers {what}") from None
    if arr.shape != (2,):
        raise ValueError(f"WirebonderParams.{name} must hold two numbers {what}, got {arr.shape[0]}")
    return (float(arr[0]), float(arr[1]))

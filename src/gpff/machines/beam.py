"""CS1 plant: an unsupported (free-free) Euler–Bernoulli beam with symmetric actuation.

The beam lies along ``x ∈ [0, L]``; positions ``p`` are measured from its centre,
``p = x − L/2 ∈ [−L/2, L/2]`` (m). Two actuators at the ends each deliver ``u/2``
(N); one sensor at ``p`` measures the displacement (m). The model is modal:
rigid-body translation ``1/(m s²)`` plus the flexible modes excited by the
symmetric actuation (the rigid rotation and the antisymmetric flexible modes are
not excited and are left out of the state).

Modes come from first principles, not tables: the roots of the free-free
characteristic equation ``cos(βL) cosh(βL) = 1`` and the shapes
``φ(x) = cosh βx + cos βx − σ (sinh βx + sin βx)``,
``σ = (cosh βL − cos βL)/(sinh βL − sin βL)``, evaluated in an exponentially
scaled form that stays accurate for large ``βL`` and mass-normalised by
Gauss–Legendre quadrature.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from gpff.controllers import lead_controller
from gpff.validation import finite_array, positive_scalar

__all__ = ["FlexibleBeam", "free_free_roots", "free_free_shape"]

Array = NDArray[np.float64]


def free_free_roots(n: int) -> Array:
    """First ``n`` non-zero roots ``βL`` of ``cos(βL) cosh(βL) = 1``.

    The k-th root (k = 1, 2, ...) is bracketed by ``[kπ, (k+1)π]``, i.e. the
    interval of half-width π/2 around ``(2k+1)π/2``, where ``cos`` changes sign
    once. The equation is solved as ``cos(z) − 1/cosh(z) = 0`` — the same roots,
    but with slope ≈ ±1 instead of ≈ cosh(z), so ``brentq`` resolves them to
    machine precision even when they lie within ``2e^{−z}`` of ``(2k+1)π/2``.

    Parameters
    ----------
    n
        Number of flexible modes, ≥ 1.

    Returns
    -------
    ndarray, shape (n,)
        ``β_k L`` (dimensionless), increasing.
    """
    count = _positive_int(n, "n")

    def g(z: float) -> float:
        e = math.exp(-z)
        return math.cos(z) - 2.0 * e / (1.0 + e * e)  # cos z − 1/cosh z without overflow

    return np.array(
        [
            brentq(g, k * math.pi, (k + 1) * math.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
            for k in range(1, count + 1)
        ]
    )


def free_free_shape(beta_l: float, xi: ArrayLike) -> Array:
    """Un-normalised free-free mode shape ``φ(x)`` at ``x = ξ L``.

    ``φ = cosh βx + cos βx − σ (sinh βx + sin βx)`` with ``s = βx``, ``S = βL``.
    The hyperbolic part ``cosh s − σ sinh s`` cancels catastrophically for large
    ``S`` (both terms ≈ e^S/2 at the far end). Writing ``σ = 1 + δ`` with
    ``δ = 2e^{−S}(e^{−S} − cos S + sin S)/D``, ``D = 1 − e^{−2S} − 2 e^{−S} sin S``
    gives the identity

        cosh s − σ sinh s = e^{−s} − (e^{−S} − cos S + sin S)(e^{s−S} − e^{−s−S})/D,

    whose every term is bounded by O(1) on ``0 ≤ s ≤ S``. This exact rewriting is
    used for every ``S`` (no switch-over point needed). With this form
    ``∫₀ᴸ φ² dx = L`` and ``|φ(0)| = |φ(L)| = 2``.

    Parameters
    ----------
    beta_l
        Eigenvalue ``βL`` (dimensionless), > 0.
    xi
        Normalised coordinate ``x/L`` in [0, 1], any shape.

    Returns
    -------
    ndarray, same shape as ``xi``
        ``φ`` (dimensionless), ``φ(0) = 2``.
    """
    big_s = positive_scalar(beta_l, "beta_l")
    s = big_s * np.asarray(xi, dtype=float)
    e_s = math.exp(-big_s)
    sin_s, cos_s = math.sin(big_s), math.cos(big_s)
    den = 1.0 - e_s * e_s - 2.0 * e_s * sin_s  # 2e^{-S}(sinh S − sin S)
    sigma = (1.0 + e_s * e_s - 2.0 * e_s * cos_s) / den  # (cosh S − cos S)/(sinh S − sin S)
    hyperbolic = np.exp(-s) - (e_s - cos_s + sin_s) * (np.exp(s - big_s) - np.exp(-s - big_s)) / den
    return hyperbolic + np.cos(s) - sigma * np.sin(s)


@dataclass(frozen=True)
class FlexibleBeam:
    """Free-free steel beam of CS1 (docs/cs1.md): geometry, modes, plant, feedback.

    Parameters
    ----------
    youngs_modulus
        E, Pa.
    density
        ρ, kg/m³.
    length, width, thickness
        L, w, t of the rectangular beam, m (bending about the thin axis).
    damping
        Modal damping ratios ζ of the first, second, ... *symmetric* (excited)
        flexible modes. Symmetric modes beyond the tuple take its last value;
        antisymmetric modes (not excited, absent from the plant) are reported
        with the last value too. Each ζ must be in [0, 1).
    n_modes
        Number of flexible modes modelled, symmetric and antisymmetric
        alternating (mode 1 symmetric, mode 2 antisymmetric, ...).
    bandwidth_hz
        Feedback crossover frequency, Hz, tuned on the rigid mass.
    lead_ratio
        Lead ratio of the feedback filter (see :func:`gpff.controllers.lead_controller`).

    Notes
    -----
    Flexible modes are indexed from 0 in every method: index ``i`` is the
    (i+1)-th flexible mode, ``natural_frequencies()[i]``. Mode shapes are
    mass-normalised (``∫ ρA φ_i φ_j dx = δ_ij``, unit 1/√kg) with the sign
    fixed by ``φ_i(−L/2) > 0``.
    """

    youngs_modulus: float = 210e9
    density: float = 7850.0
    length: float = 0.5
    width: float = 0.04
    thickness: float = 0.001
    damping: tuple[float, ...] = (0.2, 0.06)
    n_modes: int = 6
    bandwidth_hz: float = 4.0
    lead_ratio: float = 3.0
    _beta: Array = field(init=False, repr=False, compare=False)
    _scale: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("youngs_modulus", "density", "length", "width", "thickness", "bandwidth_hz", "lead_ratio"):
            object.__setattr__(self, name, positive_scalar(getattr(self, name), name))
        if self.lead_ratio <= 1.0:
            raise ValueError(f"lead_ratio must be > 1 for a lead filter, got {self.lead_ratio}")
        object.__setattr__(self, "n_modes", _positive_int(self.n_modes, "n_modes"))
        object.__setattr__(self, "damping", _damping_tuple(self.damping))
        beta_l = free_free_roots(self.n_modes)
        object.__setattr__(self, "_beta", beta_l)
        object.__setattr__(self, "_scale", self._normalisation(beta_l))

    # ----------------------------------------------------------------- geometry
    @property
    def mass(self) -> float:
        """Total mass ρ L w t, kg."""
        return self.density * self.length * self.width * self.thickness

    @property
    def mass_per_length(self) -> float:
        """ρA, kg/m."""
        return self.density * self.width * self.thickness

    @property
    def bending_stiffness(self) -> float:
        """EI with I = w t³/12, N·m²."""
        return self.youngs_modulus * self.width * self.thickness**3 / 12.0

    @property
    def domain(self) -> tuple[float, float]:
        """Sensor positions allowed, (−L/2, L/2), m from the centre."""
        return (-0.5 * self.length, 0.5 * self.length)

    # -------------------------------------------------------------------- modes
    def eigenvalues(self) -> Array:
        """``β_i L`` of the flexible modes, shape (n_modes,), dimensionless."""
        return self._beta.copy()

    def natural_frequencies(self) -> Array:
        """Undamped natural frequencies ``(βL)²/(2πL²)·√(EI/ρA)``, shape (n_modes,), Hz."""
        return self._omega() / (2.0 * math.pi)

    def mode_symmetry(self) -> NDArray[np.bool_]:
        """True where the mode is symmetric (even) about the centre, shape (n_modes,).

        The k-th free-free mode (k = 1, 2, ...) is symmetric for odd k: the
        characteristic equation factors into ``tan(βL/2) = −tanh(βL/2)``
        (symmetric) and ``tan(βL/2) = tanh(βL/2)`` (antisymmetric), whose
        roots alternate starting with the symmetric one.
        """
        return np.arange(self.n_modes) % 2 == 0

    def damping_ratios(self) -> Array:
        """Modal damping ratio of every flexible mode, shape (n_modes,), dimensionless.

        The j-th symmetric mode takes ``damping[j]`` (the last entry beyond the
        tuple); antisymmetric modes take the last entry (they are not excited).
        """
        sym = self.mode_symmetry()
        zeta = np.full(self.n_modes, self.damping[-1])
        n_sym = int(sym.sum())
        given = np.array(self.damping[:n_sym])
        zeta[np.flatnonzero(sym)[: given.size]] = given
        return zeta

    def mode_shape(self, i: int, p: ArrayLike) -> Array:
        """Mass-normalised shape of flexible mode ``i`` (0-based) at positions ``p``.

        Parameters
        ----------
        i
            Mode index, 0 ≤ i < n_modes.
        p
            Positions from the centre, any shape, m, within :attr:`domain`.

        Returns
        -------
        ndarray, same shape as ``p``
            φ_i(p), 1/√kg.
        """
        idx = self._mode_index(i)
        xi = self._xi(p, "p")
        return self._scale[idx] * free_free_shape(self._beta[idx], xi)

    def input_gains(self) -> Array:
        """Modal input gains ``b_i = (φ_i(−L/2) + φ_i(L/2))/2``, shape (n_modes,), 1/√kg.

        Exactly zero for antisymmetric modes (set by symmetry, not left to
        round-off); for symmetric modes the end value φ_i(−L/2).
        """
        ends = np.array([self.mode_shape(i, self.domain) for i in range(self.n_modes)])
        b = 0.5 * (ends[:, 0] + ends[:, 1])
        return np.where(self.mode_symmetry(), b, 0.0)

    def sensor_gains(self, p: ArrayLike) -> Array:
        """Modal output gains ``c_i(p) = φ_i(p)`` of the excited (symmetric) modes.

        Parameters
        ----------
        p
            Positions from the centre, shape (...), m.

        Returns
        -------
        ndarray, shape (..., n_excited)
            1/√kg, columns in mode order.
        """
        xi = self._xi(p, "p")
        idx = np.flatnonzero(self.mode_symmetry())
        return np.stack([self._scale[k] * free_free_shape(self._beta[k], xi) for k in idx], axis=-1)

    def compliance(self, p: ArrayLike) -> Array:
        """Low-frequency flexible compliance at the sensor, ``Σ c_i(p) b_i / ω_i²``.

        The sum runs over the excited (symmetric) modes, so
        ``G(p, s) ≈ 1/(m s²) + compliance(p)`` well below the first mode.

        Parameters
        ----------
        p
            Positions from the centre, any shape, m.

        Returns
        -------
        ndarray, same shape as ``p``
            m/N (positive near the actuators, negative near the centre).
        """
        sym = self.mode_symmetry()
        weights = self.input_gains()[sym] / self._omega()[sym] ** 2
        return self.sensor_gains(p) @ weights

    # ----------------------------------------------------------------- dynamics
    def plant(self, p: float) -> control.StateSpace:
        """Continuous plant from actuator force to sensor displacement at ``p``.

        Built directly in modal form (never via polynomials): state
        ``[x_r, ẋ_r, q_1, q̇_1, q_2, q̇_2, ...]`` with the rigid translation
        ``m ẍ_r = u`` and each excited mode ``q̈ + 2ζω q̇ + ω² q = b u``;
        output ``y = x_r + Σ c_i(p) q_i``.

        Parameters
        ----------
        p
            Sensor position from the centre, m: a scalar or shape (1,) (the
            (d,) positions of the :class:`~gpff.machines.Machine` protocol).

        Returns
        -------
        control.StateSpace
            SISO, 2 + 2·n_excited states, input N, output m.
        """
        pos = finite_array(p, "p", ndim=(0, 1))
        if pos.size != 1:
            raise ValueError(f"p must be one position (scalar or shape (1,)), got shape {pos.shape}")
        pos = pos.reshape(())
        a, b = self._modal_dynamics()
        return control.ss(a, b, self.output_matrix(pos), np.zeros((1, 1)))

    def output_matrix(self, p: ArrayLike) -> Array:
        """Output row C(p) of :meth:`plant` at sensor positions ``p``: ``y = x_r + Σ c_i(p) q_i``.

        Only C depends on the position (the modal A, B and D = 0 do not), so a sensor that moves during a
        trial is the plant with C(p(t)) (:func:`gpff.machines.beam_moving.moving_sensor_loop`).

        Parameters
        ----------
        p
            Positions from the centre, shape (...), m, within :attr:`domain`.

        Returns
        -------
        ndarray, shape (..., 1, 2 + 2·n_excited)
            Dimensionless on x_r (1), c_i(p) in 1/√kg on each modal coordinate q_i (√kg·m), 0 on the velocities.
        """
        gains = self.sensor_gains(p)
        c = np.zeros(gains.shape[:-1] + (1, 2 + 2 * gains.shape[-1]))
        c[..., 0, 0] = 1.0
        c[..., 0, 2::2] = gains
        return c

    def controller(self) -> control.StateSpace:
        """Feedback: lead filter and gain, crossover ``bandwidth_hz`` on the rigid mass.

        The pure lead of :func:`gpff.controllers.lead_controller`; with the
        default beam and ts = 1 ms its zero-order-hold closed loop is stable
        at every sensor position (checked in the tests), so no roll-off
        filter is added.

        Returns
        -------
        control.StateSpace
            Continuous SISO, input error m, output force N.
        """
        return lead_controller(self.mass, self.bandwidth_hz, self.lead_ratio)

    # ------------------------------------------------------------------ helpers
    def _omega(self) -> Array:
        return (self._beta / self.length) ** 2 * math.sqrt(self.bending_stiffness / self.mass_per_length)

    def _modal_dynamics(self) -> tuple[Array, Array]:
        sym = self.mode_symmetry()
        omega, zeta, gains = self._omega()[sym], self.damping_ratios()[sym], self.input_gains()[sym]
        n = 2 + 2 * omega.size
        a = np.zeros((n, n))
        b = np.zeros((n, 1))
        a[0, 1] = 1.0
        b[1, 0] = 1.0 / self.mass
        for j, (w, z, g) in enumerate(zip(omega, zeta, gains)):
            k = 2 + 2 * j
            a[k, k + 1] = 1.0
            a[k + 1, k] = -(w**2)
            a[k + 1, k + 1] = -2.0 * z * w
            b[k + 1, 0] = g
        return a, b

    def _normalisation(self, beta_l: Array) -> Array:
        # Gauss–Legendre on [0, L]: φ² is entire with wavenumber ≤ 2β, and about
        # βL + 32 nodes integrate it to round-off (checked up to βL ≈ 630; the
        # tests compare with the analytic norm ∫φ² dx = L and with quad).
        nodes, weights = np.polynomial.legendre.leggauss(max(64, math.ceil(beta_l[-1]) + 32))
        xi = 0.5 * (nodes + 1.0)
        w = 0.5 * weights * self.length
        norms = np.array([self.mass_per_length * np.sum(w * free_free_shape(bl, xi) ** 2) for bl in beta_l])
        return 1.0 / np.sqrt(norms)

    def _xi(self, p: ArrayLike, name: str) -> Array:
        pos = finite_array(p, name)
        half = 0.5 * self.length
        tol = 1e-12 * self.length
        if np.any(np.abs(pos) > half + tol):
            worst = float(pos.flat[np.argmax(np.abs(pos))])
            raise ValueError(f"{name} must lie on the beam, within [{-half}, {half}] m from its centre; got {worst} m")
        return np.clip((pos + half) / self.length, 0.0, 1.0)

    def _mode_index(self, i: int) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < self.n_modes:
            raise ValueError(f"i must be an integer mode index in [0, {self.n_modes}), got {i!r}")
        return int(i)


def _positive_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _damping_tuple(value: object) -> tuple[float, ...]:
    if not isinstance(value, Iterable):
        raise ValueError(f"damping must be a sequence of damping ratios, got {value!r}")
    try:
        zeta = tuple(float(z) for z in value)
    except (TypeError, ValueError):
        raise ValueError(f"damping must be a sequence of damping ratios, got {value!r}") from None
    if not zeta:
        raise ValueError("damping must contain at least one damping ratio")
    if not all(math.isfinite(z) and 0.0 <= z < 1.0 for z in zeta):
        raise ValueError(f"damping ratios must be finite and in [0, 1), got {zeta}")
    return zeta

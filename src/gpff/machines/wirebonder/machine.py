"""The wirebonder twin as a machine: ``run_trial(position, reference, feedforward) -> Trial``, seeded and reproducible."""

from __future__ import annotations

import math
import numbers
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.basis import time_major_hint
from gpff.loop import ClosedLoop, Trial
from gpff.machines.wirebonder.motor import kmfc, kmfc_ratio
from gpff.machines.wirebonder.params import WirebonderParams, check_normalised
from gpff.machines.wirebonder.plant import frozen_loop, loop_is_stable, loop_matrices, nominal_loop
from gpff.machines.wirebonder.simulate import MAX_ITERATIONS, TOLERANCE, _Lifts, simulate_trial
from gpff.validation import finite_array, positive_scalar

__all__ = ["WirebonderTrial", "WirebonderTwin"]

Array = NDArray[np.float64]

_CACHE_SIZE = 64  # lifted loops kept (one per operating position)
_STABILITY_GRID = 9  # positions per axis at which the loop's stability is checked at construction
_DISTURBANCE_COMPONENTS = 4


@dataclass(frozen=True, eq=False)
class WirebonderTrial(Trial):
    """A :class:`gpff.loop.Trial` of the twin (x and y signals, (N, 2)) with its internal signals.

    Attributes
    ----------
    head
        Bond-head z, (N,), m (regulated to zero; excited through the head coupling).
    force
        Actual force on x and y averaged over each sample (motor, friction, disturbance), (N, 2), N.
    iterations
        Fixed-point iterations of the simulation.
    """

    head: Array | None = None
    force: Array | None = None
    iterations: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("head", "force"):
            value = getattr(self, name)
            if value is not None:
                arr = np.array(finite_array(value, name, ndim=(1, 2)), dtype=float, copy=True)
                if arr.shape[0] != self.n_samples:
                    raise ValueError(f"{name} has {arr.shape[0]} samples, the trial {self.n_samples}")
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)


class WirebonderTwin:
    """Digital twin of the CS2 wirebonder (the article's §V) following the :class:`gpff.machines.Machine` protocol.

    Parameters
    ----------
    params
        Physical parameters; default :class:`WirebonderParams`().
    seed
        Seed of the trials' measurement noise and force disturbances (a non-negative integer): trial k
        (0-based, counted by this twin) draws from ``SeedSequence(seed, spawn_key=(k,))``, so the same seed
        gives the same trials; ``start_trial`` resumes the sequence.
    noise
        False for a noise-free twin (no measurement noise, no disturbance), for diagnosis.
    friction, ripple
        False removes the Coulomb friction / the motor constant's variation *during* a move (K stays frozen at
        the operating position); diagnosis switches, True for the twin itself.
    start_trial
        Index of the next trial (a non-negative integer).
    tol, max_iterations
        Tolerance and cap of the fixed-point simulation (:mod:`gpff.machines.wirebonder.simulate`).

    Raises
    ------
    ValueError
        If the feedback loop is unstable anywhere in the operating range (checked on a 9 × 9 grid of
        positions and at the nominal motor constants; the message names the settings to change).

    Notes
    -----
    ``run_trial`` takes the operating position in m (physical, about the stroke centre, within
    ±(half_range_x, half_range_y); :meth:`WirebonderParams.to_physical` maps normalised ones), the reference
    (N, 2) m relative to it and the feedforward (N, 2) in N at the nominal motor constant. It returns a
    :class:`WirebonderTrial` whose ``error`` is r − y − v (N, 2), m, and whose ``control`` is the command u,
    N at the nominal constant (the motors deliver ``K_mfc/K_nominal`` times it).
    """

    def __init__(
        self,
        params: WirebonderParams | None = None,
        *,
        seed: int = 0,
        noise: bool = True,
        friction: bool = True,
        ripple: bool = True,
        start_trial: int = 0,
        tol: float = TOLERANCE,
        max_iterations: int = MAX_ITERATIONS,
    ) -> None:
        self.params = WirebonderParams() if params is None else params
        if not isinstance(self.params, WirebonderParams):
            raise TypeError(f"params must be a WirebonderParams, got a {type(self.params).__name__}")
        self.seed = _non_negative_int(seed, "seed")
        self.trials_run = _non_negative_int(start_trial, "start_trial")
        self.noise, self.friction, self.ripple = bool(noise), bool(friction), bool(ripple)
        self.tol = positive_scalar(tol, "tol")
        self.max_iterations = _non_negative_int(max_iterations, "max_iterations")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be >= 1")
        self._lifts: OrderedDict[tuple[float, float], _Lifts] = OrderedDict()
        self._nominal = nominal_loop(self.params)
        self._check_stability()

    # ------------------------------------------------------------------ variants and models
    def noise_free(self) -> WirebonderTwin:
        """The same twin without measurement noise and disturbances (same seed and trial counter)."""
        return WirebonderTwin(
            self.params,
            seed=self.seed,
            noise=False,
            friction=self.friction,
            ripple=self.ripple,
            start_trial=self.trials_run,
            tol=self.tol,
            max_iterations=self.max_iterations,
        )

    def nominal_loop(self) -> ClosedLoop:
        """The position-independent ILC model SĜ (rigid-body masses, nominal K; :func:`~.plant.nominal_loop`)."""
        return self._nominal

    def frozen_loop(self, position: ArrayLike) -> ClosedLoop:
        """The twin linearised at ``position`` (2,) m, K frozen there (:func:`~.plant.frozen_loop`)."""
        return frozen_loop(self._position(position), self.params)

    def kmfc(self, position: ArrayLike) -> Array:
        """True motor force constants (K_x, K_y) at physical positions (..., 2) m: (..., 2), N/A."""
        return kmfc(position, self.params)

    @property
    def ts(self) -> float:
        """Sampling period, s."""
        return self.params.ts

    # ------------------------------------------------------------------ trials
    def run_trial(self, position: ArrayLike, reference: ArrayLike, feedforward: ArrayLike) -> WirebonderTrial:
        """Run one trial at ``position`` (2,) m with ``reference`` (N, 2) m and ``feedforward`` (N, 2) N."""
        pos = self._position(position)
        r = self._signal(reference, "reference")
        f = self._signal(feedforward, "feedforward", r.shape[0])
        v, d = self.trial_noise(r.shape[0], self.trials_run)
        result = simulate_trial(
            self._lifted(pos),
            self.params,
            pos,
            r,
            f,
            v,
            d,
            friction=self.friction,
            ripple=self.ripple,
            tol=self.tol,
            max_iterations=self.max_iterations,
        )
        self.trials_run += 1
        return WirebonderTrial(
            error=result.error,
            output=result.output,
            control=result.control,
            feedforward=f,
            reference=r,
            ts=self.params.ts,
            head=result.head,
            force=result.force,
            iterations=result.iterations,
        )

    def trial_noise(self, n_samples: int, trial: int) -> tuple[Array, Array]:
        """Measurement noise v (N, 2) m and force disturbance (2N + 1, 2) N of trial ``trial`` (0-based).

        The disturbance is given at the half-sample instants ``j·ts/2``, j = 0 … 2N (the simulation integrates
        it over each sample).

        The disturbance of an axis is a sum of four sinusoids with log-uniform frequencies in
        ``disturbance_band``, random phases and Gaussian amplitudes of RMS ``disturbance_std``, minus its value
        at t = 0 (the loop starts at rest, in equilibrium with the disturbance then). Zero for a noise-free twin.
        """
        par = self.params
        if not self.noise:
            return np.zeros((n_samples, 2)), np.zeros((2 * n_samples + 1, 2))
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(trial,)))
        v = rng.normal(0.0, par.noise_std, size=(n_samples, 2))
        low, high = par.disturbance_band
        freq = np.exp(rng.uniform(math.log(low), math.log(high), size=(_DISTURBANCE_COMPONENTS, 2)))
        phase = rng.uniform(0.0, 2.0 * math.pi, size=(_DISTURBANCE_COMPONENTS, 2))
        amp = rng.normal(0.0, par.disturbance_std * math.sqrt(2.0 / _DISTURBANCE_COMPONENTS), size=freq.shape)
        t = np.arange(2 * n_samples + 1) * (0.5 * par.ts)
        waves = np.sin(2.0 * math.pi * freq[None] * t[:, None, None] + phase[None]) - np.sin(phase)[None]
        return v, np.einsum("ncj,cj->nj", waves, amp)

    # ------------------------------------------------------------------ internals
    def _lifted(self, pos: Array) -> _Lifts:
        key = (float(pos[0]), float(pos[1]))
        if key in self._lifts:
            self._lifts.move_to_end(key)
            return self._lifts[key]
        lifts = _Lifts(loop_matrices(self.params, kmfc_ratio(pos, self.params)))
        self._lifts[key] = lifts
        if len(self._lifts) > _CACHE_SIZE:
            self._lifts.popitem(last=False)
        return lifts

    def _position(self, position: ArrayLike) -> Array:
        pos = finite_array(position, "position", ndim=(1,))
        if pos.shape != (2,):
            raise ValueError(f"position must be (x, y) in m, shape (2,), got {pos.shape}")
        check_normalised(pos / self.params.half_range, self.params)
        return pos

    def _signal(self, value: ArrayLike, name: str, n_samples: int | None = None) -> Array:
        arr = finite_array(value, name, ndim=(2,))
        if arr.shape[1] != 2:
            raise ValueError(f"{name} must have shape (N, 2) (x, y), got {arr.shape}" + time_major_hint(arr.shape))
        if arr.shape[0] < 1:
            raise ValueError(f"{name} is empty; a trial needs at least one sample")
        if n_samples is not None and arr.shape[0] != n_samples:
            raise ValueError(f"{name} has {arr.shape[0]} samples but reference has {n_samples}; give equal lengths")
        return arr

    def _check_stability(self) -> None:
        grid = np.linspace(-1.0, 1.0, _STABILITY_GRID)
        xx, yy = np.meshgrid(grid, grid, indexing="ij")
        positions = np.stack([xx.ravel(), yy.ravel()], axis=1) * self.params.half_range
        ratios = kmfc_ratio(positions, self.params)
        for pos, g in zip(positions, ratios):
            if not loop_is_stable(self.params, g):
                try:
                    loop_matrices(self.params, g)  # raises the message naming the settings
                except ValueError as exc:
                    raise ValueError(f"at position {pos.tolist()} m, {exc}") from None
                raise ValueError(f"the twin's feedback loop is unstable at position {pos.tolist()} m")

    def __repr__(self) -> str:
        return (
            f"WirebonderTwin(seed={self.seed}, noise={self.noise}, friction={self.friction}, ripple={self.ripple}, "
            f"trials_run={self.trials_run}, ts={self.params.ts:g} s)"
        )


def _non_negative_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be a non-negative integer, got {value!r} ({type(value).__name__})")
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {value}")
    return int(value)

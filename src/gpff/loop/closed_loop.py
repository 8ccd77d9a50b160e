"""The feedback loop: closed-loop simulation and (process) sensitivity filtering.

Signal conventions (docs/method.md, 'Conventions'), for ``n_axes`` axes::

    y_m = y + v          measured output (v: measurement noise, m)
    e   = r − y_m        servo error (r: reference, m)
    u_c = C e            controller output, N
    u   = u_c + f        plant input (f: feedforward, N)
    y   = G u            true plant output, m

hence ``e = S r − S G f − S v`` with ``S = (I + G C)^-1``. The loop is built as
one discrete state space (states ``[x_G; x_C]``) and simulated exactly with the
block-lifted recursion of :mod:`gpff.loop.lifted` — never through transfer-function
polynomials, which are numerically wrong for lightly damped high-order loops.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import ThreadpoolController

from gpff.basis import time_major_hint
from gpff.loop.lifted import LiftedSystem, choose_block_length, lift, simulate_lifted
from gpff.loop.statespace import (
    as_state_space,
    check_dimensions,
    check_stable,
    close_loop,
    discretise,
    is_stable_with_flipped_sign,
    resolve_ts,
)
from gpff.loop.trial import Trial
from gpff.validation import finite_array

__all__ = ["ClosedLoop", "Trial"]

Array = NDArray[np.float64]


class ClosedLoop:
    """Discrete closed loop of a plant G and a feedback controller C.

    Parameters
    ----------
    plant
        Plant G (input force in N, output position in m) as a python-control
        ``StateSpace`` or ``TransferFunction``, n_axes × n_axes. Transfer
        functions are converted to state space first (MIMO ones entry by
        entry, a non-minimal but exact realisation); continuous systems are
        discretised by zero-order hold at ``ts``.
    controller
        Feedback controller C (input error in m, output force in N), same
        types, n_axes × n_axes.
    ts
        Sampling period, s. Optional when plant or controller is discrete with
        a numeric ``dt``: ``ts`` is then taken from it (the ``dt`` of every
        discrete system, and ``ts`` when given, must agree), and a continuous
        other system is discretised at that period. Required only when no
        system has a numeric ``dt`` (all continuous, ``dt`` 0 or ``None``, or
        discrete with unspecified ``dt=True``).
    block_length
        Samples per block of the lifted simulation; ``None`` (default) chooses
        it per call from the problem size (:func:`gpff.loop.lifted.choose_block_length`).
        A fixed value is capped at the power of two >= N of each call. Changes
        speed and memory (the lifted Toeplitz matrix has L²·p·m entries) only,
        never the result beyond rounding.

    Attributes
    ----------
    ts : float
        Sampling period, s.
    n_axes : int
        Number of axes (plant inputs = plant outputs).
    plant, controller : control.StateSpace
        The discrete state-space systems the loop is built from.
    A, B, C, D : numpy.ndarray
        Closed-loop state-space matrices (read-only), states ``[x_G; x_C]``,
        inputs ``[r; f; v]`` (3·n_axes), outputs ``[e; y; u]`` (3·n_axes):
        shapes (n, n), (n, 3·n_axes), (3·n_axes, n), (3·n_axes, 3·n_axes).

    Raises
    ------
    ValueError
        If the sampling periods are missing or disagree, the dimensions do not
        match, the algebraic loop ``I + D_G D_C`` is singular, or the closed
        loop is unstable (the message lists the poles with |z| >= 1, and says
        when a real pole z > 1 comes from a controller of the wrong sign).
    TypeError
        If plant or controller is not a StateSpace or TransferFunction.

    Notes
    -----
    Simulation is the exact block-lifted state-space recursion of
    :mod:`gpff.loop.lifted` (agrees with ``control.forced_response`` to rounding,
    ≈ 1e-15 relative, some 200× faster at N = 10⁵; it runs on one BLAS
    thread, see ``benchmarks/bench_loop.py``), vectorised over all columns. The lifted matrices are cached on the instance per subsystem
    (whole loop, SG, S) and block length.
    """

    def __init__(
        self, plant: Any, controller: Any, ts: float | None = None, *, block_length: int | None = None
    ) -> None:
        if block_length is not None and (not isinstance(block_length, (int, np.integer)) or block_length < 1):
            raise ValueError(f"block_length must be a positive integer or None, got {block_length!r}")
        self.block_length = None if block_length is None else int(block_length)
        g = as_state_space(plant, "plant")
        c = as_state_space(controller, "controller")
        self.ts = resolve_ts([(g, "plant"), (c, "controller")], ts)
        self.plant = discretise(g, self.ts)
        self.controller = discretise(c, self.ts)
        self.n_axes = check_dimensions(self.plant, self.controller)
        matrices = close_loop(self.plant, self.controller)
        for mat in matrices:
            mat.setflags(write=False)
        self.A, self.B, self.C, self.D = matrices
        check_stable(
            np.linalg.eigvals(self.A), self.ts, lambda: is_stable_with_flipped_sign(self.plant, self.controller)
        )
        self._lifted: dict[tuple[str, int], LiftedSystem] = {}

    # ------------------------------------------------------------------ properties
    @property
    def n_states(self) -> int:
        """Closed-loop order n (plant states + controller states)."""
        return int(self.A.shape[0])

    @property
    def system(self) -> control.StateSpace:
        """The closed loop as a discrete ``control.StateSpace`` (inputs r, f, v; outputs e, y, u)."""

        def names(*signals: str) -> list[str]:
            return [f"{s}[{i}]" for s in signals for i in range(self.n_axes)]

        return control.ss(
            np.array(self.A),
            np.array(self.B),
            np.array(self.C),
            np.array(self.D),
            self.ts,
            inputs=names("r", "f", "v"),
            outputs=names("e", "y", "u"),
        )

    def poles(self) -> NDArray[np.complex128]:
        """Closed-loop poles in the z-plane, shape (n,), sorted by decreasing |z|."""
        z = np.linalg.eigvals(self.A).astype(complex)
        return z[np.lexsort((z.imag, z.real, -np.abs(z)))]

    # ------------------------------------------------------------------ simulation
    def simulate(self, reference: ArrayLike, feedforward: ArrayLike, noise: ArrayLike | None = None) -> Trial:
        """Simulate one trial from zero initial state.

        Parameters
        ----------
        reference
            Reference r, m: shape (N,) or (N, 1) for one axis, (N, n_axes) otherwise.
        feedforward
            Feedforward f, N, same shape as ``reference``.
        noise
            Measurement noise v, m, same shape; ``None`` for none.

        Returns
        -------
        Trial
            error e, output y (noise-free), control u = C e + f, feedforward,
            reference: each (N,) for one axis, (N, n_axes) otherwise.
        """
        r = self._signal(reference, "reference")
        f = self._signal(feedforward, "feedforward", r.shape[0])
        v = np.zeros_like(r) if noise is None else self._signal(noise, "noise", r.shape[0])
        na = self.n_axes
        # r and v enter only through e = r − v − y, so one input w = r − v serves both.
        inputs = np.concatenate([r - v, f], axis=1)[:, :, None]
        out = self._run("loop", inputs)[:, :, 0]
        shape = (r.shape[0],) if na == 1 else (r.shape[0], na)
        parts = [out[:, i * na : (i + 1) * na].reshape(shape) for i in range(3)]
        return Trial(
            error=parts[0],
            output=parts[1],
            control=parts[2],
            feedforward=f.reshape(shape),
            reference=r.reshape(shape),
            ts=self.ts,
        )

    def process_sensitivity(self, signals: ArrayLike) -> Array:
        """Apply the process sensitivity SG = (I + G C)^-1 G to every column.

        This forms J = SĜΨ (y = SG f for r = v = 0; e = −SG f) without any
        N×N matrix: all columns are simulated together.

        Parameters
        ----------
        signals
            Forces, N: (N,) or (N, k) for one axis; (N, n_axes) or
            (N, n_axes, k) for several (k columns, e.g. basis functions).

        Returns
        -------
        numpy.ndarray
            SG applied along time to each column, m, same shape as ``signals``.
        """
        return self._filter("sg", signals, "signals")

    def sensitivity(self, signals: ArrayLike) -> Array:
        """Apply the sensitivity S = (I + G C)^-1 to every column (e = S r for f = v = 0).

        Parameters
        ----------
        signals
            Signals in m: (N,) or (N, k) for one axis; (N, n_axes) or
            (N, n_axes, k) for several.

        Returns
        -------
        numpy.ndarray
            S applied along time to each column, m, same shape as ``signals``.
        """
        return self._filter("s", signals, "signals")

    # ------------------------------------------------------------------ internals
    def _signal(self, value: ArrayLike, name: str, n_samples: int | None = None) -> Array:
        """A trial signal as (N, n_axes), checked."""
        arr = finite_array(value, name, ndim=(1, 2))
        na = self.n_axes
        if na == 1 and not (arr.ndim == 1 or arr.shape[1] == 1):
            raise ValueError(
                f"{name} must have shape (N,) or (N, 1) for a single-axis loop, got {arr.shape}"
                + time_major_hint(arr.shape)
            )
        if na > 1 and (arr.ndim != 2 or arr.shape[1] != na):
            raise ValueError(
                f"{name} must have shape (N, {na}) for this {na}-axis loop, got {arr.shape}"
                + (time_major_hint(arr.shape) if arr.shape[0] == na else "")
            )
        if arr.shape[0] == 0:
            raise ValueError(f"{name} is empty; a trial needs at least one sample")
        if n_samples is not None and arr.shape[0] != n_samples:
            raise ValueError(
                f"{name} has {arr.shape[0]} samples but reference has {n_samples}; give signals of equal length"
            )
        return arr.reshape(arr.shape[0], na)

    def _filter(self, which: str, signals: ArrayLike, name: str) -> Array:
        """Apply subsystem ``which`` to signal columns, keeping the input shape."""
        arr = finite_array(signals, name, ndim=(1, 2, 3))
        na = self.n_axes
        if na == 1:
            if arr.ndim == 3 and arr.shape[1] != 1:
                raise ValueError(
                    f"{name} must have shape (N,), (N, k) or (N, 1, k) for a single-axis loop, got {arr.shape}"
                )
        elif arr.ndim == 1 or arr.shape[1] != na:
            raise ValueError(
                f"{name} must have shape (N, {na}) or (N, {na}, k) for this {na}-axis loop, got {arr.shape}"
            )
        if arr.shape[0] == 0:
            raise ValueError(f"{name} is empty; give at least one sample")
        columns = arr.reshape(arr.shape[0], na, -1)
        return self._run(which, columns).reshape(arr.shape)

    def _subsystem(self, which: str) -> tuple[Array, Array, Array, Array]:
        """(A, B, C, D) of 'loop' ([r−v; f] → [e; y; u]), 'sg' (f → y) or 's' (r → e)."""
        na = self.n_axes
        r, f = slice(0, na), slice(na, 2 * na)
        e, y = slice(0, na), slice(na, 2 * na)
        if which == "loop":
            return self.A, self.B[:, : 2 * na], self.C, self.D[:, : 2 * na]
        if which == "sg":
            return self.A, self.B[:, f], self.C[y], self.D[y, f]
        return self.A, self.B[:, r], self.C[e], self.D[e, r]

    def _run(self, which: str, inputs: Array) -> Array:
        """Simulate subsystem ``which`` on inputs (N, m, K) → (N, p, K)."""
        a, b, c, d = self._subsystem(which)
        n_samples = inputs.shape[0]
        if self.block_length is None:
            length = choose_block_length(n_samples, a.shape[0], b.shape[1], c.shape[0], inputs.shape[2])
        else:  # a block longer than the signal only costs memory: cap it (at a power of two, for the cache)
            length = min(self.block_length, 2 ** math.ceil(math.log2(n_samples)))
        key = (which, length)
        if key not in self._lifted:
            self._lifted[key] = lift(a, b, c, d, length)
        # One BLAS thread: the block products are mid-sized, and on a shared 2-core machine a second
        # thread costs far more than it gains (measured: 170x vs 17x over forced_response, N = 1e5).
        with _blas_controller().limit(limits=1, user_api="blas"):
            return simulate_lifted(self._lifted[key], inputs)

    def __repr__(self) -> str:
        return f"ClosedLoop(n_axes={self.n_axes}, n_states={self.n_states}, ts={self.ts:g})"


# ---------------------------------------------------------------------- helpers
@functools.lru_cache(maxsize=1)
def _blas_controller() -> ThreadpoolController:
    """The process's BLAS thread pools, inspected once (``threadpool_limits`` rescans them: 0.2 ms a call)."""
    return ThreadpoolController()

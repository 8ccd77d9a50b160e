"""A closed loop whose plant output matrix changes from sample to sample: a sensor that moves during a trial.

In a position-dependent machine the position often enters through what is measured, not through the
dynamics: on CS1's beam (docs/cs1.md) the modal A, B and D do not depend on the sensor position p, only the
output row C(p) does. When the position changes during the move (a long stroke), the true loop is
therefore the frozen one with ``C_G = C(p[k])`` at sample k -- a linear time-varying system that no single
:class:`gpff.loop.ClosedLoop` describes.

:class:`ScheduledOutputLoop` simulates it exactly. The plant (A_G, B_G, D_G) and the controller are
discretised once, as :class:`gpff.loop.ClosedLoop` does (zero-order hold of the continuous systems at
``ts``; zero-order hold acts on (A, B) alone, so discretising the plant at any one output matrix gives the
same A_G, B_G), and each sample uses its own output matrix. The signal conventions are those of
:mod:`gpff.loop.closed_loop` (docs/method.md, 'Conventions'), at sample k::

    e[k] = r[k] − v[k] − y[k],   u[k] = C_C x_C[k] + D_C e[k] + f[k],   y[k] = C_G[k] x_G[k] + D_G u[k]
    x_G[k+1] = A_G x_G[k] + B_G u[k],   x_C[k+1] = A_C x_C[k] + B_C e[k]

from zero initial state (the algebraic loop through D_G D_C solved as in
:func:`gpff.loop.statespace.close_loop`). With every ``C_G[k]`` equal it is the frozen loop, to rounding.

A frozen loop that is stable at every position does not make the time-varying loop stable; the
simulation refuses a result that overflowed, and for slowly varying positions (the usual case) the
loop behaves like the frozen loops it passes through.
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.basis import time_major_hint
from gpff.loop.closed_loop import ClosedLoop, _blas_controller
from gpff.loop.statespace import as_state_space, check_dimensions, close_loop, discretise, resolve_ts
from gpff.loop.trial import Trial
from gpff.validation import finite_array

__all__ = ["ScheduledOutputLoop"]

_BLOCK = 256  # samples whose closed-loop matrices are formed at once

Array = NDArray[np.float64]


class ScheduledOutputLoop:
    """Discrete closed loop of a plant with a sample-by-sample output matrix C_G[k] and a feedback controller.

    Parameters
    ----------
    plant
        Plant G (input force in N, output position in m), n_axes × n_axes, as for
        :class:`gpff.loop.ClosedLoop`: a python-control ``StateSpace`` (or ``TransferFunction``),
        continuous (discretised by zero-order hold at ``ts``) or discrete. Its A, B and D are the
        dynamics; its C is replaced by ``output_matrices[k]`` at sample k.
    controller
        Feedback controller C (input error in m, output force in N), as for :class:`gpff.loop.ClosedLoop`.
    output_matrices
        C_G[k], shape (N, n_axes, n_plant_states) -- for one axis also (N, n_plant_states): the plant's
        output matrix at each of the N samples of a trial (for a moving sensor, C(p[k]); the plant's state
        coordinates after discretisation, which zero-order hold leaves unchanged).
    ts
        Sampling period, s, as for :class:`gpff.loop.ClosedLoop`.

    Attributes
    ----------
    ts : float
        Sampling period, s.
    n_axes : int
        Number of axes.
    n_samples : int
        N: every signal given to the loop has N samples.
    plant, controller : control.StateSpace
        The discrete systems; ``plant.C`` is ``output_matrices[0]``.
    output_matrices : ndarray, shape (N, n_axes, n_plant_states)
        C_G[k] (read-only).

    Raises
    ------
    ValueError
        For the reasons of :class:`gpff.loop.ClosedLoop` (sampling periods, dimensions, a singular algebraic
        loop), and for output matrices of the wrong shape, empty or with NaN/inf.
    """

    def __init__(self, plant: Any, controller: Any, output_matrices: ArrayLike, ts: float | None = None) -> None:
        g = as_state_space(plant, "plant")
        c = as_state_space(controller, "controller")
        self.ts = resolve_ts([(g, "plant"), (c, "controller")], ts)
        g_d = discretise(g, self.ts)
        self.controller = discretise(c, self.ts)
        self.n_axes = check_dimensions(g_d, self.controller)
        na, ng = self.n_axes, int(np.asarray(g_d.A).shape[0])
        rows = finite_array(output_matrices, "output_matrices", ndim=(2, 3))
        if rows.ndim == 2 and na == 1:
            rows = rows[:, None, :]
        if rows.ndim != 3 or rows.shape[1:] != (na, ng) or rows.shape[0] == 0:
            raise ValueError(
                f"output_matrices must have shape (N, {na}, {ng}) -- one {na} x {ng} output matrix of the plant "
                f"per sample, N >= 1 -- got {np.shape(output_matrices)}"
            )
        rows = np.array(rows, dtype=float, copy=True)
        rows.setflags(write=False)
        self.output_matrices = rows
        self.plant = control.ss(g_d.A, g_d.B, rows[0], g_d.D, self.ts)
        close_loop(self.plant, self.controller)  # refuses a singular algebraic loop I + D_G D_C
        ag, bg, dg = (np.asarray(x, dtype=float) for x in (g_d.A, g_d.B, g_d.D))
        k = self.controller
        ac, bc, cc, dc = (np.asarray(x, dtype=float) for x in (k.A, k.B, k.C, k.D))
        self._ag, self._bg, self._dg, self._ac = ag, bg, dg, ac
        # The closed loop's matrices as close_loop forms them, with C_G = 0: the output matrix enters the state
        # equation only through e_x = −inv [C_G[k], D_G C_C] (states [x_G; x_C], inputs [w; f], w = r − v).
        inv = np.linalg.inv(np.eye(na) + dg @ dc)
        nc = ac.shape[0]
        e_x0 = np.hstack([np.zeros((na, ng)), -inv @ dg @ cc])
        e_in = np.hstack([inv, -inv @ dg])
        u_x0 = np.hstack([np.zeros((na, ng)), cc]) + dc @ e_x0
        u_in = dc @ e_in + np.hstack([np.zeros((na, na)), np.eye(na)])
        y_in = dg @ u_in
        self._a0 = np.block([[ag, np.zeros((ng, nc))], [np.zeros((nc, ng)), ac]]) + np.vstack([bg @ u_x0, bc @ e_x0])
        self._b = np.vstack([bg @ u_in, bc @ e_in])
        self._c0 = np.vstack([e_x0, dg @ u_x0, u_x0])
        self._d = np.vstack([e_in, y_in, u_in])
        # ∂(A, C)/∂C_G: e_x[:, :ng] = −inv C_G, u_x[:, :ng] = −dc inv C_G, y_x[:, :ng] = C_G − dg dc inv C_G.
        self._a_g = np.vstack([-bg @ dc @ inv, -bc @ inv])  # (n, na): A[:, :ng] += a_g @ C_G[k]
        self._c_g = np.vstack([-inv, np.eye(na) - dg @ dc @ inv, -dc @ inv])  # (3 na, na): C[:, :ng] += c_g @ C_G[k]

    # ------------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """N, the samples of a trial."""
        return int(self.output_matrices.shape[0])

    @property
    def n_states(self) -> int:
        """Closed-loop order (plant states + controller states)."""
        return int(self._ag.shape[0] + self._ac.shape[0])

    def frozen(self, k: int) -> ClosedLoop:
        """The frozen loop of sample k: the plant with ``C_G = output_matrices[k]`` throughout, a ClosedLoop."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not -self.n_samples <= k < self.n_samples:
            raise ValueError(f"k must be a sample index in [0, {self.n_samples}), got {k!r}")
        plant = control.ss(self._ag, self._bg, self.output_matrices[int(k)], self._dg, self.ts)
        return ClosedLoop(plant, self.controller)

    # ------------------------------------------------------------------ simulation
    def simulate(self, reference: ArrayLike, feedforward: ArrayLike, noise: ArrayLike | None = None) -> Trial:
        """Simulate one trial from zero initial state (arguments and result as :meth:`gpff.loop.ClosedLoop.simulate`).

        Parameters
        ----------
        reference
            Reference r, m: shape (N,) or (N, 1) for one axis, (N, n_axes) otherwise; N = :attr:`n_samples`.
        feedforward
            Feedforward f, N, same shape.
        noise
            Measurement noise v, m, same shape; ``None`` for none.

        Returns
        -------
        Trial
            error e, output y (noise-free), control u, feedforward, reference: (N,) for one axis, (N, n_axes)
            otherwise.
        """
        r = self._signal(reference, "reference")
        f = self._signal(feedforward, "feedforward")
        v = np.zeros_like(r) if noise is None else self._signal(noise, "noise")
        e, y, u = self._run((r - v)[:, :, None], f[:, :, None])
        shape = (self.n_samples,) if self.n_axes == 1 else (self.n_samples, self.n_axes)
        return Trial(
            error=e[:, :, 0].reshape(shape),
            output=y[:, :, 0].reshape(shape),
            control=u[:, :, 0].reshape(shape),
            feedforward=f.reshape(shape),
            reference=r.reshape(shape),
            ts=self.ts,
        )

    def process_sensitivity(self, signals: ArrayLike) -> Array:
        """Apply the time-varying process sensitivity (f → y with r = v = 0) to every column.

        Parameters
        ----------
        signals
            Forces, N: (N,) or (N, k) for one axis; (N, n_axes) or (N, n_axes, k) for several.

        Returns
        -------
        ndarray, same shape as ``signals``
            y, m (the servo error is −y).
        """
        columns, shape = self._columns(signals)
        _, y, _ = self._run(np.zeros_like(columns), columns)
        return y.reshape(shape)

    def sensitivity(self, signals: ArrayLike) -> Array:
        """Apply the time-varying sensitivity (r → e with f = v = 0) to every column.

        Parameters
        ----------
        signals
            References, m: (N,) or (N, k) for one axis; (N, n_axes) or (N, n_axes, k) for several.

        Returns
        -------
        ndarray, same shape as ``signals``
            e, m.
        """
        columns, shape = self._columns(signals)
        e, _, _ = self._run(columns, np.zeros_like(columns))
        return e.reshape(shape)

    # ------------------------------------------------------------------ internals
    def _run(self, w: Array, f: Array) -> tuple[Array, Array, Array]:
        """e, y, u (N, n_axes, K) from w = r − v and f (N, n_axes, K), on one BLAS thread (as ClosedLoop)."""
        with _blas_controller().limit(limits=1, user_api="blas"):
            return self._recursion(w, f)

    def _recursion(self, w: Array, f: Array) -> tuple[Array, Array, Array]:
        """e, y, u (N, n_axes, K) from w = r − v and f (N, n_axes, K), zero initial state.

        The closed-loop recursion x[k+1] = A[k] x[k] + B [w; f][k], [e; y; u][k] = C[k] x[k] + D [w; f][k],
        with A[k], C[k] formed per block of samples (memory bounded by the block, not by N).
        """
        n, na, k = w.shape
        ng = self._ag.shape[0]
        inputs = np.concatenate([w, f], axis=1)  # (N, 2 na, K)
        out = np.empty((n, 3 * na, k))
        x = np.zeros((self.n_states, k))
        for start in range(0, n, _BLOCK):
            stop = min(n, start + _BLOCK)
            rows = self.output_matrices[start:stop]  # (b, na, ng)
            a = np.broadcast_to(self._a0, (stop - start,) + self._a0.shape).copy()
            a[:, :, :ng] += np.einsum("ij,bjn->bin", self._a_g, rows)
            c = np.broadcast_to(self._c0, (stop - start,) + self._c0.shape).copy()
            c[:, :, :ng] += np.einsum("ij,bjn->bin", self._c_g, rows)
            bu = self._b @ inputs[start:stop]
            states = np.empty((stop - start, self.n_states, k))
            for i in range(stop - start):
                states[i] = x
                x = a[i] @ x + bu[i]
            out[start:stop] = c @ states + self._d @ inputs[start:stop]
        if not np.all(np.isfinite(out)):
            raise ValueError(
                "the time-varying loop's simulation overflowed: the loop is unstable along this schedule of "
                "output matrices (frozen-loop stability at every sample does not imply it); move slower"
            )
        return out[:, :na], out[:, na : 2 * na], out[:, 2 * na :]

    def _signal(self, value: ArrayLike, name: str) -> Array:
        """A trial signal as (N, n_axes), checked."""
        arr = finite_array(value, name, ndim=(1, 2))
        na, n = self.n_axes, self.n_samples
        if na == 1 and not (arr.ndim == 1 or arr.shape[1] == 1):
            raise ValueError(
                f"{name} must have shape (N,) or (N, 1) for a single-axis loop, got {arr.shape}"
                + time_major_hint(arr.shape)
            )
        if na > 1 and (arr.ndim != 2 or arr.shape[1] != na):
            raise ValueError(f"{name} must have shape (N, {na}) for this {na}-axis loop, got {arr.shape}")
        if arr.shape[0] != n:
            raise ValueError(
                f"{name} has {arr.shape[0]} samples but the loop's output matrices cover {n}; give one output "
                "matrix per sample of the trial"
            )
        return arr.reshape(n, na)

    def _columns(self, signals: ArrayLike) -> tuple[Array, tuple[int, ...]]:
        """Signal columns as (N, n_axes, K) and the shape to return."""
        arr = finite_array(signals, "signals", ndim=(1, 2, 3))
        na, n = self.n_axes, self.n_samples
        if na == 1:
            if arr.ndim == 3 and arr.shape[1] != 1:
                raise ValueError(
                    f"signals must have shape (N,), (N, k) or (N, 1, k) for a single-axis loop, got {arr.shape}"
                )
        elif arr.ndim == 1 or arr.shape[1] != na:
            raise ValueError(
                f"signals must have shape (N, {na}) or (N, {na}, k) for this {na}-axis loop, got {arr.shape}"
            )
        if arr.shape[0] != n:
            raise ValueError(
                f"signals have {arr.shape[0]} samples but the loop's output matrices cover {n}; give one output "
                "matrix per sample"
            )
        return arr.reshape(n, na, -1), arr.shape

    def __repr__(self) -> str:
        return f"ScheduledOutputLoop(n_axes={self.n_axes}, n_states={self.n_states}, n_samples={self.n_samples}, ts={self.ts:g})"

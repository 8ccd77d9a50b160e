"""The servo error a task will have with the learned feedforward, and its uncertainty: the article's Fig. 12 for any task.

The learned θ(p) is uncertain (the GP posterior, eq. 15-16), so the feedforward of a task is too
(:class:`gpff.feedforward.PositionDependentFeedforward`), and a loop model turns that into an envelope of
the servo error. The loop is linear: with the feedforward f the noise-free error is

    e = S r − SG f,

S and SG the (process) sensitivity of the loop model -- a frozen :class:`gpff.loop.ClosedLoop` at one
position, or the time-varying loop of a move whose position changes
(:class:`gpff.loop.scheduled.ScheduledOutputLoop`, e.g. :func:`gpff.machines.beam_moving.moving_sensor_loop`).
:func:`error_envelope` gives

- the error with f at the posterior mean, and with f at θ̄ − k·σ and θ̄ + k·σ (the curves of the article's
  Fig. 12, there with k = 1);
- the pointwise posterior standard deviation of e: with cov(f) = F Fᵀ
  (:meth:`~gpff.feedforward.PositionDependentFeedforward.covariance_factor`), cov(e) = (SG F)(SG F)ᵀ, so
  ``std_e(t) = ‖(SG F)(t, :)‖`` -- exact for a frozen evaluation, and along the trajectory up to the
  interpolation of the joint draw (docs/deployment.md); ``mean ± k·std`` is the pointwise k-σ envelope;
- optionally the errors of posterior draws of the feedforward, each the loop's response to one draw.

Units: references and errors in m, forces in N, time in s.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gpff.basis._reference import Reference
from gpff.feedforward import MAX_PATH_POSITIONS, At, FeedforwardBand, PositionDependentFeedforward
from gpff.validation import positive_scalar

__all__ = ["ErrorEnvelope", "error_envelope"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ErrorEnvelope:
    """The predicted servo error of a task and its posterior uncertainty (:func:`error_envelope`).

    Attributes
    ----------
    mean : ndarray, shape (N,) or (N, n_axes)
        e with f at the posterior mean θ̄ (noise-free), m.
    minus, plus : ndarray, shape (N,) or (N, n_axes)
        e with f at θ̄ − k·σ and at θ̄ + k·σ (every parameter shifted by k of its own std), m.
    std : ndarray, shape (N,) or (N, n_axes)
        Pointwise posterior standard deviation of e, m.
    lower, upper : ndarray, shape (N,) or (N, n_axes)
        ``mean − k·std`` and ``mean + k·std``, the pointwise k-σ envelope, m.
    samples : ndarray, shape (n, N) or (n, N, n_axes), or None
        e of ``n`` posterior draws of the feedforward (``n_samples``), m.
    band : FeedforwardBand
        The feedforward with its uncertainty the envelope was computed from, N.
    k : float
        The multiple of σ.
    """

    mean: Array
    minus: Array
    plus: Array
    std: Array
    lower: Array
    upper: Array
    samples: Array | None
    band: FeedforwardBand
    k: float


def error_envelope(
    loop: Any,
    feedforward: PositionDependentFeedforward,
    reference: Reference,
    position: ArrayLike,
    k: float = 2.0,
    *,
    at: At = "start",
    ts: float | None = None,
    n_samples: int = 0,
    rng: np.random.Generator | int | None = None,
    max_positions: int | None = MAX_PATH_POSITIONS,
) -> ErrorEnvelope:
    """Predict the servo error of a task under the learned feedforward, with its k-σ envelope.

    Parameters
    ----------
    loop
        The loop model the task runs in: an object with ``simulate(reference, feedforward)`` (returning a
        :class:`gpff.loop.Trial`), ``process_sensitivity(signals)`` and ``ts``, such as a
        :class:`gpff.loop.ClosedLoop` (a frozen position) or a :class:`gpff.loop.scheduled.ScheduledOutputLoop`
        (the position changing along the move; its schedule must cover the N samples of the task).
    feedforward
        The learned feedforward.
    reference
        The motion relative to ``position`` (m), as for :meth:`~gpff.feedforward.PositionDependentFeedforward.signal`.
    position
        The operating position the reference is relative to, (d,) m.
    k
        Multiple of σ, >= 0.
    at
        Where θ is evaluated: ``"start"``, ``"middle"``, ``"end"``, a position (frozen) or ``"along"``.
    ts
        Sampling time of a sampled reference, s (default: the feedforward's).
    n_samples
        Posterior draws of the feedforward whose errors to return (0: none); needs ``rng``.
    rng
        numpy Generator or int seed for the draws.
    max_positions
        Knots of the joint draw along the trajectory (:meth:`~gpff.feedforward.PositionDependentFeedforward.samples`).

    Returns
    -------
    ErrorEnvelope

    Raises
    ------
    ValueError
        If the loop's sampling period differs from the reference's, the loop has another number of axes or
        samples than the task, or an argument is invalid.
    """
    kk = positive_scalar(k, "k", allow_zero=True)
    if isinstance(n_samples, bool) or not isinstance(n_samples, numbers.Integral) or n_samples < 0:
        raise ValueError(f"n_samples must be an int >= 0, got {n_samples!r}")
    if n_samples and rng is None:
        raise ValueError("n_samples > 0 needs rng, a numpy.random.Generator or an int seed (explicit randomness)")
    if not (hasattr(loop, "simulate") and hasattr(loop, "process_sensitivity") and hasattr(loop, "ts")):
        raise ValueError(
            "loop must be a loop model with simulate, process_sensitivity and ts, such as gpff.loop.ClosedLoop "
            f"or gpff.loop.scheduled.ScheduledOutputLoop; got {type(loop).__name__}"
        )
    r = feedforward.sampled_reference(reference, ts=ts)
    step = _task_ts(reference, ts if ts is not None else feedforward.ts)
    if not np.isclose(float(loop.ts), float(step), rtol=1e-9, atol=0.0):
        raise ValueError(
            f"the loop samples at {loop.ts} s but the task at {step} s; give a loop model at the task's ts"
        )
    band = feedforward.bounds(reference, position, kk, at=at, ts=ts)
    mean = np.asarray(loop.simulate(r, band.mean).error)
    minus = np.asarray(loop.simulate(r, band.lower).error)
    plus = np.asarray(loop.simulate(r, band.upper).error)
    factor = feedforward.covariance_factor(reference, position, at=at, ts=ts, max_positions=max_positions)
    deviation = loop.process_sensitivity(factor)  # e − ē = −SG (f − f̄): per column, N per unit deviate → m
    std = np.sqrt(np.sum(deviation**2, axis=-1))
    draws = None
    if n_samples:
        f = feedforward.samples(reference, position, int(n_samples), rng, at=at, ts=ts, max_positions=max_positions)
        moved = np.moveaxis(f - band.mean[None, ...], 0, -1)  # (N, [n_axes,] n)
        draws = mean[None, ...] - np.moveaxis(loop.process_sensitivity(moved), -1, 0)
    return ErrorEnvelope(
        mean=mean,
        minus=minus,
        plus=plus,
        std=std.reshape(mean.shape),
        lower=mean - kk * std.reshape(mean.shape),
        upper=mean + kk * std.reshape(mean.shape),
        samples=draws,
        band=band,
        k=kk,
    )


def _task_ts(reference: Reference, ts: float | None) -> float:
    """The task's sampling time, s: ``ts`` if known, else the profile's own (that of the first axis)."""
    if ts is not None:
        return float(ts)
    first = reference[0] if isinstance(reference, (tuple, list)) and reference else reference
    own = getattr(first, "ts", None)
    if own is None or not np.isfinite(float(own)) or float(own) <= 0.0:
        raise ValueError(
            "the task's sampling time is unknown (a sampled reference and a feedforward without ts): give ts, "
            "so that it can be checked against the loop model's"
        )
    return float(own)

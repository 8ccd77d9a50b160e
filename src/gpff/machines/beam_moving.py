"""CS1's beam with a sensor that moves during the trial: the true position-dependent loop of a long stroke.

On the free-free beam (:class:`gpff.machines.beam.FlexibleBeam`, docs/cs1.md) the actuation and the modal
dynamics do not depend on the sensor position p; only the output row does, ``y = C(p) x`` with the mode
shapes evaluated at p (:meth:`~gpff.machines.beam.FlexibleBeam.output_matrix`). A move whose position
changes -- ``p(t) = p0 + r(t)`` for a stroke across the beam -- is therefore the beam's loop with
``C(p[k])`` at sample k: a :class:`gpff.loop.scheduled.ScheduledOutputLoop`. Plant and controller are
discretised exactly as for the frozen loops of CS1 (zero-order hold at ``ts``,
:class:`gpff.cases.cs1.setup.Setup`), so with a constant position it is the frozen loop at that position.
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from gpff.loop.scheduled import ScheduledOutputLoop
from gpff.machines.beam import FlexibleBeam
from gpff.validation import finite_array, positive_scalar

__all__ = ["moving_sensor_loop"]


def moving_sensor_loop(beam: FlexibleBeam, positions: ArrayLike, ts: float) -> ScheduledOutputLoop:
    """The beam's closed loop (its own feedback controller) with the sensor at ``positions[k]`` at sample k.

    Parameters
    ----------
    beam
        The beam, with its feedback (:meth:`~gpff.machines.beam.FlexibleBeam.controller`).
    positions
        Sensor position at every sample of the trial, shape (N,) or (N, 1), m from the beam's centre, each
        within ``beam.domain`` = [−L/2, L/2]. For a move r(t) from p0, ``p0 + r`` (as
        :meth:`gpff.feedforward.PositionDependentFeedforward.path` maps it).
    ts
        Sampling period, s.

    Returns
    -------
    ScheduledOutputLoop
        N samples; inputs r (m) and f (N), outputs e, y (m) and u (N).

    Raises
    ------
    ValueError
        If ``beam`` is not a FlexibleBeam, ``positions`` is empty, not (N,) or (N, 1), holds NaN/inf or a
        position off the beam, or ``ts`` is not a positive number.
    """
    if not isinstance(beam, FlexibleBeam):
        raise ValueError(f"beam must be a gpff.machines.beam.FlexibleBeam, got {type(beam).__name__}")
    step = positive_scalar(ts, "ts")
    p = finite_array(positions, "positions", ndim=(1, 2))
    if (p.ndim == 2 and p.shape[1] != 1) or p.shape[0] == 0:
        raise ValueError(
            f"positions must have shape (N,) or (N, 1) with N >= 1 (one sensor position per sample, m), got {p.shape}"
        )
    p = p.reshape(-1)
    rows = beam.output_matrix(p)  # refuses positions off the beam, naming the range
    return ScheduledOutputLoop(beam.plant(p[0]), beam.controller(), rows, ts=step)

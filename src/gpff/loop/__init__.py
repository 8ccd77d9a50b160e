"""The feedback loop: exact closed-loop simulation and process-sensitivity filtering.

- :mod:`gpff.loop.closed_loop`: :class:`ClosedLoop` (simulation, SG and S applied to many columns);
- :mod:`gpff.loop.trial`: :class:`Trial`, the signals of one trial;
- :mod:`gpff.loop.scheduled`: :class:`~gpff.loop.scheduled.ScheduledOutputLoop`, the loop with a
  sample-by-sample plant output matrix (a sensor that moves during the trial);
- :mod:`gpff.loop.statespace`: the loop's systems in discrete state space (sampling period, discretisation,
  interconnection, stability checks);
- :mod:`gpff.loop.lifted`: the exact block-lifted state-space recursion behind it;
- :mod:`gpff.loop.realise`: state-space realisation of (MIMO) transfer functions without spurious states.
"""

from gpff.loop.closed_loop import ClosedLoop
from gpff.loop.trial import Trial

__all__ = ["ClosedLoop", "Trial"]

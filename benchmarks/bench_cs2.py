"""Benchmark: where ``gpff cs2`` spends its time, and what one nonlinear twin trial costs.

Problem: the CS2 defaults (docs/cs2.md): two sequential-MI campaigns of 15 positions x 20 trials on
the wirebonder twin, 41 x 41 candidates, trials of 381 samples on two axes; evaluation at 6 test
positions (local ILCBF, 5 measured repeats per method), the calibration, the report.

Phases are timed inside one run of the study (``metrics.json`` → ``timings_s``). The trial is timed
against a baseline measured in the same run: the same reference and feedforward simulated on the
twin's loop frozen at the position (``WirebonderTwin.frozen_loop(p).simulate``, the exact linear
block-lifted simulation), so the ratio is the price of the ripple, friction and coupling evaluated at
the actual position during the move (the fixed-point iteration).

Run: ``.venv/bin/python benchmarks/bench_cs2.py`` (about a minute).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from gpff.cases.cs2 import CS2Config
from gpff.cases.cs2.report import write_cs2_report
from gpff.cases.cs2.study import run_cs2
from gpff.machines.wirebonder import WirebonderTwin, cs2_reference


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return min(times)


def trial_costs() -> tuple[int, float, float]:
    """Samples per trial, seconds per twin trial and per frozen-loop simulation (best of 5)."""
    twin = WirebonderTwin()
    x, y = cs2_reference(twin.params.ts, twin.params)
    reference = np.column_stack([x.derivative(0), y.derivative(0)])
    feedforward = np.zeros_like(reference)
    position = np.array([0.012, -0.008])
    loop = twin.frozen_loop(position)
    with threadpool_limits(limits=1, user_api="blas"):
        ours = best_of(lambda: twin.run_trial(position, reference, feedforward))
        base = best_of(lambda: loop.simulate(reference, feedforward))
    return reference.shape[0], ours, base


def main() -> None:
    n, ours, base = trial_costs()
    print(f"one trial, N = {n} samples x 2 axes:")
    print(f"  twin (ripple, friction, coupling at the actual position): {ours * 1e3:.2f} ms")
    print(f"  baseline, the loop frozen at the position (ClosedLoop.simulate): {base * 1e3:.2f} ms")
    print(f"  ratio: {ours / base:.1f}x")
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        result = run_cs2(CS2Config(), campaign_dir=Path(out) / "campaigns")
        studied = time.perf_counter()
        write_cs2_report(result.metrics, Path(out))
        reported = time.perf_counter()
    t = result.metrics["timings_s"]
    print("gpff cs2, defaults (2 designs x 15 positions x 20 trials, 1681 candidates, 6 test positions):")
    print(f"  learning (both campaigns):     {t['learning']:6.1f} s")
    print(f"    trials on the twin:           {t['learning_trials']:6.1f} s (600 trials)")
    print(f"    GP refits and MI design steps:{t['learning_gp_fits_and_design']:6.1f} s (28 decisions)")
    print(f"    final GP fits:                {t['learning_final_fits']:6.1f} s")
    print(f"  evaluation (6 test positions):  {t['evaluation']:6.1f} s")
    print(f"  calibration and validation:     {t['validation']:6.1f} s")
    print(f"  report:                         {reported - studied:6.1f} s")
    print(f"  total:                          {reported - started:6.1f} s (target < 120 s)")


if __name__ == "__main__":
    main()

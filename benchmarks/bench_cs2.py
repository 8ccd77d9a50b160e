"""Benchmark: where ``gpff cs2`` spends its time, and what one nonlinear twin trial costs.

Problem: the CS2 defaults (docs/cs2.md): two sequential-MI campaigns of 15 positions x 20 trials on
the wirebonder twin, 41 x 41 candidates, trials of 381 samples on two axes; evaluation at 6 test
positions (local ILCBF, 5 measured repeats per method), the calibration, the report.

Phases are timed inside one run of the study (``metrics.json`` → ``timings_s``). The trial is timed
against a baseline measured in the same run: the same reference and feedforward simulated on the
twin's loop frozen at the position (``WirebonderTwin.frozen_loop(p).simulate``, the exact linear
block-lifted simulation), so the ratio is the price of the ripple, friction and coupling evaluated at
the actual position during the move (the fixed-point iteration).

Cost versus size, with the fitted exponent b of time ≈ a·size^b (least squares on log time against log
size):

- evaluation positions: the evaluation phase (``gpff.cases.cs2.evaluation.evaluate_positions``: local
  ILCBF, the measured repeats of every method) at 1, 2, 4 and 8 test positions, with the GPs learned by the
  default run above (the learning does not depend on this number); the positions are off the candidate
  grid (``EXTRA_TEST_POSITIONS``);
- training positions per design: the learning phase (``learn_designs``, both designs) with 3, 5, 9 and 15
  positions per design, on a reduced configuration to keep it cheap — 8 ILC trials per position (GP data:
  trials 5–8) and 1 restart of every hyperparameter fit instead of 20 trials and 3 restarts — so its
  times are not those of the defaults; the number of MI decisions grows as 2·(n − 1).

There is no baseline for the study as a whole (no other implementation exists to run); the trial is timed
against the frozen linear loop.

Run: ``.venv/bin/python benchmarks/bench_cs2.py`` (about two minutes).
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from _common import best_of, fitted_exponent, target
from gpff.cases.cs2 import CS2Config
from gpff.cases.cs2.evaluation import evaluate_positions
from gpff.cases.cs2.report import write_cs2_report
from gpff.cases.cs2.study import CS2Result, learn_designs, run_cs2
from gpff.cases.cs2.training import final_model
from gpff.machines.wirebonder import WirebonderTwin, cs2_reference

#: Test positions for the evaluation-cost sweep, normalised: off the 41-point candidate grid (spacing 0.05).
EXTRA_TEST_POSITIONS = (
    (0.63, -0.37),
    (-0.71, 0.52),
    (0.125, 0.275),
    (-0.325, -0.575),
    (0.775, 0.675),
    (-0.875, -0.125),
    (0.425, -0.825),
    (-0.175, 0.925),
)
EVALUATION_SIZES = (1, 2, 4, 8)
TRAINING_SIZES = (3, 5, 9, 15)


def trial_costs() -> tuple[int, float, float]:
    """Samples per trial, seconds per twin trial and per frozen-loop simulation (best of 5)."""
    twin = WirebonderTwin()
    x, y = cs2_reference(twin.params.ts, twin.params)
    reference = np.column_stack([x.derivative(0), y.derivative(0)])
    feedforward = np.zeros_like(reference)
    position = np.array([0.012, -0.008])
    loop = twin.frozen_loop(position)
    with threadpool_limits(limits=1, user_api="blas"):
        ours = best_of(lambda: twin.run_trial(position, reference, feedforward), 5)
        base = best_of(lambda: loop.simulate(reference, feedforward), 5)
    return reference.shape[0], ours, base


def evaluation_scaling(result: CS2Result) -> None:
    """Time of the evaluation phase against the number of test positions, with the default run's GPs."""
    config = result.config
    models = {d: final_model(config, t) for d, t in result.trainings.items()}
    centre = result.trainings[config.default_design].estimates[0].mean(axis=0)
    print("cost vs evaluation positions (evaluation phase, defaults, the GPs of the run above, 1 job):")
    print(f"  {'positions':>9}  {'time [s]':>8}  {'per position [s]':>16}")
    sizes, times = [], []
    for n in EVALUATION_SIZES:
        tests = config.twin.to_physical(np.array(EXTRA_TEST_POSITIONS[:n]))
        with threadpool_limits(limits=1, user_api="blas"):
            given = [
                {"position_independent": centre} | {f"gp:{d}": m.predict(p.reshape(1, 2))[0] for d, m in models.items()}
                for p in tests
            ]
        started = time.perf_counter()
        evaluate_positions(config, tests, given)
        elapsed = time.perf_counter() - started
        sizes.append(n)
        times.append(elapsed)
        print(f"  {n:>9}  {elapsed:>8.2f}  {elapsed / n:>16.2f}")
    print(f"  fitted exponent: time ∝ positions^{fitted_exponent(sizes, times):.2f}")


def training_scaling() -> None:
    """Time of the learning phase (both designs) against the training positions per design, reduced trials."""
    print("cost vs training positions per design (learning phase, both designs; REDUCED: 8 trials, 1 GP restart):")
    print(f"  {'n':>3}  {'decisions':>9}  {'time [s]':>8}")
    sizes, times = [], []
    for n in TRAINING_SIZES:
        config = CS2Config(n_positions=n, n_trials=8, data_trials=(5, 8), gp_restarts=1)
        started = time.perf_counter()
        learn_designs(config)
        elapsed = time.perf_counter() - started
        sizes.append(n)
        times.append(elapsed)
        print(f"  {n:>3}  {2 * (n - 1):>9}  {elapsed:>8.2f}")
    print(f"  fitted exponent: time ∝ n^{fitted_exponent(sizes, times):.2f}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(f"peak memory of this process (max RSS): {rss / 2**20:.0f} MiB")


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
    total = reported - started
    print(f"  total:                          {total:6.1f} s")
    print("  " + target("gpff cs2 with defaults < 120 s (study and report, in process)", f"{total:.1f} s", total < 120))
    print("  baseline for the study: none (no other implementation exists to run)")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB
    print(f"  peak memory of this process so far (max RSS): {rss / 2**20:.0f} MiB")
    evaluation_scaling(result)
    training_scaling()


if __name__ == "__main__":
    main()
